"""The matched settings of the ModelBasedDDPG studies (:mod:`benchmarks.mbddpg_vs_ddpg`,
:mod:`benchmarks.mbddpg_unity_reacher`, :mod:`benchmarks.mbddpg_diagnostics`): the benchmark
envs, the settings every algorithm gets, ModelBasedDDPG's own, and the models built from them.

To add an environment, add an ``EnvConfig`` to ``ENVS``; the studies' ``--envs``/``--env`` then
accept its name.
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
from coachgan_sb3.mbddpg import ModelBasedDDPG


@dataclass(frozen=True)
class EnvConfig:
    """One benchmark environment: its success threshold and the matched hyperparameters."""

    threshold: float  # mean return of a deterministic evaluation
    steps: int  # default training budget per run
    common: dict[str, Any] = field(default_factory=dict)  # given to every algorithm
    action_noise_std: float = 0.1
    make_kwargs: dict[str, Any] = field(default_factory=dict)  # for gym.make
    gym_id: str | None = None  # the registered id, where the benchmark's name is not it
    mbddpg: dict[str, Any] = field(default_factory=dict)  # this env's MBDDPG_KWARGS changes


COMMON = dict(
    learning_rate=1e-3,
    buffer_size=200_000,
    learning_starts=300,
    batch_size=256,
    tau=0.005,
    train_freq=1,
    gradient_steps=1,
    policy_kwargs=dict(net_arch=[400, 300]),
)

# On the reachers: one actor-critic update per env step, the models updated at each, and the
# critic's target corrected to the actor's action (without it V does not follow the actor's
# returns and ModelBasedDDPG never reaches -5; see RESULTS.md)
REACHER_MBDDPG: dict[str, Any] = dict(gradient_steps=1, model_train_freq=1, policy_correction=True)

ENVS: dict[str, EnvConfig] = {
    # rl-baselines3-zoo's Pendulum settings (gamma 0.98, noise 0.1), with a shorter warm-up
    "Pendulum-v1": EnvConfig(threshold=-200.0, steps=20_000, common=dict(COMMON, gamma=0.98)),
    "Reacher-v5": EnvConfig(
        threshold=-5.0, steps=50_000, common=dict(COMMON, gamma=0.98), mbddpg=REACHER_MBDDPG
    ),
    # This package's reacher with two links is Reacher-v5 (bit for bit); with three it has the
    # same reward and 0.2 m of arm, one more joint to coordinate and one more torque to pay for.
    "PlanarReacher-v0-3links": EnvConfig(
        threshold=-5.0,
        steps=50_000,
        common=dict(COMMON, gamma=0.98),
        make_kwargs=dict(n_links=3),
        gym_id="PlanarReacher-v0",
        mbddpg=REACHER_MBDDPG,
    ),
    # A balance task that ends by true terminations (the pole past 0.2 rad; 1000-step limit):
    # the termination model's env. SB3's DDPG with its defaults and noise 0.1 reaches a mean
    # return of 950 in about 9000 steps (issue 15).
    "InvertedPendulum-v5": EnvConfig(threshold=950.0, steps=20_000, common=dict(COMMON)),
}

# ModelBasedDDPG's own settings, tuned on Pendulum-v1 (seeds 0, 1): two actor-critic updates per
# env step, G/r/D_m updated every other env step, 300 model updates before the first actor
# update. ``EnvConfig.mbddpg`` changes them per env.
MBDDPG_KWARGS: dict[str, Any] = dict(
    gradient_steps=2,
    model_train_freq=4,
    model_warmup_steps=300,
    adversarial_weight=0.1,
    transition_critic_steps=1,
    policy_kwargs=dict(model_net_arch=[128, 128]),
)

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


def mbddpg_settings(env_changes: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    """ModelBasedDDPG's settings on an env: ``MBDDPG_KWARGS``, the env's changes
    (``EnvConfig.mbddpg``), then ``overrides`` (``--mbddpg-kwargs``)."""
    return {**MBDDPG_KWARGS, **env_changes, **overrides}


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
