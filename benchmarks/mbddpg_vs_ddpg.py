"""ModelBasedDDPG against SB3's DDPG and TD3, side by side, with matched settings.

Every algorithm gets the same learning rate, replay buffer, batch size, warm-up
(``learning_starts``), discount, polyak coefficient, actor/critic sizes and Gaussian action noise
(``EnvConfig.common``, overridable with ``--common-kwargs``). DDPG and TD3 make one gradient step
per env step; ModelBasedDDPG its own number of them plus its model settings (``MBDDPG_KWARGS``,
changed per env by ``EnvConfig.mbddpg``, overridable with ``--mbddpg-kwargs``), which the
seconds-per-step ratio prices in. Each run is evaluated every ``--eval-freq`` env steps with
deterministic actions; ``steps_to_threshold`` is the first evaluation step whose mean return
reaches the env's threshold, ``seconds_per_step`` the training wall-clock per env step once
learning has started (evaluation excluded; torch on one thread so the algorithms are timed
alike).

Writes ``DIR/results.json`` shaped ``{env_id: {algorithm: {"steps_to_threshold": [per seed, null if
never], "seconds_per_step": [per seed]}}}``, ``DIR/curves.json`` (the evaluations) and
``DIR/learning_curves.png``, and prints a table with the ratios to DDPG.

Smoke run:   python benchmarks/mbddpg_vs_ddpg.py --envs Pendulum-v1 --seeds 0 --steps 3000
Benchmark:   python benchmarks/mbddpg_vs_ddpg.py --envs Pendulum-v1 Reacher-v5 \
                 PlanarReacher-v0-3links --seeds 0 1 2 --out benchmarks/results/mbddpg_vs_ddpg

To add an environment, add an ``EnvConfig`` to ``ENVS``; ``--envs`` then accepts its name.
"""

import argparse
import copy
import json
import os
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from stable_baselines3 import DDPG, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.noise import NormalActionNoise

import coachgan_envs  # noqa: F401  (registers this package's ids)
from coachgan_sb3.mbddpg import ModelBasedDDPG


@dataclass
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


class EvalRecorder(BaseCallback):
    """Deterministic evaluation every ``eval_freq`` env steps; times training without it."""

    def __init__(
        self, eval_env: Any, eval_freq: int, n_episodes: int, threshold: float, stop: bool
    ):
        super().__init__()
        self.eval_env = eval_env
        self.eval_freq = eval_freq
        self.n_episodes = n_episodes
        self.threshold = threshold
        self.stop = stop
        self.curve: list[tuple[int, float]] = []
        self.learning_start: tuple[int, float] | None = None  # (step, wall time)
        self.eval_seconds = 0.0  # spent evaluating since learning_start

    def _on_step(self) -> bool:
        if self.learning_start is None and self.num_timesteps > self.model.learning_starts:
            self.learning_start = (self.num_timesteps, time.perf_counter())
        if self.num_timesteps % self.eval_freq != 0:
            return True
        start = time.perf_counter()
        mean_return, _ = evaluate_policy(
            self.model, self.eval_env, n_eval_episodes=self.n_episodes, deterministic=True
        )
        if self.learning_start is not None:
            self.eval_seconds += time.perf_counter() - start
        self.curve.append((self.num_timesteps, float(mean_return)))
        return not (self.stop and mean_return >= self.threshold)

    def seconds_per_step(self) -> float | None:
        if self.learning_start is None:
            return None
        step, wall = self.learning_start
        steps = self.num_timesteps - step
        return (time.perf_counter() - wall - self.eval_seconds) / steps if steps > 0 else None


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
    env = make_vec_env(config.gym_id or env_id, n_envs=1, seed=seed, env_kwargs=config.make_kwargs)
    n_actions = env.action_space.shape[0]
    noise = NormalActionNoise(np.zeros(n_actions), config.action_noise_std * np.ones(n_actions))
    kwargs = algorithm_kwargs(
        algo, {**config.common, **common_kwargs}, mbddpg_settings(config.mbddpg, mbddpg_kwargs)
    )
    return ALGORITHMS[algo]("MlpPolicy", env, **kwargs, action_noise=noise, seed=seed)


def run(
    env_id: str,
    algo: str,
    seed: int,
    steps: int,
    eval_freq: int,
    eval_episodes: int,
    stop: bool,
    common_kwargs: dict[str, Any],
    mbddpg_kwargs: dict[str, Any],
) -> dict[str, Any]:
    config = ENVS[env_id]
    model = make_model(env_id, algo, seed, common_kwargs, mbddpg_kwargs)
    eval_env = make_vec_env(
        config.gym_id or env_id, n_envs=1, seed=seed + 10_000, env_kwargs=config.make_kwargs
    )
    recorder = EvalRecorder(eval_env, eval_freq, eval_episodes, config.threshold, stop)
    model.learn(steps, callback=recorder)
    reached = [s for s, ret in recorder.curve if ret >= config.threshold]
    return {
        "steps_to_threshold": reached[0] if reached else None,
        "seconds_per_step": recorder.seconds_per_step(),
        "curve": recorder.curve,
    }


def write_json_atomic(path: Path, data: Any) -> None:
    with tempfile.NamedTemporaryFile("w", dir=path.parent, delete=False, suffix=".tmp") as f:
        json.dump(data, f, indent=2)
    os.replace(f.name, path)


