"""Gymnasium environments of the coachgan project (no torch import here).

Importing this package registers ``Tennis2D-v0``, ``PlanarReacher-v0``, ``PlanarReacherGoal-v0``,
``UnityReacher-v0`` and ``ArmReach3D-v0``; ``gym.make("coachgan_envs:Tennis2D-v0")`` imports it
on demand. The reachers' modules (and MuJoCo) load only when one of them is made.
:func:`max_episode_steps` reads an id's (or an env's) episode length back.
"""

from coachgan_envs.arm import ArmSpec
from coachgan_envs.arm3d import Arm3DSpec
from coachgan_envs.registration import max_episode_steps, register_envs
from coachgan_envs.tennis.court import CONDITION_NAMES, Court, LaunchRanges
from coachgan_envs.tennis.env import Tennis2DEnv, condition_from_observation

__all__ = [
    "Arm3DSpec",
    "ArmSpec",
    "CONDITION_NAMES",
    "Court",
    "LaunchRanges",
    "Tennis2DEnv",
    "condition_from_observation",
    "max_episode_steps",
]
__version__ = "0.1.0"

register_envs()
