"""Wrappers around the coachgan environments."""

from coachgan_envs.wrappers.isv_recorder import ISVRecorder

__all__ = ["ISVRecorder"]
