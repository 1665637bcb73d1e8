"""ModelBasedDDPG learning from demonstrations alone, against GAIL on the same demonstrations.

Per env (Pendulum-v1, Reacher-v5):

1. **Expert**: SB3's TD3 with its defaults and the env's Gaussian action noise (0.1), as the
   ModelBasedDDPG benchmark's TD3 (:mod:`benchmarks.mbddpg_setup`), trained for
   :data:`EXPERT_STEPS` (``--expert-steps``) env steps with seed ``--expert-seed``; saved to
   ``DIR/experts/<env>.zip`` with its settings in ``DIR/experts/<env>.json``.
2. **Demonstrations**: ``--demo-episodes`` (20) deterministic episodes of the expert, the i-th
   reset with seed :data:`DEMO_SEED` + i, in ``DIR/demonstrations/<env>.npz``: the arrays
   ``observations``, ``actions``, ``rewards``, ``next_observations`` (the real next states, also
   at an episode's end), ``terminated``, ``dones`` (terminated or truncated),
   ``episode_starts``, ``episode_returns`` and ``episode_seeds``. R_expert is the mean of
   ``episode_returns``; R_random the mean return of ``--random-episodes`` (50) episodes of
   uniformly random actions (seeded, :data:`RANDOM_SEED` + i). A return R is reported
   normalised, (R - R_random) / (R_expert - R_random); the goal is 0.9 (:data:`GOAL`).
3. **ModelBasedDDPG** with ``demonstrations=`` that file and ``demo_reward="replace"``: it
   never sees the env's reward, only L(s') - L(s) from its expert-state critic. Otherwise the
   benchmark's settings for the env (``mbddpg_setup.make_model``: the recipe's shared settings
   and ModelBasedDDPG's defaults; ``--common-kwargs``/``--mbddpg-kwargs`` override them),
   ``--steps`` env steps (default the env's benchmark budget).
4. **GAIL** from ``imitation`` 1.0.1 on the same file, in its own venv (it pins gymnasium
   0.29 and stable-baselines3 2.2.1; build it with ``python -m benchmarks.imitation_venv``),
   run by :mod:`benchmarks.gail_worker` as a subprocess: imitation's standard GAIL, a
   ``BasicRewardNet`` discriminator of (s, a) (input normalised by ``RunningNorm``, 4
   discriminator updates per round as imitation's scripts) and a PPO generator with
   rl-baselines3-zoo's tuned PPO settings for the env (:data:`GAIL_SETTINGS`; Reacher's are the
   zoo's Reacher-v2 ones without its VecNormalize, as GAIL's reward is the discriminator's),
   ``--gail-steps`` env steps (1e6, imitation's scripts' default budget). gymnasium 0.29 has no
   Reacher-v5: GAIL runs on its Reacher-v4 wrapped as v5 (the same model and reset; the wrapper
   drops v4's always-zero 11th observation entry and takes the distance reward after the step,
   as v5 does), step for step the same env (``tests/test_mbddpg_demonstrations.py``). GAIL sees
   the expert's actions, ModelBasedDDPG only its states.

Both are evaluated on the env's own reward with deterministic actions, ``--eval-episodes``
episodes of an env seeded ``seed + 10_000``: ModelBasedDDPG every ``--eval-freq`` env steps,
GAIL every ``--gail-eval-freq`` (in whole GAIL rounds: 8192 steps on Pendulum, 9728 on
Reacher). Per run: ``steps_to_goal``, the first evaluation's env steps whose normalised return
is >= 0.9 (null if none), ``seconds_to_goal``, its training wall-clock (evaluations left out),
and the curves. ``--stop-at-goal`` ends a run there.

Writes ``DIR/results.json`` (``{"command", "settings", "machine", "goal", "envs": {env:
{"R_random", "R_expert", "goal_return" (the return at 0.9), "zero_action_return" and
"zero_action_normalised" (no torque at all, for scale: on Reacher-v5 it saves the random
policy's control cost and lands near the goal), "expert", "methods": {method:
{"median_steps_to_goal", "median_seconds_to_goal", "per_seed": [{"seed", "steps_to_goal",
"seconds_to_goal", "curve": [[env steps, normalised return], ...], "returns": [[env steps,
return], ...], "seconds": [training seconds at each evaluation]}]}}, "gail_steps_over_mbddpg"}}}``)
and ``DIR/normalised_return.png`` (normalised return against env steps, both methods, one panel
per env), and prints a table of the medians over seeds (a seed that never reached 0.9 counting
as the slowest) and GAIL's steps over ModelBasedDDPG's.

The (env, method, seed) runs are a grid (:mod:`benchmarks.sweep`: Ray tasks on this machine's
cores, or ``--serial``), each finished run kept in ``DIR/runs/``; the expert and its
demonstrations are made before it, once: a rerun with the same ``--out`` reuses the expert,
its demonstrations and the finished runs, and runs only what is missing (an expert file
trained with other settings is refused).

Smoke run:  python -m benchmarks.mbddpg_demonstrations --envs Pendulum-v1 --seeds 0 \\
                --expert-steps 5000 --steps 3000 --gail-steps 20000 --out /tmp/demos
Study:      python -m benchmarks.imitation_venv  # once
            python -m benchmarks.mbddpg_demonstrations --envs Pendulum-v1 Reacher-v5 \\
                --seeds 0 1 2 --out benchmarks/results/mbddpg_demonstrations
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import subprocess
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3 import TD3

from benchmarks import gail_worker
from benchmarks.figures import pyplot, save_figure
from benchmarks.harness import (
    add_kwargs_option,
    args_record,
    command_line,
    machine,
    print_table,
    study_parser,
    write_json,
)
from benchmarks.imitation_venv import DEFAULT_PATH as IMITATION_VENV
from benchmarks.imitation_venv import venv_python
from benchmarks.mbddpg_setup import ENVS, make_model
from benchmarks.mbddpg_vs_ddpg import learn_evaluated, median
from benchmarks.sweep import Run, SweepOptions, add_sweep_options, run_grid
from coachgan_envs.atomic import atomic_write

#: The study's envs: the ones the GAIL worker can make in gymnasium 0.29.
ENV_IDS = gail_worker.ENV_IDS
METHODS = ("ModelBasedDDPG", "GAIL")
#: The normalised return a method must reach.
GOAL = 0.9
#: The TD3 expert's env steps per env: TD3 reaches the benchmark's thresholds (-200, -5) in
#: about 6k and 9k-17k steps (benchmarks/RESULTS.md); these leave it well past them.
EXPERT_STEPS = {"Pendulum-v1": 20_000, "Reacher-v5": 50_000}
#: Where the resets' seeds of the expert's and the random policy's episodes start (the i-th
#: episode: + i), apart from the runs' seeds and their evaluation envs' (seed + 10_000).
DEMO_SEED = 1_000_000
RANDOM_SEED = 2_000_000
#: GAIL's settings per env (gail_worker): PPO's are rl-baselines3-zoo's tuned ones for the env
#: (Reacher: its Reacher-v2 entry, less VecNormalize); GAIL's imitation's scripts' defaults
#: (4 discriminator updates per round; the generator buffer one round), the demonstration
#: batch 1024 where the 20 episodes hold enough transitions (Pendulum 4000, Reacher 1000).
GAIL_SETTINGS: dict[str, dict[str, Any]] = {
    "Pendulum-v1": {
        "n_envs": 4,
        "ppo": {
            "n_steps": 1024,
            "gae_lambda": 0.95,
            "gamma": 0.9,
            "n_epochs": 10,
            "ent_coef": 0.0,
            "learning_rate": 1e-3,
            "clip_range": 0.2,
            "use_sde": True,
            "sde_sample_freq": 4,
        },
        "gail": {"demo_batch_size": 1024, "n_disc_updates_per_round": 4},
    },
    "Reacher-v5": {
        "n_envs": 1,
        "ppo": {
            "n_steps": 512,
            "batch_size": 32,
            "gamma": 0.9,
            "learning_rate": 0.000104019,
            "ent_coef": 7.52585e-08,
            "clip_range": 0.3,
            "n_epochs": 5,
            "gae_lambda": 1.0,
            "max_grad_norm": 0.9,
            "vf_coef": 0.950368,
        },
        "gail": {"demo_batch_size": 512, "n_disc_updates_per_round": 4},
    },
}
#: ModelBasedDDPG's settings this study sets itself (not through --mbddpg-kwargs).
OWN_SETTINGS = ("demonstrations", "demo_reward")


# --- the expert, its demonstrations and the reference returns ----------------------------


def make_gym_env(env_id: str) -> gym.Env:
    """One plain (not vectorised) ``env_id`` env, as the benchmark makes it."""
    config = ENVS[env_id]
    return gym.make(config.gym_id or env_id, **config.make_kwargs)


def baseline_returns(
    env_id: str, episodes: int, seed: int, act: Callable[[gym.Env], np.ndarray]
) -> list[float]:
    """The returns of ``episodes`` episodes of the actions ``act(env)``, the i-th reset with
    ``seed + i`` and the action space seeded ``seed``."""
    env = make_gym_env(env_id)
    env.action_space.seed(seed)
    returns = []
    for i in range(episodes):
        env.reset(seed=seed + i)
        total, done = 0.0, False
        while not done:
            _, reward, terminated, truncated, _ = env.step(act(env))
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
    env.close()
    return returns


def random_returns(env_id: str, episodes: int, seed: int) -> list[float]:
    """The returns of uniformly random actions (:func:`baseline_returns`): R_random's."""
    return baseline_returns(env_id, episodes, seed, lambda env: env.action_space.sample())


