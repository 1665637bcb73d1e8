"""Gymnasium environments of the coachgan project (no torch import here).

Importing this package registers ``Tennis2D-v0``, ``PlanarReacher-v0``, ``PlanarReacherGoal-v0``
and ``UnityReacher-v0``; ``gym.make("coachgan_envs:Tennis2D-v0")`` imports it on demand. The
reachers' modules (and MuJoCo) load only when one of them is made.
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

_ENVS = {
    "Tennis2D-v0": ("coachgan_envs.tennis.env:Tennis2DEnv", 150),
    # 50 steps like Gymnasium's Reacher-v5.
    "PlanarReacher-v0": ("coachgan_envs.reacher.planar:PlanarReacherEnv", 50),
    "PlanarReacherGoal-v0": ("coachgan_envs.reacher.goal:PlanarReacherGoalEnv", 50),
    # 1000 steps like the Unity ML-Agents Reacher.
    "UnityReacher-v0": ("coachgan_envs.reacher.unity:UnityReacherEnv", 1000),
}
for _id, (_entry_point, _steps) in _ENVS.items():
    if _id not in registry:
        register(id=_id, entry_point=_entry_point, max_episode_steps=_steps)
