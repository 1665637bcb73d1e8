"""The CoachGAN student algorithm and its policy."""

from coachgan_sb3.coachgan.policies import CoachGANPolicy
from coachgan_sb3.coachgan.student import CoachGANStudent

__all__ = ["CoachGANPolicy", "CoachGANStudent"]
