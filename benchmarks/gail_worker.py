"""GAIL (the ``imitation`` package) on the expert demonstrations of
:mod:`benchmarks.mbddpg_demonstrations`, run by the python of the side venv that
:mod:`benchmarks.imitation_venv` builds (imitation 1.0.1, stable-baselines3 2.2.1, gymnasium 0.29).

It loads the study's ``.npz`` file of expert transitions, turns it into imitation
``Trajectory`` objects (:func:`episodes`: one per expert episode, its observations with the last
next observation appended), and trains imitation's standard GAIL: a PPO generator and a
``BasicRewardNet`` discriminator of (s, a) with its input normalised by running statistics
(``RunningNorm``), the settings given as JSON by the study (its ``GAIL_SETTINGS``). Every
``--eval-freq`` env steps (rounded down to whole GAIL rounds of PPO rollouts) it evaluates the
generator's deterministic policy on the env's own reward, ``--eval-episodes`` episodes of an env
seeded ``seed + 10_000`` as the study evaluates ModelBasedDDPG, and at the end writes ``--out``:
``{"curve": [[env steps, mean return], ...], "seconds": [training seconds before each
evaluation], "gym_id", "versions"}``. The env steps are the generator's (PPO's) transitions;
evaluations are not counted and their time is left out.

Reacher-v5 does not exist in gymnasium 0.29; its Reacher-v4 is the same MuJoCo model, reset
and time limit, but its observation has one more entry (the fingertip-to-target offset's z, which
is always 0) and its distance reward is taken before the physics step, not after. Wrapped in
:class:`ReacherV5FromV4` (that entry dropped, the reward computed after the step) it is
Reacher-v5 (``tests/test_mbddpg_demonstrations.py`` checks it step for step). Pendulum-v1 is
the same env in both gymnasium versions.

Only numpy and gymnasium are imported at the top, which both venvs have: the main venv's tests
import :func:`episodes` and :class:`ReacherV5FromV4`; stable-baselines3 and imitation are
imported where GAIL is trained. It never imports this package.

Command (what the study runs, one seed):
    .venv-imitation/bin/python benchmarks/gail_worker.py --demonstrations DIR/demonstrations/\\
        Pendulum-v1.npz --env Pendulum-v1 --seed 0 --steps 1000000 --eval-freq 10000 \\
        --eval-episodes 5 --settings '{"n_envs": 4, "ppo": {...}, "gail": {...}}' --out OUT.json
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

#: The arrays of the demonstrations file that :func:`episodes` reads.
DEMO_KEYS = ("observations", "actions", "next_observations", "dones", "episode_starts")
#: The envs this worker can make (:func:`make_env`).
ENV_IDS = ("Pendulum-v1", "Reacher-v5")


def episodes(data: Mapping[str, np.ndarray]) -> list[dict[str, Any]]:
    """The expert episodes of a demonstrations file's arrays, as imitation's ``Trajectory``
    takes them: per episode ``obs`` (its T observations and the last next observation, T + 1
    rows), ``acts`` (T rows) and ``terminal`` (whether it ended, as imitation's own rollouts
    mark an episode that ended by termination or time limit).

    Raises:
        ValueError: for missing arrays, arrays of different lengths, a first row that starts
            no episode, an episode that does not end, or transitions of an episode that do not
            chain (a next observation that is not the following observation).
    """
    missing = [key for key in DEMO_KEYS if key not in data]
    if missing:
        raise ValueError(f"demonstrations need the arrays {list(DEMO_KEYS)}, missing {missing}")
    arrays = {key: np.asarray(data[key]) for key in DEMO_KEYS}
    lengths = {key: len(a) for key, a in arrays.items()}
    if len(set(lengths.values())) != 1 or not lengths["observations"]:
        raise ValueError(f"demonstrations arrays must have one non-zero length, got {lengths}")
    starts = np.flatnonzero(arrays["episode_starts"])
    if len(starts) == 0 or starts[0] != 0:
        raise ValueError("demonstrations' episode_starts must be True at the first transition")
    ends = np.append(starts[1:], lengths["observations"])
    out = []
    for i, (start, end) in enumerate(zip(starts, ends, strict=True)):
        obs = arrays["observations"][start:end]
        next_obs = arrays["next_observations"][start:end]
        if not arrays["dones"][end - 1]:
            raise ValueError(f"demonstrations' episode {i} (rows {start}-{end - 1}) never ends")
        if not np.array_equal(obs[1:], next_obs[:-1]):
            raise ValueError(f"demonstrations' episode {i}: next_observations do not chain")
        out.append(
            {
                "obs": np.concatenate([obs, next_obs[-1:]]),
                "acts": arrays["actions"][start:end],
                "terminal": True,
            }
        )
    return out


class ReacherV5FromV4(gym.Wrapper):
    """gymnasium's Reacher-v4 as Reacher-v5: the observation without its 11th entry (the
    fingertip-to-target offset's z, always 0) and the reward of the state after the step
    (v4 takes the distance before it): -|fingertip - target| - |action|^2."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(10,), dtype=np.float64)

    def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        return obs[:10], info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        obs, _, terminated, truncated, info = self.env.step(action)
        reward_dist = -float(np.linalg.norm(obs[8:11]))  # the offset after the step
        reward_ctrl = -float(np.square(action).sum())
        info = {**info, "reward_dist": reward_dist, "reward_ctrl": reward_ctrl}
        return obs[:10], reward_dist + reward_ctrl, terminated, truncated, info


