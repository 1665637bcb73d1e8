"""CoachGAN (Mounsif et al., ICINCO 2020): a skill moved from an expert arm to a differently
shaped student arm that never touches the task. The stages, in the order the data flows:

1. :mod:`~coachgan_sb3.coachgan.experts`: an expert (any SB3 model) plays the task on its arm;
2. ISV data: its intermediate state variables are recorded per condition
   (:mod:`coachgan_envs.wrappers`, :mod:`coachgan_envs.datasets`);
3. :mod:`~coachgan_sb3.coachgan.teacher`: a conditional WGAN-GP learns them;
4. :mod:`~coachgan_sb3.coachgan.isv_maps`: differentiable maps from a student's joint angles
   to the ISV the teacher judges;
5. :mod:`~coachgan_sb3.coachgan.student`: the student's generator learns through a map to
   please the teacher (its policy in :mod:`~coachgan_sb3.coachgan.policies`);
6. evaluation: the student's poses are scored on the task.

What is specific to a task sits beside it, in modules named after the same stages:
:mod:`~coachgan_sb3.coachgan.tennis` (Tennis2D) and :mod:`~coachgan_sb3.coachgan.reacher` (the
planar reachers).
"""

from coachgan_sb3.coachgan.isv_maps import AnalyticFK, AnalyticFK3D, ISVChain, LearnedFK
from coachgan_sb3.coachgan.policies import CoachGANPolicy
from coachgan_sb3.coachgan.student import CoachGANStudent
from coachgan_sb3.coachgan.teacher import (
    ConditionalWGANGP,
    TeacherEnsemble,
    TeacherTrainingCallback,
    fit_teachers,
    load_teacher,
)
from coachgan_sb3.coachgan.tennis.isv_maps import ReboundEnsemble, ReboundPredictor

__all__ = [
    "AnalyticFK",
    "AnalyticFK3D",
    "CoachGANPolicy",
    "CoachGANStudent",
    "ConditionalWGANGP",
    "ISVChain",
    "LearnedFK",
    "ReboundEnsemble",
    "ReboundPredictor",
    "TeacherEnsemble",
    "TeacherTrainingCallback",
    "fit_teachers",
    "load_teacher",
]
