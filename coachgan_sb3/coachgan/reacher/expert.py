"""The CoachGAN reacher expert: SB3's SAC with hindsight experience replay on
``PlanarReacherGoal-v0`` (torque control, its sparse reward).

The recipe is the SB3 zoo's SAC + HER for FetchReach (sparse reward, gamma 0.95, tau 0.05,
small networks), on joint observations normalised by ``VecNormalize`` (the joint speeds reach
tens of rad/s; the goals are left as they are, HER relabels them). Measured, with and without
the normalisation, in ``benchmarks/RESULTS.md`` (CoachGAN on the planar reachers).
"""

from __future__ import annotations

from typing import Any

from stable_baselines3 import SAC, HerReplayBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecNormalize

import coachgan_envs  # noqa: F401  (registers PlanarReacherGoal-v0)

EXPERT_ENV_ID = "PlanarReacherGoal-v0"
#: ``VecNormalize`` settings: the joint observations normalised, goals and rewards as they are.
VEC_NORMALIZE_KWARGS: dict[str, Any] = {
    "norm_obs": True,
    "norm_reward": False,
    "norm_obs_keys": ["observation"],
}
SAC_HER_KWARGS: dict[str, Any] = {
    "replay_buffer_class": HerReplayBuffer,
    "replay_buffer_kwargs": {"n_sampled_goal": 4, "goal_selection_strategy": "future"},
    "learning_starts": 1000,
    "batch_size": 256,
    "learning_rate": 1e-3,
    "gamma": 0.95,
    "tau": 0.05,
    "policy_kwargs": {"net_arch": [64, 64]},
}


def train_expert(
    total_timesteps: int = 20_000,
    seed: int = 0,
    n_links: int = 2,
    callback: BaseCallback | list[BaseCallback] | None = None,
    progress_bar: bool = False,
    verbose: int = 0,
    **sac_kwargs: Any,
) -> SAC:
    """Train the SAC + HER expert on an ``n_links`` ``PlanarReacherGoal-v0`` arm; its env
    (``model.get_env()``) is a ``VecNormalize``, so evaluate it on a plain env through
    :class:`~coachgan_sb3.coachgan.experts.NormalizedPolicy`.

    Args:
        total_timesteps: Env steps to train for.
        seed: Seed of the env and of SAC.
        n_links: Links of the expert's arm.
        callback: SB3 callback(s) for ``learn``.
        progress_bar: Show SB3's progress bar.
        verbose: SAC's verbosity.
        sac_kwargs: Override :data:`SAC_HER_KWARGS`.
    """
    venv = make_vec_env(EXPERT_ENV_ID, env_kwargs={"n_links": n_links}, seed=seed)
    venv = VecNormalize(venv, **VEC_NORMALIZE_KWARGS)
    model = SAC(
        "MultiInputPolicy",
        venv,
        seed=seed,
        device="cpu",
        verbose=verbose,
        **{**SAC_HER_KWARGS, **sac_kwargs},
    )
    return model.learn(total_timesteps, callback=callback, progress_bar=progress_bar)