def make_env(env_id: str) -> gym.Env:
    """The env ``env_id`` in this gymnasium: Reacher-v5 from Reacher-v4 where it has no v5."""
    if env_id not in ENV_IDS:
        raise ValueError(f"env must be one of {ENV_IDS}, got {env_id!r}")
    if env_id == "Reacher-v5" and "Reacher-v5" not in gym.registry:
        return ReacherV5FromV4(gym.make("Reacher-v4"))
    return gym.make(env_id)


def train(
    demonstrations: Path,
    env_id: str,
    seed: int,
    steps: int,
    eval_freq: int,
    eval_episodes: int,
    settings: Mapping[str, Any],
    goal_return: float | None = None,
) -> dict[str, Any]:
    """GAIL on ``demonstrations`` for ``steps`` generator env steps (see the module docstring);
    with ``goal_return``, it stops at the first evaluation whose mean return reaches it."""
    import imitation
    import stable_baselines3
    import torch
    from imitation.algorithms.adversarial.gail import GAIL
    from imitation.data.types import Trajectory
    from imitation.rewards.reward_nets import BasicRewardNet
    from imitation.util import logger as imitation_logger
    from imitation.util.networks import RunningNorm
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.evaluation import evaluate_policy

    torch.set_num_threads(1)  # as the study's own runs
    with np.load(demonstrations) as data:
        trajectories = [Trajectory(infos=None, **episode) for episode in episodes(data)]
    made = make_env(env_id)
    gym_id = made.spec.id + (
        " as v5 (ReacherV5FromV4)" if isinstance(made, ReacherV5FromV4) else ""
    )
    venv = make_vec_env(lambda: make_env(env_id), n_envs=settings["n_envs"], seed=seed)
    eval_env = make_vec_env(lambda: make_env(env_id), n_envs=1, seed=seed + 10_000)
    generator = PPO("MlpPolicy", venv, seed=seed, verbose=0, **settings["ppo"])
    discriminator = BasicRewardNet(
        venv.observation_space, venv.action_space, normalize_input_layer=RunningNorm
    )
    with tempfile.TemporaryDirectory() as log_dir:
        trainer = GAIL(
            demonstrations=trajectories,
            venv=venv,
            gen_algo=generator,
            reward_net=discriminator,
            # No log files or printout: the curve is the result
            custom_logger=imitation_logger.configure(log_dir, format_strs=[]),
            **settings["gail"],
        )
        # GAIL trains in rounds of one PPO rollout (n_envs x n_steps env steps) each: whole
        # rounds between evaluations
        round_steps = trainer.gen_train_timesteps
        if steps < round_steps:
            raise ValueError(
                f"steps must be at least one GAIL round, {round_steps} env steps, got {steps}"
            )
        rounds = max(1, eval_freq // round_steps)
        curve: list[list[float]] = []
        seconds: list[float] = []
        trained = 0.0
        while (left := (steps - generator.num_timesteps) // round_steps) > 0:
            start = time.perf_counter()
            trainer.train(min(rounds, left) * round_steps)
            trained += time.perf_counter() - start
            mean_return, _ = evaluate_policy(
                generator, eval_env, n_eval_episodes=eval_episodes, deterministic=True
            )
            curve.append([generator.num_timesteps, float(mean_return)])
            seconds.append(trained)
            print(f"{generator.num_timesteps} env steps: return {mean_return:.2f}", flush=True)
            if goal_return is not None and mean_return >= goal_return:
                break
    return {
        "curve": curve,
        "seconds": seconds,
        "gym_id": gym_id,
        "steps_per_round": round_steps,
        "versions": {
            "imitation": imitation.__version__,
            "stable-baselines3": stable_baselines3.__version__,
            "gymnasium": gym.__version__,
            "torch": torch.__version__,
            "python": sys.version.split()[0],
        },
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demonstrations", type=Path, required=True, help="the study's .npz")
    parser.add_argument("--env", required=True, choices=ENV_IDS)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps", type=int, required=True, help="generator env steps at most")
    parser.add_argument("--eval-freq", type=int, default=10_000)
    parser.add_argument("--eval-episodes", type=int, default=5)
    parser.add_argument(
        "--settings",
        type=json.loads,
        required=True,
        help='JSON {"n_envs": N, "ppo": {PPO kwargs}, "gail": {GAIL kwargs}}',
    )
    parser.add_argument("--goal-return", type=float, help="stop at the first evaluation >= it")
    parser.add_argument("--out", type=Path, required=True, help="the JSON file of the result")
    args = parser.parse_args()
    for name in ("steps", "eval_freq", "eval_episodes"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    result = train(
        args.demonstrations,
        args.env,
        args.seed,
        args.steps,
        args.eval_freq,
        args.eval_episodes,
        args.settings,
        args.goal_return,
    )
    # Atomically, without this package's helper: a reader never sees half a file
    tmp = args.out.with_name(f".{args.out.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(result, indent=2))
    os.replace(tmp, args.out)


if __name__ == "__main__":
    main()