def zero_action_returns(env_id: str, episodes: int, seed: int) -> list[float]:
    """The returns of no action at all (zero torques): not in the normalisation, but where it
    puts a policy that only saves the control cost (on Reacher close to the goal)."""
    return baseline_returns(env_id, episodes, seed, lambda env: np.zeros(env.action_space.shape))


def record_demonstrations(
    expert: TD3, env_id: str, episodes: int, seed: int
) -> dict[str, np.ndarray]:
    """``episodes`` deterministic episodes of ``expert``, the i-th reset with ``seed + i``, as
    the arrays of the demonstrations file (see the module docstring)."""
    env = make_gym_env(env_id)
    rows: dict[str, list] = {
        k: []
        for k in ("observations", "actions", "rewards", "next_observations", "terminated", "dones")
    }
    starts, returns = [], []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        total, done = 0.0, False
        starts.append(len(rows["observations"]))
        while not done:
            action, _ = expert.predict(obs, deterministic=True)
            next_obs, reward, terminated, truncated, _ = env.step(action)
            done = terminated or truncated
            for key, value in zip(
                rows, (obs, action, reward, next_obs, terminated, done), strict=True
            ):
                rows[key].append(value)
            total += float(reward)
            obs = next_obs
        returns.append(total)
    env.close()
    arrays = {key: np.asarray(values) for key, values in rows.items()}
    arrays["rewards"] = arrays["rewards"].astype(np.float64)
    arrays["episode_starts"] = np.zeros(len(arrays["dones"]), dtype=bool)
    arrays["episode_starts"][starts] = True
    arrays["episode_returns"] = np.asarray(returns)
    arrays["episode_seeds"] = seed + np.arange(episodes)
    return arrays


