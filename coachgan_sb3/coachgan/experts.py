"""Experts: any SB3 model that plays the task on the expert's arm. What every task's expert
needs: acting on raw env observations when it was trained behind ``VecNormalize``. The task
recipes are beside their tasks (:mod:`coachgan_sb3.coachgan.tennis.expert`,
:mod:`coachgan_sb3.coachgan.reacher.expert`)."""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import VecNormalize


def observation_normalizer(model: BaseAlgorithm):
    """The function that turns raw observations into what ``model`` was trained on."""
    env = model.get_env()
    if isinstance(env, VecNormalize):
        return env.normalize_obs
    return lambda obs: obs


class NormalizedPolicy:
    """``model`` behind a ``predict`` that takes raw env observations (normalising them as the
    model's ``VecNormalize`` does), for evaluation on a plain env."""

    def __init__(self, model: BaseAlgorithm) -> None:
        self.model, self.normalize = model, observation_normalizer(model)

    def predict(self, obs: np.ndarray, deterministic: bool = True):
        return self.model.predict(self.normalize(obs), deterministic=deterministic)
