"""The matched settings of the ModelBasedDDPG studies (:mod:`benchmarks.mbddpg_vs_ddpg`,
:mod:`benchmarks.mbddpg_unity_reacher`, :mod:`benchmarks.mbddpg_diagnostics`): the benchmark
envs, the settings the algorithms get, and the models built from them.

An env's recipe, ``coachgan_sb3/hyperparams/mbddpg.yml`` (rl-zoo3's format, what ``python -m
coachgan_sb3.zoo train --algo mbddpg`` trains with), holds only what every algorithm shares: its
:data:`SHARED_KEYS`, the actor/critic sizes, the Gaussian action noise and the budget.
ModelBasedDDPG's own settings are its constructor's defaults on every env (issue 15: one set of
defaults, not one per env), and ``--mbddpg-kwargs`` overrides them for an ablation. DDPG gets the
same shared settings and one gradient step per env step. TD3 and SAC are the reference points
with SB3's defaults: their constructors' own settings, TD3 with the env's Gaussian action noise
(SB3's default has none), SAC with its own entropy-driven exploration. To add an environment,
add its recipe there and an :func:`env_config` to ``ENVS`` here; the studies' ``--envs``/``--env``
then accept its name.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from stable_baselines3 import DDPG, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.vec_env import VecEnv

import coachgan_envs  # noqa: F401  (registers this package's ids)
from coachgan_sb3.hyperparams import model_kwargs, recipe
from coachgan_sb3.mbddpg import ModelBasedDDPG

#: The settings of a recipe that DDPG and ModelBasedDDPG share (with the actor/critic
#: ``net_arch`` of its ``policy_kwargs`` and its ``noise_std``), all a recipe may set.
SHARED_KEYS = (
    "learning_rate",
    "buffer_size",
    "learning_starts",
    "batch_size",
    "tau",
    "gamma",
    "train_freq",
)


@dataclass(frozen=True)
class EnvConfig:
    """One benchmark environment: its success threshold and the matched hyperparameters."""

    threshold: float  # mean return of a deterministic evaluation
    steps: int  # default training budget per run
    eval_freq: int = 1000  # env steps between evaluations, about a tenth of DDPG's steps to it
    common: dict[str, Any] = field(default_factory=dict)  # given to DDPG and ModelBasedDDPG
    action_noise_std: float = 0.1
    make_kwargs: dict[str, Any] = field(default_factory=dict)  # for gym.make
    gym_id: str | None = None  # the registered id, where the benchmark's name is not it


def env_config(gym_id: str, threshold: float, eval_freq: int = 1000) -> EnvConfig:
    """The benchmark env ``gym_id`` with ``threshold`` and ``eval_freq``, its settings from its
    recipe: the budget (``n_timesteps``), the env's arguments (``env_kwargs``) and the shared
    settings.

    Raises:
        ValueError: where the recipe sets anything else (ModelBasedDDPG's own settings are
            its constructor's defaults on every env).
    """
    entry = recipe("mbddpg", gym_id)
    if entry.get("noise_type") != "normal":
        raise ValueError(f"mbddpg.yml's {gym_id}: the benchmark's noise is 'normal'")
    own = model_kwargs(entry)  # every constructor argument of the recipe
    policy_kwargs = own.pop("policy_kwargs", {})
    common = {k: own.pop(k) for k in SHARED_KEYS if k in own}
    common.update(gradient_steps=1, policy_kwargs={"net_arch": policy_kwargs.pop("net_arch")})
    if own or policy_kwargs:
        raise ValueError(
            f"mbddpg.yml's {gym_id} sets {sorted(own) + sorted(policy_kwargs)}: a recipe holds "
            f"only the shared settings {list(SHARED_KEYS)} and policy_kwargs' net_arch "
            "(ModelBasedDDPG's own settings are its constructor's defaults on every env)"
        )
    return EnvConfig(
        threshold=threshold,
        steps=entry["n_timesteps"],
        eval_freq=eval_freq,
        common=common,
        action_noise_std=entry["noise_std"],
        make_kwargs=entry.get("env_kwargs", {}),
        gym_id=gym_id,
    )


ENVS: dict[str, EnvConfig] = {
    "Pendulum-v1": env_config("Pendulum-v1", threshold=-200.0, eval_freq=250),
    "Reacher-v5": env_config("Reacher-v5", threshold=-5.0),
    # This package's reacher with two links is Reacher-v5 (bit for bit); with three it has the
    # same reward and 0.2 m of arm, one more joint to coordinate and one more torque to pay for.
    "PlanarReacher-v0-3links": env_config("PlanarReacher-v0", threshold=-5.0),
    # A balance task that ends by true terminations (the pole past 0.2 rad; 1000-step limit):
    # the termination model's env. SB3's DDPG with its defaults and noise 0.1 reaches a mean
    # return of 950 in about 9000 steps (issue 15).
    "InvertedPendulum-v5": env_config("InvertedPendulum-v5", threshold=950.0, eval_freq=500),
    # Another: a double pendulum on a cart, the episode ending when its tip falls below 1 m. A
    # return of 9000 is about 1000 steps balanced; DDPG's returns jump there from under 1000.
    "InvertedDoublePendulum-v5": env_config(
        "InvertedDoublePendulum-v5", threshold=9000.0, eval_freq=500
    ),
}

ALGORITHMS: dict[str, type[BaseAlgorithm]] = {
    "ModelBasedDDPG": ModelBasedDDPG,
    "DDPG": DDPG,
    "TD3": TD3,
    "SAC": SAC,
}
#: The algorithms that get an env's shared settings; the others keep SB3's defaults.
MATCHED = ("ModelBasedDDPG", "DDPG")


def algorithm_kwargs(
    algo: str,
    common: dict[str, Any],
    overrides: dict[str, Any] | None = None,
    mbddpg_kwargs: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """``algo``'s settings: ``common`` (the env's shared settings) for DDPG and ModelBasedDDPG,
    nothing (SB3's defaults) for TD3 and SAC; then ``overrides`` (``--common-kwargs``) for every
    algorithm, and ``mbddpg_kwargs`` (``--mbddpg-kwargs``) for ModelBasedDDPG."""
    kwargs = copy.deepcopy(common) if algo in MATCHED else {}
    kwargs.update(copy.deepcopy(overrides or {}))
    if algo == "ModelBasedDDPG":
        own = copy.deepcopy(mbddpg_kwargs or {})
        # Model networks are added to the actor/critic sizes, not put in their place
        policy_kwargs = {**kwargs.get("policy_kwargs", {}), **own.pop("policy_kwargs", {})}
        kwargs.update(own)
        if policy_kwargs:
            kwargs["policy_kwargs"] = policy_kwargs
    return kwargs


def action_noise(algo: str, std: float, n_actions: int) -> NormalActionNoise | None:
    """The Gaussian exploration noise of ``std`` (of the action range's half-width) for the
    deterministic actors; none for SAC, which explores by its own entropy."""
    if algo == "SAC":
        return None
    return NormalActionNoise(np.zeros(n_actions), std * np.ones(n_actions))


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
    """``algo`` on one ``env_id`` env with its settings (:func:`algorithm_kwargs`; the
    overrides ``common_kwargs`` and ``mbddpg_kwargs``) and its exploration noise."""
    config = ENVS[env_id]
    env = make_env(env_id, seed)
    kwargs = algorithm_kwargs(algo, config.common, common_kwargs, mbddpg_kwargs)
    noise = action_noise(algo, config.action_noise_std, env.action_space.shape[0])
    return ALGORITHMS[algo]("MlpPolicy", env, **kwargs, action_noise=noise, seed=seed)