def save_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    with atomic_write(path) as f:
        np.savez(f, **arrays)


def prepare_expert(
    env_id: str, out: Path, steps: int, seed: int, demo_episodes: int, random_episodes: int
) -> dict[str, Any]:
    """The env's expert and demonstrations in ``out`` (made, or those already there) and the
    reference returns.

    An expert already in ``out/experts/`` is used as it is (its settings file, where there is
    one, must hold ``steps`` and ``seed``); its demonstrations file too, unless the expert was
    trained now (the file would be another expert's). R_random is computed each time (a few
    seconds, the same numbers for the same seed).

    Returns:
        ``{"R_random", "R_expert", "random_returns", "expert_returns", "zero_action_return"
        (:func:`zero_action_returns`' mean), "zero_action_normalised", "demonstrations" (the
        file), "transitions", "expert": {"file", "steps", "seed", "seconds", "trained_now"}}``.

    Raises:
        ValueError: where the expert's settings file in ``out`` holds other settings, or the
            demonstrations file holds another number of episodes, or the expert is no better
            than random (normalised returns would mean nothing).
    """
    settings = {"env_id": env_id, "algorithm": "TD3", "steps": steps, "seed": seed}
    # Absolute: the runs may run in other working directories (Ray workers, the GAIL worker)
    out = out.resolve()
    expert_file = out / "experts" / f"{env_id}.zip"
    settings_file = expert_file.with_suffix(".json")
    demo_file = out / "demonstrations" / f"{env_id}.npz"
    trained_now = not expert_file.exists()
    if trained_now:
        print(f"{env_id}: training the TD3 expert, {steps} env steps (seed {seed})", flush=True)
        expert = make_model(env_id, "TD3", seed, {}, {})
        start = time.perf_counter()
        expert.learn(steps)
        record = {**settings, "seconds": time.perf_counter() - start}
        with atomic_write(expert_file) as f:
            expert.save(f)
        write_json(settings_file, record)
    else:
        record = json.loads(settings_file.read_text()) if settings_file.exists() else {}
        kept = {key: record[key] for key in settings if key in record}
        if record and kept != settings:
            raise ValueError(
                f"{expert_file} was trained with {kept} ({settings_file}), this run asks for "
                f"{settings}: give another --out, or delete both files to train it again"
            )
        print(f"{env_id}: the expert in {expert_file} ({record or 'no settings file'})")
        expert = TD3.load(expert_file, device="cpu")
    if trained_now or not demo_file.exists():
        print(f"{env_id}: recording {demo_episodes} expert episodes in {demo_file}", flush=True)
        save_npz(demo_file, record_demonstrations(expert, env_id, demo_episodes, DEMO_SEED))
    with np.load(demo_file) as data:
        expert_returns = data["episode_returns"].tolist()
        transitions = len(data["observations"])
    if len(expert_returns) != demo_episodes:
        raise ValueError(
            f"{demo_file} holds {len(expert_returns)} expert episodes, this run asks for "
            f"--demo-episodes {demo_episodes}: give another --out, or delete it to record again"
        )
    random = random_returns(env_id, random_episodes, RANDOM_SEED)
    r_expert, r_random = float(np.mean(expert_returns)), float(np.mean(random))
    r_zero = float(np.mean(zero_action_returns(env_id, random_episodes, RANDOM_SEED)))
    if r_expert <= r_random:
        raise ValueError(
            f"{env_id}: the expert's mean return {r_expert:.2f} is not above the random "
            f"policy's {r_random:.2f}: train it longer (--expert-steps, in another --out)"
        )
    return {
        "R_random": r_random,
        "R_expert": r_expert,
        "random_returns": random,
        "expert_returns": expert_returns,
        "zero_action_return": r_zero,
        "zero_action_normalised": normalised(r_zero, r_random, r_expert),
        "demonstrations": str(demo_file),
        "transitions": transitions,
        "expert": {
            "file": str(expert_file),
            "steps": record.get("steps"),
            "seed": record.get("seed"),
            "seconds": record.get("seconds"),
            "trained_now": trained_now,
        },
    }


