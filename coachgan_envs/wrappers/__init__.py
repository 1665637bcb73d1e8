"""Wrappers around the coachgan environments."""

from coachgan_envs.wrappers.fixed_info import FixedInfoKeys
from coachgan_envs.wrappers.isv_recorder import GoalISVRecorder, ISVRecorder

__all__ = ["FixedInfoKeys", "GoalISVRecorder", "ISVRecorder"]
