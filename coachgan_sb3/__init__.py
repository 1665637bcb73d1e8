"""Stable-Baselines3 plugins of the coachgan project.

``CoachGANStudent`` (the CoachGAN transfer), its teacher ``ConditionalWGANGP``, the ISV maps and
``TeacherTrainingCallback``; ``ModelBasedDDPG`` (model-based actor-critic). They depend on torch
and stable-baselines3, which is why they live apart from the torch-free ``coachgan_envs``.
"""

from coachgan_sb3.coachgan import (
    AnalyticFK,
    CoachGANPolicy,
    CoachGANStudent,
    ConditionalWGANGP,
    ISVChain,
    LearnedFK,
    ReboundEnsemble,
    ReboundPredictor,
    TeacherTrainingCallback,
)
from coachgan_sb3.mbddpg import ModelBasedDDPG

__all__ = [
    "AnalyticFK",
    "CoachGANPolicy",
    "CoachGANStudent",
    "ConditionalWGANGP",
    "ISVChain",
    "LearnedFK",
    "ModelBasedDDPG",
    "ReboundEnsemble",
    "ReboundPredictor",
    "TeacherTrainingCallback",
]
__version__ = "0.1.0"