# --- the runs -----------------------------------------------------------------------------


def normalised(value: float, r_random: float, r_expert: float) -> float:
    """(R - R_random) / (R_expert - R_random): 0 for the random policy, 1 for the expert."""
    return (value - r_random) / (r_expert - r_random)


def goal_return(r_random: float, r_expert: float) -> float:
    """The return whose :func:`normalised` value is :data:`GOAL`."""
    return r_random + GOAL * (r_expert - r_random)


def goal_result(
    returns: list[list[float]], seconds: list[float], r_random: float, r_expert: float
) -> dict[str, Any]:
    """A run's result from its evaluations (``[[env steps, mean return], ...]``, each after
    ``seconds`` of training): the normalised curve and the first evaluation at the goal."""
    curve = [[step, normalised(ret, r_random, r_expert)] for step, ret in returns]
    reached = [i for i, (_, value) in enumerate(curve) if value >= GOAL]
    return {
        "steps_to_goal": curve[reached[0]][0] if reached else None,
        "seconds_to_goal": seconds[reached[0]] if reached else None,
        "curve": curve,
        "returns": returns,
        "seconds": seconds,
    }


def mbddpg_run(
    env_id: str,
    seed: int,
    steps: int,
    eval_freq: int,
    eval_episodes: int,
    stop: bool,
    common_kwargs: dict[str, Any],
    mbddpg_kwargs: dict[str, Any],
    r_random: float,
    r_expert: float,
    demonstrations: str,
) -> dict[str, Any]:
    """ModelBasedDDPG on the demonstration reward alone (``demo_reward="replace"``), evaluated
    on the env's own reward; ``stop`` ends it at the first evaluation at the goal."""
    own = {**mbddpg_kwargs, "demonstrations": demonstrations, "demo_reward": "replace"}
    model = make_model(env_id, "ModelBasedDDPG", seed, common_kwargs, own)
    evaluation, timer = learn_evaluated(
        model,
        env_id,
        seed,
        steps,
        eval_freq,
        eval_episodes,
        goal_return(r_random, r_expert) if stop else None,
    )
    result = goal_result(evaluation.curve, evaluation.seconds, r_random, r_expert)
    return {**result, "seconds_per_step": timer.seconds_per_step()}


