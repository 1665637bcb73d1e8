"""The matched settings of the ModelBasedDDPG studies (:mod:`benchmarks.mbddpg_vs_ddpg`,
:mod:`benchmarks.mbddpg_unity_reacher`, :mod:`benchmarks.mbddpg_diagnostics`): the benchmark
envs, the settings every algorithm gets, ModelBasedDDPG's own, and the models built from them.

The settings are ModelBasedDDPG's recipes, ``coachgan_sb3/hyperparams/mbddpg.yml`` (rl-zoo3's
format, what ``python -m coachgan_sb3.zoo train --algo mbddpg`` trains with), one place for
each: an env's entry gives every algorithm its :data:`SHARED_KEYS`, the actor/critic sizes and
the Gaussian action noise, and DDPG and TD3 one gradient step per env step; the rest of the
entry is ModelBasedDDPG's own. To add an environment, add its recipe there and an
:func:`env_config` to ``ENVS`` here; the studies' ``--envs``/``--env`` then accept its name.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from stable_baselines3 import DDPG, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.vec_env import VecEnv

import coachgan_envs  # noqa: F401  (registers this package's ids)
from coachgan_sb3.hyperparams import model_kwargs, recipe
from coachgan_sb3.mbddpg import ModelBasedDDPG

#: The settings of a recipe that every algorithm of the comparison gets (with the actor/critic
#: ``net_arch`` of its ``policy_kwargs`` and its ``noise_std``).
SHARED_KEYS = ("learning_rate", "buffer_size", "learning_starts", "batch_size", "tau", "gamma")


@dataclass(frozen=True)
class EnvConfig:
    """One benchmark environment: its success threshold and the matched hyperparameters."""

    threshold: float  # mean return of a deterministic evaluation
    steps: int  # default training budget per run
    common: dict[str, Any] = field(default_factory=dict)  # given to every algorithm
    action_noise_std: float = 0.1
    make_kwargs: dict[str, Any] = field(default_factory=dict)  # for gym.make
    gym_id: str | None = None  # the registered id, where the benchmark's name is not it
    mbddpg: dict[str, Any] = field(default_factory=dict)  # ModelBasedDDPG's own settings


def env_config(gym_id: str, threshold: float) -> EnvConfig:
    """The benchmark env ``gym_id`` with ``threshold``, its settings from its recipe: the
    budget (``n_timesteps``), the env's arguments (``env_kwargs``), what every algorithm gets
    and ModelBasedDDPG's own settings."""
    entry = recipe("mbddpg", gym_id)
    if entry.get("noise_type") != "normal":
        raise ValueError(f"mbddpg.yml's {gym_id}: the benchmark's noise is 'normal'")
    own = model_kwargs(entry)  # every constructor argument of the recipe
    policy_kwargs = own.pop("policy_kwargs", {})
    # The matched ones: one update per env step, the recipe's actor/critic sizes
    common = {k: own.pop(k) for k in SHARED_KEYS if k in own}
    common.update(train_freq=own.pop("train_freq", 1), gradient_steps=1)
    common["policy_kwargs"] = {"net_arch": policy_kwargs.pop("net_arch")}
    if policy_kwargs:  # the model networks' sizes
        own["policy_kwargs"] = policy_kwargs
    return EnvConfig(
        threshold=threshold,
        steps=entry["n_timesteps"],
        common=common,
        action_noise_std=entry["noise_std"],
        make_kwargs=entry.get("env_kwargs", {}),
        gym_id=gym_id,
        mbddpg=own,
    )


ENVS: dict[str, EnvConfig] = {
    "Pendulum-v1": env_config("Pendulum-v1", threshold=-200.0),
    "Reacher-v5": env_config("Reacher-v5", threshold=-5.0),
    # This package's reacher with two links is Reacher-v5 (bit for bit); with three it has the
    # same reward and 0.2 m of arm, one more joint to coordinate and one more torque to pay for.
    "PlanarReacher-v0-3links": env_config("PlanarReacher-v0", threshold=-5.0),
    # A balance task that ends by true terminations (the pole past 0.2 rad; 1000-step limit):
    # the termination model's env. SB3's DDPG with its defaults and noise 0.1 reaches a mean
    # return of 950 in about 9000 steps (issue 15).
    "InvertedPendulum-v5": env_config("InvertedPendulum-v5", threshold=950.0),
    "InvertedDoublePendulum-v5": env_config("InvertedDoublePendulum-v5", threshold=9000.0),
}

ALGORITHMS: dict[str, type[BaseAlgorithm]] = {
    "ModelBasedDDPG": ModelBasedDDPG,
    "DDPG": DDPG,
    "TD3": TD3,
}


def algorithm_kwargs(
    algo: str, common: dict[str, Any], mbddpg_kwargs: dict[str, Any]
) -> dict[str, Any]:
    """``common`` (the matched settings) plus, for ModelBasedDDPG, its own settings."""
    kwargs = copy.deepcopy(common)
    if algo == "ModelBasedDDPG":
        own = copy.deepcopy(mbddpg_kwargs)
        # Model networks are added to the matched actor/critic sizes, not put in their place
        policy_kwargs = {**kwargs.get("policy_kwargs", {}), **own.pop("policy_kwargs", {})}
        kwargs.update(own, policy_kwargs=policy_kwargs)
    return kwargs


def mbddpg_settings(env_settings: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    """ModelBasedDDPG's settings on an env: its own (``EnvConfig.mbddpg``), then ``overrides``
    (``--mbddpg-kwargs``)."""
    return {**copy.deepcopy(env_settings), **overrides}


def make_env(env_id: str, seed: int) -> VecEnv:
    """One ``env_id`` env (a name of ``ENVS``) in a vectorised env, seeded ``seed``."""
    config = ENVS[env_id]
    return make_vec_env(config.gym_id or env_id, n_envs=1, seed=seed, env_kwargs=config.make_kwargs)


def make_model(
    env_id: str,
    algo: str,
    seed: int,
    common_kwargs: dict[str, Any],
    mbddpg_kwargs: dict[str, Any],
) -> BaseAlgorithm:
    """``algo`` on one ``env_id`` env with the matched settings and Gaussian action noise
    (``mbddpg_kwargs``: the ``--mbddpg-kwargs`` overrides of :func:`mbddpg_settings`)."""
    config = ENVS[env_id]
    env = make_env(env_id, seed)
    n_actions = env.action_space.shape[0]
    noise = NormalActionNoise(np.zeros(n_actions), config.action_noise_std * np.ones(n_actions))
    kwargs = algorithm_kwargs(
        algo, {**config.common, **common_kwargs}, mbddpg_settings(config.mbddpg, mbddpg_kwargs)
    )
    return ALGORITHMS[algo]("MlpPolicy", env, **kwargs, action_noise=noise, seed=seed)
