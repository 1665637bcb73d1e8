"""Gymnasium environments of the coachgan project (no torch import here).

Importing this package registers ``Tennis2D-v0``; ``gym.make("coachgan_envs:Tennis2D-v0")``
imports it on demand.
"""

from gymnasium.envs.registration import register, registry

from coachgan_envs.arm import ArmSpec
from coachgan_envs.tennis.court import CONDITION_NAMES, Court, LaunchRanges
from coachgan_envs.tennis.env import Tennis2DEnv, condition_from_observation

__all__ = [
    "ArmSpec",
    "CONDITION_NAMES",
    "Court",
    "LaunchRanges",
    "Tennis2DEnv",
    "condition_from_observation",
]
__version__ = "0.1.0"

if "Tennis2D-v0" not in registry:
    register(
        id="Tennis2D-v0",
        entry_point="coachgan_envs.tennis.env:Tennis2DEnv",
        max_episode_steps=150,
    )