def gail_run(
    env_id: str,
    seed: int,
    steps: int,
    eval_freq: int,
    eval_episodes: int,
    stop: bool,
    settings: dict[str, Any],
    r_random: float,
    r_expert: float,
    demonstrations: str,
    python: str,
) -> dict[str, Any]:
    """GAIL on the demonstrations, in the side venv's ``python`` (:mod:`benchmarks.gail_worker`).

    Raises:
        RuntimeError: where the worker fails, with the end of what it printed.
    """
    with tempfile.TemporaryDirectory() as tmp:
        result_file = Path(tmp) / "gail.json"
        command = [
            python,
            gail_worker.__file__,
            *("--demonstrations", demonstrations, "--env", env_id, "--seed", str(seed)),
            *("--steps", str(steps), "--eval-freq", str(eval_freq)),
            *("--eval-episodes", str(eval_episodes), "--settings", json.dumps(settings)),
            *(("--goal-return", str(goal_return(r_random, r_expert))) if stop else ()),
            *("--out", str(result_file)),
        ]
        # One thread, as the study's other runs; no progress bars in the captured output
        env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "TQDM_DISABLE": "1"}
        env.pop("PYTHONPATH", None)  # nothing of the main venv's
        done = subprocess.run(command, capture_output=True, text=True, env=env)
        if done.returncode != 0:
            raise RuntimeError(
                f"the GAIL worker failed (exit {done.returncode}) on {env_id}, seed {seed}: "
                f"{' '.join(command)}\n{done.stdout[-3000:]}{done.stderr[-3000:]}"
            )
        worker = json.loads(result_file.read_text())
    result = goal_result(worker.pop("curve"), worker.pop("seconds"), r_random, r_expert)
    return {**result, **worker}


# --- the report ---------------------------------------------------------------------------


def steps_ratio(envs: dict[str, Any], env_id: str, budget: int | None) -> str:
    """GAIL's median steps to the goal over ModelBasedDDPG's: ``">x"`` where GAIL's median
    seed never reached it (its budget over ModelBasedDDPG's median), ``"n/a"`` where
    ModelBasedDDPG's did not or a method did not run."""
    methods = envs[env_id]["methods"]
    if set(METHODS) - set(methods):
        return "n/a"
    gail, mbddpg = (methods[m]["median_steps_to_goal"] for m in ("GAIL", "ModelBasedDDPG"))
    if mbddpg is None:
        return "n/a"
    if gail is None:
        return f">{budget / mbddpg:.1f}" if budget else "n/a"
    return f"{gail / mbddpg:.2f}"


def summarize(envs: dict[str, Any]) -> None:
    def rows():
        for env_id, per_env in envs.items():
            for method, res in per_env["methods"].items():
                steps = [r["steps_to_goal"] for r in res["per_seed"]]
                best = [
                    max((v for _, v in r["curve"]), default=float("nan")) for r in res["per_seed"]
                ]
                secs = res["median_seconds_to_goal"]
                yield (
                    env_id,
                    method,
                    str(steps),
                    str(res["median_steps_to_goal"]),
                    f"{secs:.0f}" if secs is not None else "n/a",
                    ", ".join(f"{b:.2f}" for b in best),
                    per_env["gail_steps_over_mbddpg"] if method == "GAIL" else "",
                )

    print_table(
        [
            ("env", "<12"),
            ("method", "<15"),
            (f"steps to {GOAL} (per seed)", "<28"),
            ("median", ">9"),
            ("s to it", ">8"),
            ("best normalised", "<20"),
            ("steps/MBDDPG", ">12"),
        ],
        rows(),
    )
    print(
        f"(normalised return (R - R_random) / (R_expert - R_random); medians over seeds, a seed "
        f"that never reached {GOAL} counting as the slowest)"
    )


