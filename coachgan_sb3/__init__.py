"""Stable-Baselines3 plugins of the coachgan project.

This package will hold ``CoachGANStudent``, ``ModelBasedDDPG``, the conditional WGAN-GP teacher,
the differentiable ISV maps and the teacher-training callbacks; each depends on torch and
stable-baselines3, which is why they live apart from the torch-free ``coachgan_envs``.
"""

__version__ = "0.1.0"
