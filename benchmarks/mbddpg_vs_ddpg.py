"""ModelBasedDDPG against SB3's DDPG and TD3, side by side, with matched settings.

Every algorithm gets the same learning rate, replay buffer, batch size, warm-up
(``learning_starts``), discount, polyak coefficient, actor/critic sizes and Gaussian action noise
(``EnvConfig.common`` in :mod:`benchmarks.mbddpg_setup`, overridable with ``--common-kwargs``).
DDPG and TD3 make one gradient step per env step; ModelBasedDDPG its own number of them plus its
model settings (``EnvConfig.mbddpg``, the rest of the env's recipe, overridable with
``--mbddpg-kwargs``), which the seconds-per-step ratio prices in. Each run is evaluated every
``--eval-freq`` env steps with deterministic actions; ``steps_to_threshold`` is the first
evaluation step whose mean return reaches the env's threshold, ``seconds_per_step`` the training
wall-clock per env step once learning has started (evaluation excluded; torch on one thread so
the algorithms are timed alike).

Writes ``DIR/results.json`` shaped ``{env_id: {algorithm: {"steps_to_threshold": [per seed, null if
never], "seconds_per_step": [per seed]}}}``, ``DIR/curves.json`` (the evaluations) and
``DIR/learning_curves.png``, and prints a table with the ratios to DDPG.

The (env, seed, algorithm) runs are a grid (:mod:`benchmarks.sweep`): as Ray tasks on this
machine's cores where Ray is installed, one after another with ``--serial``, on a cluster with
``--ray-address``; with ``--out`` each finished run is kept in ``DIR/runs/`` and the same command
again runs only the missing ones. The results do not depend on how the grid ran.

Smoke run:   python -m benchmarks.mbddpg_vs_ddpg --envs Pendulum-v1 --seeds 0 --steps 3000
Benchmark:   python -m benchmarks.mbddpg_vs_ddpg --envs Pendulum-v1 Reacher-v5 \
                 PlanarReacher-v0-3links --seeds 0 1 2 --out benchmarks/results/mbddpg_vs_ddpg

To add an environment, add an ``EnvConfig`` to ``mbddpg_setup.ENVS``; ``--envs`` then accepts
its name.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.callbacks import (
    CallbackList,
    EvalCallback,
    StopTrainingOnRewardThreshold,
)

from benchmarks.callbacks import LearningTimer, run_logger
from benchmarks.figures import pyplot, save_figure
from benchmarks.harness import (
    add_kwargs_option,
    command_line,
    print_table,
    study_parser,
    write_json,
)
from benchmarks.mbddpg_setup import ALGORITHMS, ENVS, make_env, make_model, mbddpg_settings
from benchmarks.sweep import Run, SweepOptions, add_sweep_options, run_grid


class TimedEvalCallback(EvalCallback):
    """SB3's ``EvalCallback``, keeping its ``curve`` (``[env steps, mean return]`` per
    evaluation) without a log file, and leaving its seconds out of ``timer``'s."""

    def __init__(self, timer: LearningTimer, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.timer = timer
        self.curve: list[list] = []

    def _on_step(self) -> bool:
        start = time.perf_counter()
        go_on = super()._on_step()
        if self.n_calls % self.eval_freq == 0:
            self.curve.append([self.num_timesteps, self.last_mean_reward])
            if self.timer.learning_start is not None:
                self.timer.excluded_seconds += time.perf_counter() - start
        return go_on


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
    log_dir: str | None = None,
) -> dict[str, Any]:
    """One (env, algorithm, seed) run of the grid: its steps to the threshold, seconds per
    step and evaluation curve ``[[env steps, mean return], ...]``; with ``log_dir``, SB3's
    logger writes the training and evaluation records there (CSV, and TensorBoard where it is
    installed)."""
    threshold = ENVS[env_id].threshold
    model = make_model(env_id, algo, seed, common_kwargs, mbddpg_kwargs)
    if log_dir is not None:
        model.set_logger(run_logger(log_dir))
    timer = LearningTimer()
    evaluation = TimedEvalCallback(
        timer,
        make_env(env_id, seed + 10_000),
        n_eval_episodes=eval_episodes,
        eval_freq=eval_freq,
        deterministic=True,
        verbose=0,
        # A new best that reaches the threshold ends the run: the first evaluation reaching it
        callback_on_new_best=StopTrainingOnRewardThreshold(threshold) if stop else None,
    )
    model.learn(steps, callback=CallbackList([timer, evaluation]))
    reached = [t for t, ret in evaluation.curve if ret >= threshold]
    return {
        "steps_to_threshold": reached[0] if reached else None,
        "seconds_per_step": timer.seconds_per_step(),
        "curve": evaluation.curve,
    }