def plot(envs: dict[str, Any], path: Path) -> None:
    plt = pyplot()
    fig, axes = plt.subplots(1, len(envs), figsize=(6 * len(envs), 4), squeeze=False)
    for ax, (env_id, per_env) in zip(axes[0], envs.items(), strict=True):
        for method, res in per_env["methods"].items():
            for i, run in enumerate(res["per_seed"]):
                if run["curve"]:
                    x, y = zip(*run["curve"], strict=True)
                    color = f"C{METHODS.index(method)}"
                    ax.plot(x, y, color=color, alpha=0.8, label=method if i == 0 else None)
        ax.axhline(GOAL, color="k", linestyle="--", linewidth=1)
        ax.axhline(1.0, color="k", linestyle=":", linewidth=1)
        ax.set_xscale("log")
        ax.set(
            title=f"{env_id} (R_random {per_env['R_random']:.1f}, R_expert "
            f"{per_env['R_expert']:.1f})",
            xlabel="env steps (log scale)",
            ylabel="normalised return",
        )
        ax.legend()
    fig.tight_layout()
    save_figure(fig, path, dpi=100)


# --- the command line ---------------------------------------------------------------------


def positive(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text}")
    return value


def gail_settings(env_id: str, overrides: dict[str, Any]) -> dict[str, Any]:
    """:data:`GAIL_SETTINGS` of ``env_id`` with ``overrides`` (``--gail-kwargs``) merged into
    each of its sections."""
    settings = copy.deepcopy(GAIL_SETTINGS[env_id])
    unknown = set(overrides) - set(settings)
    if unknown:
        raise ValueError(
            f"--gail-kwargs may set {sorted(settings)} (PPO's and GAIL's keyword arguments "
            f"under 'ppo' and 'gail'), got {sorted(unknown)}"
        )
    for key, value in overrides.items():
        settings[key] = {**settings[key], **value} if isinstance(value, dict) else value
    return settings