def plot(curves: dict[str, dict[str, list]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(curves), figsize=(6 * len(curves), 4), squeeze=False)
    for ax, (env_id, per_algo) in zip(axes[0], curves.items(), strict=True):
        for algo, runs in per_algo.items():
            for i, curve in enumerate(runs):
                if curve:
                    x, y = zip(*curve, strict=True)
                    color = f"C{list(ALGORITHMS).index(algo)}"
                    ax.plot(x, y, color=color, alpha=0.8, label=algo if i == 0 else None)
        ax.axhline(ENVS[env_id].threshold, color="k", linestyle="--", linewidth=1)
        ax.set(title=env_id, xlabel="env steps", ylabel="deterministic eval return")
        ax.legend()
    fig.tight_layout()
    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=100)
    os.replace(tmp, path)


def summarize(results: dict[str, dict[str, dict[str, list]]]) -> None:
    def median(values: list) -> float | None:
        known = [v for v in values if v is not None]
        return float(np.median(known)) if known and len(known) == len(values) else None

    header = ("env", "algorithm", "steps to threshold", "s/step", "steps/DDPG", "time/DDPG")
    print("{:<26}{:<16}{:<28}{:>9}{:>12}{:>11}".format(*header))
    for env_id, per_algo in results.items():
        ddpg = per_algo.get("DDPG")
        for algo, res in per_algo.items():
            steps, sps = median(res["steps_to_threshold"]), median(res["seconds_per_step"])
            ratios = []
            for key, value in (("steps_to_threshold", steps), ("seconds_per_step", sps)):
                base = median(ddpg[key]) if ddpg else None
                ratios.append(f"{value / base:.2f}" if value and base else "n/a")
            sps_text = f"{sps:.4f}" if sps else "n/a"
            print(
                f"{env_id:<26}{algo:<16}{str(res['steps_to_threshold']):<28}"
                f"{sps_text:>9}{ratios[0]:>12}{ratios[1]:>11}"
            )
    print("(ratios use the medians over seeds; n/a where a seed never reached the threshold)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", nargs="+", default=list(ENVS), choices=list(ENVS))
    parser.add_argument("--algos", nargs="+", default=list(ALGORITHMS), choices=list(ALGORITHMS))
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--steps", type=int, help="env steps per run (default: per env)")
    parser.add_argument("--eval-freq", type=int, default=1000)
    parser.add_argument("--eval-episodes", type=int, default=5)
    parser.add_argument(
        "--stop-at-threshold",
        action="store_true",
        help="end a run at its first evaluation reaching the threshold (saves time; cuts curves)",
    )
    parser.add_argument(
        "--common-kwargs",
        type=json.loads,
        default={},
        help="JSON overriding the matched settings of every algorithm, e.g. '{\"gamma\": 0.99}'",
    )
    parser.add_argument(
        "--mbddpg-kwargs",
        type=json.loads,
        default={},
        help="JSON overriding ModelBasedDDPG's settings on every env",
    )
    parser.add_argument("--out", type=Path, help="directory for results.json and the plots")
    args = parser.parse_args()

    th.set_num_threads(1)
    mbddpg_kwargs = {
        env_id: mbddpg_settings(ENVS[env_id].mbddpg, args.mbddpg_kwargs) for env_id in args.envs
    }
    results: dict[str, dict[str, dict[str, list]]] = {}
    curves: dict[str, dict[str, list]] = {}
    for env_id in args.envs:
        steps = args.steps or ENVS[env_id].steps
        results[env_id] = {
            a: {"steps_to_threshold": [], "seconds_per_step": []} for a in args.algos
        }
        curves[env_id] = {a: [] for a in args.algos}
        # Seeds outside, algorithms inside: a run cut short still has every algorithm on the
        # seeds it finished, and the files below are rewritten after every run.
        for seed in args.seeds:
            for algo in args.algos:
                out = run(
                    env_id,
                    algo,
                    seed,
                    steps,
                    args.eval_freq,
                    args.eval_episodes,
                    args.stop_at_threshold,
                    args.common_kwargs,
                    args.mbddpg_kwargs,
                )
                print(
                    f"{env_id} {algo} seed {seed}: threshold at {out['steps_to_threshold']}, "
                    f"{out['seconds_per_step']} s/step, curve {out['curve']}",
                    flush=True,
                )
                for key in ("steps_to_threshold", "seconds_per_step"):
                    results[env_id][algo][key].append(out[key])
                curves[env_id][algo].append(out["curve"])
                if args.out:
                    write_outputs(args.out, results, curves, args.common_kwargs, mbddpg_kwargs)
    summarize(results)
    if args.out:
        print(f"wrote {args.out}/results.json, curves.json, learning_curves.png")


def write_outputs(
    out: Path,
    results: dict[str, dict[str, dict[str, list]]],
    curves: dict[str, dict[str, list]],
    common_kwargs: dict[str, Any],
    mbddpg_kwargs: dict[str, dict[str, Any]],
) -> None:
    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(out / "results.json", results)
    write_json_atomic(
        out / "curves.json",
        {
            "command": sys.argv,
            "common_kwargs": common_kwargs,
            "mbddpg_kwargs": mbddpg_kwargs,  # per env
            "curves": curves,
        },
    )
    plot(curves, out / "learning_curves.png")


if __name__ == "__main__":
    main()
