"""ModelBasedDDPG: DDPG with a GAN-trained environment model and a learned reward."""

from coachgan_sb3.mbddpg.mbddpg import ModelBasedDDPG
from coachgan_sb3.mbddpg.policies import MlpPolicy, ModelBasedDDPGPolicy

__all__ = ["MlpPolicy", "ModelBasedDDPG", "ModelBasedDDPGPolicy"]