def main() -> None:
    parser = study_parser(__doc__)
    parser.add_argument("--envs", nargs="+", default=list(ENV_IDS), choices=ENV_IDS)
    parser.add_argument("--methods", nargs="+", default=list(METHODS), choices=METHODS)
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument(
        "--steps", type=positive, help="ModelBasedDDPG's env steps per run (default: the env's)"
    )
    parser.add_argument("--gail-steps", type=positive, default=1_000_000)
    parser.add_argument("--eval-freq", type=positive, default=1000, help="ModelBasedDDPG's")
    parser.add_argument("--gail-eval-freq", type=positive, default=10_000)
    parser.add_argument("--eval-episodes", type=positive, default=5)
    parser.add_argument(
        "--stop-at-goal", action="store_true", help=f"end a run at its first evaluation >= {GOAL}"
    )
    parser.add_argument(
        "--expert-steps", type=positive, help=f"TD3's env steps (default: {EXPERT_STEPS})"
    )
    parser.add_argument("--expert-seed", type=int, default=0)
    parser.add_argument("--demo-episodes", type=positive, default=20)
    parser.add_argument("--random-episodes", type=positive, default=50)
    add_kwargs_option(
        parser, "--common-kwargs", help="JSON overriding ModelBasedDDPG's shared settings"
    )
    add_kwargs_option(parser, "--mbddpg-kwargs", help="JSON overriding ModelBasedDDPG's own")
    add_kwargs_option(
        parser,
        "--gail-kwargs",
        help='JSON merged into GAIL_SETTINGS, e.g. \'{"ppo": {"n_steps": 256}}\'',
    )
    parser.add_argument(
        "--imitation-venv",
        type=Path,
        default=IMITATION_VENV,
        help=f"the side venv GAIL runs in (default {IMITATION_VENV})",
    )
    parser.add_argument(
        "--out", type=Path, required=True, help="folder for the experts, results and runs"
    )
    add_sweep_options(parser)
    args = parser.parse_args()
    if set(OWN_SETTINGS) & set(args.mbddpg_kwargs):
        parser.error(f"--mbddpg-kwargs must not set {list(OWN_SETTINGS)}: this study sets them")
    try:
        gail = {env_id: gail_settings(env_id, args.gail_kwargs) for env_id in args.envs}
        # Before any expert trains: GAIL needs its venv
        python = str(venv_python(args.imitation_venv)) if "GAIL" in args.methods else ""
    except (ValueError, FileNotFoundError) as err:
        parser.error(str(err))

    th.set_num_threads(1)
    try:
        references = {
            env_id: prepare_expert(
                env_id,
                args.out,
                args.expert_steps or EXPERT_STEPS[env_id],
                args.expert_seed,
                args.demo_episodes,
                args.random_episodes,
            )
            for env_id in args.envs
        }
    except ValueError as err:  # files of other settings, or an expert no better than random
        raise SystemExit(f"error: {err}") from None
    for env_id, ref in references.items():
        print(
            f"{env_id}: R_random {ref['R_random']:.2f}, R_expert {ref['R_expert']:.2f} (no "
            f"action: {ref['zero_action_return']:.2f}, normalised "
            f"{ref['zero_action_normalised']:.2f})"
        )

    def grid_run(env_id: str, method: str, seed: int) -> Run:
        ref = references[env_id]
        # The reference returns name the expert: a run of another expert is another run
        shared = dict(
            env_id=env_id,
            seed=seed,
            eval_episodes=args.eval_episodes,
            stop=args.stop_at_goal,
            r_random=ref["R_random"],
            r_expert=ref["R_expert"],
        )
        if method == "ModelBasedDDPG":
            fn, kwargs = (
                mbddpg_run,
                dict(
                    steps=args.steps or ENVS[env_id].steps,
                    eval_freq=args.eval_freq,
                    common_kwargs=args.common_kwargs,
                    mbddpg_kwargs=args.mbddpg_kwargs,
                ),
            )
            where = {}
        else:
            fn, kwargs = (
                gail_run,
                dict(steps=args.gail_steps, eval_freq=args.gail_eval_freq, settings=gail[env_id]),
            )
            where = {"python": python}
        return Run(
            f"{env_id}/{method}/seed{seed}",
            fn,
            {**shared, **kwargs},
            # Where the files are, not what is computed: a moved --out is the same run
            untracked={"demonstrations": ref["demonstrations"], **where},
        )

    runs = [
        grid_run(env_id, method, seed)
        for env_id in args.envs
        for seed in args.seeds
        for method in args.methods
    ]
    finished = run_grid(runs, args.out, SweepOptions.from_args(args))

    envs: dict[str, Any] = {}
    for env_id, ref in references.items():
        methods = {}
        for method in args.methods:
            per_seed = [
                {"seed": seed, **finished[f"{env_id}/{method}/seed{seed}"]} for seed in args.seeds
            ]
            steps = [r["steps_to_goal"] for r in per_seed]
            seconds = [r["seconds_to_goal"] for r in per_seed]
            methods[method] = {
                "median_steps_to_goal": median(steps),
                "median_seconds_to_goal": median(seconds),
                "per_seed": per_seed,
            }
        envs[env_id] = {
            **{k: ref[k] for k in ("R_random", "R_expert")},
            "goal_return": goal_return(ref["R_random"], ref["R_expert"]),
            **{k: v for k, v in ref.items() if k not in ("R_random", "R_expert")},
            "methods": methods,
        }
        envs[env_id]["gail_steps_over_mbddpg"] = steps_ratio(envs, env_id, args.gail_steps)
    summarize(envs)
    settings = {
        **args_record(args),
        "expert_steps": {e: args.expert_steps or EXPERT_STEPS[e] for e in args.envs},
        "mbddpg_steps": {e: args.steps or ENVS[e].steps for e in args.envs},
        "gail_settings": gail,
        "demo_seed": DEMO_SEED,
        "random_seed": RANDOM_SEED,
    }
    payload = {
        "command": command_line(),
        "settings": settings,
        "machine": machine(),
        "goal": GOAL,
        "envs": envs,
    }
    write_json(args.out / "results.json", payload)
    plot(envs, args.out / "normalised_return.png")
    print(f"wrote {args.out}/results.json, normalised_return.png")


if __name__ == "__main__":
    main()