def plot(curves: dict[str, dict[str, list]], path: Path) -> None:
    plt = pyplot()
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
    save_figure(fig, path, dpi=100)


def summarize(results: dict[str, dict[str, dict[str, list]]]) -> None:
    def median(values: list) -> float | None:
        known = [v for v in values if v is not None]
        return float(np.median(known)) if known and len(known) == len(values) else None

    def rows():
        for env_id, per_algo in results.items():
            ddpg = per_algo.get("DDPG")
            for algo, res in per_algo.items():
                steps, sps = median(res["steps_to_threshold"]), median(res["seconds_per_step"])
                ratios = []
                for key, value in (("steps_to_threshold", steps), ("seconds_per_step", sps)):
                    base = median(ddpg[key]) if ddpg else None
                    ratios.append(f"{value / base:.2f}" if value and base else "n/a")
                sps_text = f"{sps:.4f}" if sps else "n/a"
                yield env_id, algo, str(res["steps_to_threshold"]), sps_text, *ratios

    columns = [
        ("env", "<25"),
        ("algorithm", "<15"),
        ("steps to threshold", "<27"),
        ("s/step", ">9"),
        ("steps/DDPG", ">11"),
        ("time/DDPG", ">10"),
    ]
    print_table(columns, rows())
    print("(ratios use the medians over seeds; n/a where a seed never reached the threshold)")


def main() -> None:
    parser = study_parser(__doc__)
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
    add_kwargs_option(
        parser,
        "--common-kwargs",
        help="JSON overriding the matched settings of every algorithm, e.g. '{\"gamma\": 0.99}'",
    )
    add_kwargs_option(
        parser, "--mbddpg-kwargs", help="JSON overriding ModelBasedDDPG's settings on every env"
    )
    # Optional: without it the run only prints (and keeps no finished runs)
    parser.add_argument(
        "--out", type=Path, help="directory for results.json, the plots and the finished runs"
    )
    parser.add_argument(
        "--logs",
        action="store_true",
        help="SB3's logger records of every run in DIR/logs/ (CSV, TensorBoard if installed)",
    )
    add_sweep_options(parser)
    args = parser.parse_args()

    th.set_num_threads(1)
    mbddpg_kwargs = {
        env_id: mbddpg_settings(ENVS[env_id].mbddpg, args.mbddpg_kwargs) for env_id in args.envs
    }
    runs = [
        Run(
            f"{env_id}/{algo}/seed{seed}",
            run,
            dict(
                env_id=env_id,
                algo=algo,
                seed=seed,
                steps=args.steps or ENVS[env_id].steps,
                eval_freq=args.eval_freq,
                eval_episodes=args.eval_episodes,
                stop=args.stop_at_threshold,
                common_kwargs=args.common_kwargs,
                mbddpg_kwargs=args.mbddpg_kwargs,
            ),
            untracked=dict(log_dir=str(args.out / "logs" / env_id / algo / f"seed{seed}"))
            if args.out and args.logs
            else {},
        )
        for env_id in args.envs
        for seed in args.seeds
        for algo in args.algos
    ]
    finished = run_grid(runs, args.out, SweepOptions.from_args(args))
    results = {
        env_id: {a: {"steps_to_threshold": [], "seconds_per_step": []} for a in args.algos}
        for env_id in args.envs
    }
    curves = {env_id: {a: [] for a in args.algos} for env_id in args.envs}
    for one in runs:  # the grid's order, however the runs ran
        out, env_id, algo = finished[one.name], one.kwargs["env_id"], one.kwargs["algo"]
        print(
            f"{one.name}: threshold at {out['steps_to_threshold']}, {out['seconds_per_step']} "
            f"s/step, curve {out['curve']}"
        )
        for key in ("steps_to_threshold", "seconds_per_step"):
            results[env_id][algo][key].append(out[key])
        curves[env_id][algo].append(out["curve"])
    summarize(results)
    if args.out:
        write_outputs(args.out, results, curves, args.common_kwargs, mbddpg_kwargs)
        print(f"wrote {args.out}/results.json, curves.json, learning_curves.png")


def write_outputs(
    out: Path,
    results: dict[str, dict[str, dict[str, list]]],
    curves: dict[str, dict[str, list]],
    common_kwargs: dict[str, Any],
    mbddpg_kwargs: dict[str, dict[str, Any]],
) -> None:
    write_json(out / "results.json", results)
    write_json(
        out / "curves.json",
        {
            "command": command_line(),
            "common_kwargs": common_kwargs,
            "mbddpg_kwargs": mbddpg_kwargs,  # per env
            "curves": curves,
        },
    )
    plot(curves, out / "learning_curves.png")


if __name__ == "__main__":
    main()
