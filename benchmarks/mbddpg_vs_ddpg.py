"""ModelBasedDDPG against SB3's DDPG, TD3 and SAC, side by side.

DDPG and ModelBasedDDPG get the same learning rate, replay buffer, batch size, warm-up
(``learning_starts``), discount, polyak coefficient, actor/critic sizes and Gaussian action noise
(``EnvConfig.common`` in :mod:`benchmarks.mbddpg_setup`, the env's recipe), DDPG one gradient
step per env step; ModelBasedDDPG's own settings are its constructor's defaults on every env
(``--mbddpg-kwargs`` overrides them, for an ablation), their cost priced in by the seconds-per-step
ratio. TD3 and SAC are the reference points with SB3's defaults (TD3 with the env's Gaussian
noise). ``--common-kwargs`` overrides settings of every algorithm. Each run is evaluated every
``--eval-freq`` env steps (by default the env's, about a tenth of DDPG's steps to the threshold)
with deterministic actions:

- ``steps_to_threshold``: the first evaluation step whose mean return reaches the env's
  threshold (null if none did);
- ``seconds_to_threshold``: the training wall-clock until that evaluation (evaluations excluded);
- ``seconds_per_step``: the training wall-clock per env step once learning has started;
- ``model_error``: ModelBasedDDPG's G at the end of the run, its mean squared error of the change
  of state on 1000 fresh transitions, in the buffer's standard deviations of that change
  (null for the others).

Torch runs on one thread, so the algorithms are timed alike (on a busy 2-core machine two
threads made ModelBasedDDPG about 10x slower).

Writes ``DIR/results.json`` shaped ``{env_id: {algorithm: {key: [per seed]}}}`` with the keys
above, ``DIR/curves.json`` (the evaluations) and ``DIR/learning_curves.png``, and prints a table
with the ratios of the medians to DDPG's (a seed that never reached the threshold counting as the
slowest).

The (env, seed, algorithm) runs are a grid (:mod:`benchmarks.sweep`): as Ray tasks on this
machine's cores where Ray is installed, one after another with ``--serial``, on a cluster with
``--ray-address``; with ``--out`` each finished run is kept in ``DIR/runs/`` and the same command
again runs only the missing ones. The results do not depend on how the grid ran.

Smoke run:   python -m benchmarks.mbddpg_vs_ddpg --envs Pendulum-v1 --seeds 0 --steps 3000
Benchmark:   python -m benchmarks.mbddpg_vs_ddpg --seeds 0 1 2 3 4 --stop-at-threshold \
                 --out benchmarks/results/mbddpg_vs_ddpg

To add an environment, add its recipe and an ``env_config`` to ``mbddpg_setup.ENVS``; ``--envs``
then accepts its name.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.base_class import BaseAlgorithm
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
from benchmarks.mbddpg_setup import ALGORITHMS, ENVS, make_env, make_model
from benchmarks.sweep import Run, SweepOptions, add_sweep_options, run_grid
from coachgan_sb3.mbddpg import ModelBasedDDPG

#: Fresh transitions on which G's one-step error is measured at the end of a run.
MODEL_ERROR_STEPS = 1000
#: What results.json holds per (env, algorithm), a list over seeds each.
RESULT_KEYS = ("steps_to_threshold", "seconds_to_threshold", "seconds_per_step", "model_error")


class TimedEvalCallback(EvalCallback):
    """SB3's ``EvalCallback``, keeping its ``curve`` (``[env steps, mean return]`` per
    evaluation) and the training seconds before each (``seconds``) without a log file, and
    leaving its own seconds out of ``timer``'s."""

    def __init__(self, timer: LearningTimer, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.timer = timer
        self.curve: list[list] = []
        self.seconds: list[float] = []
        self.start = 0.0
        self.evaluating = 0.0  # seconds spent in evaluations

    def _on_training_start(self) -> None:
        super()._on_training_start()
        self.start = time.perf_counter()

    def _on_step(self) -> bool:
        start = time.perf_counter()
        go_on = super()._on_step()
        if self.n_calls % self.eval_freq == 0:
            self.curve.append([self.num_timesteps, self.last_mean_reward])
            self.seconds.append(start - self.start - self.evaluating)
            spent = time.perf_counter() - start
            self.evaluating += spent
            if self.timer.learning_start is not None:
                self.timer.excluded_seconds += spent
        return go_on


def learn_evaluated(
    model: BaseAlgorithm,
    env_id: str,
    seed: int,
    steps: int,
    eval_freq: int,
    eval_episodes: int,
    stop_at: float | None,
) -> tuple[TimedEvalCallback, LearningTimer]:
    """``model.learn(steps)`` with ``eval_episodes`` deterministic episodes every ``eval_freq``
    env steps on an ``env_id`` env seeded ``seed + 10_000``, timed; with ``stop_at``, the run
    ends at the first evaluation whose mean return reaches it."""
    timer = LearningTimer()
    evaluation = TimedEvalCallback(
        timer,
        make_env(env_id, seed + 10_000),
        n_eval_episodes=eval_episodes,
        eval_freq=eval_freq,
        deterministic=True,
        verbose=0,
        # A new best that reaches stop_at ends the run: the first evaluation reaching it
        callback_on_new_best=None if stop_at is None else StopTrainingOnRewardThreshold(stop_at),
    )
    model.learn(steps, callback=CallbackList([timer, evaluation]))
    return evaluation, timer


def one_step_error(model: ModelBasedDDPG, env_id: str, seed: int, n: int) -> float:
    """G's error on ``n`` fresh transitions of the trained actor with its exploration noise:
    the mean squared error of the predicted change of state, in the replay buffer's standard
    deviations of that change (G's supervised loss, on data it never trained on; 1 is the error
    of predicting the mean change)."""
    env = make_env(env_id, seed)
    std = ENVS[env_id].action_noise_std
    rng = np.random.default_rng(seed)
    obs = env.reset()
    rows: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    for _ in range(n):
        with th.no_grad():
            scaled = model.actor(th.as_tensor(obs, dtype=th.float32)).numpy()
        scaled = np.clip(scaled + std * rng.standard_normal(scaled.shape), -1.0, 1.0)
        next_obs, _, dones, infos = env.step(model.policy.unscale_action(scaled))
        # At an episode's end the vectorised env has reset: the real next state is in infos
        real_next = infos[0]["terminal_observation"][None] if dones[0] else next_obs
        rows.append((obs, scaled, real_next))
        obs = next_obs
    env.close()
    obs, actions, next_obs = (
        th.as_tensor(np.concatenate(c), dtype=th.float32) for c in zip(*rows, strict=True)
    )
    delta = model.normalizer.delta
    with th.no_grad():
        error = (model.dynamics(obs, actions) - delta(next_obs - obs)).pow(2).mean()
    return float(error)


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
    """One (env, algorithm, seed) run of the grid: its steps to the threshold and training
    seconds to it, seconds per step, evaluation curve ``[[env steps, mean return], ...]`` and,
    for ModelBasedDDPG, G's one-step error at the end (:func:`one_step_error`); with
    ``log_dir``, SB3's logger writes the training and evaluation records there (CSV, and
    TensorBoard where it is installed)."""
    threshold = ENVS[env_id].threshold
    model = make_model(env_id, algo, seed, common_kwargs, mbddpg_kwargs)
    if log_dir is not None:
        model.set_logger(run_logger(log_dir))
    evaluation, timer = learn_evaluated(
        model, env_id, seed, steps, eval_freq, eval_episodes, threshold if stop else None
    )
    reached = [i for i, (_, ret) in enumerate(evaluation.curve) if ret >= threshold]
    return {
        "steps_to_threshold": evaluation.curve[reached[0]][0] if reached else None,
        "seconds_to_threshold": evaluation.seconds[reached[0]] if reached else None,
        "seconds_per_step": timer.seconds_per_step(),
        "model_error": one_step_error(model, env_id, seed + 20_000, MODEL_ERROR_STEPS)
        if isinstance(model, ModelBasedDDPG)
        else None,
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


def median(values: list) -> float | None:
    """The median over seeds, a seed that never reached the threshold (None) counting as
    beyond every other; None where that median is such a seed."""
    value = float(np.median([math.inf if v is None else v for v in values]))
    return value if math.isfinite(value) else None


def summarize(results: dict[str, dict[str, dict[str, list]]]) -> None:
    def rows():
        for env_id, per_algo in results.items():
            ddpg = per_algo.get("DDPG")
            for algo, res in per_algo.items():
                medians = {key: median(res[key]) for key in RESULT_KEYS}
                ratios = []
                for key in ("steps_to_threshold", "seconds_per_step", "seconds_to_threshold"):
                    value, base = medians[key], median(ddpg[key]) if ddpg else None
                    ratios.append(f"{value / base:.2f}" if value and base else "n/a")
                sps, error = medians["seconds_per_step"], medians["model_error"]
                yield (
                    env_id,
                    algo,
                    str(res["steps_to_threshold"]),
                    f"{sps:.4f}" if sps else "n/a",
                    *ratios,
                    f"{error:.3f}" if error is not None else "",
                )

    columns = [
        ("env", "<25"),
        ("algorithm", "<15"),
        ("steps to threshold", "<27"),
        ("s/step", ">9"),
        ("steps/DDPG", ">11"),
        ("s/step/DDPG", ">12"),
        ("time to it/DDPG", ">16"),
        ("G error", ">8"),
    ]
    print_table(columns, rows())
    print(
        "(ratios of the medians over seeds, a seed that never reached the threshold counting as "
        "the slowest; n/a where the median is such a seed)"
    )


def main() -> None:
    parser = study_parser(__doc__)
    parser.add_argument("--envs", nargs="+", default=list(ENVS), choices=list(ENVS))
    parser.add_argument("--algos", nargs="+", default=list(ALGORITHMS), choices=list(ALGORITHMS))
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--steps", type=int, help="env steps per run (default: per env)")
    parser.add_argument(
        "--eval-freq", type=int, help="env steps between evaluations (default: per env)"
    )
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
    runs = [
        Run(
            f"{env_id}/{algo}/seed{seed}",
            run,
            dict(
                env_id=env_id,
                algo=algo,
                seed=seed,
                steps=args.steps or ENVS[env_id].steps,
                eval_freq=args.eval_freq or ENVS[env_id].eval_freq,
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
        env_id: {a: {key: [] for key in RESULT_KEYS} for a in args.algos} for env_id in args.envs
    }
    curves = {env_id: {a: [] for a in args.algos} for env_id in args.envs}
    for one in runs:  # the grid's order, however the runs ran
        out, env_id, algo = finished[one.name], one.kwargs["env_id"], one.kwargs["algo"]
        print(
            f"{one.name}: threshold at {out['steps_to_threshold']}, {out['seconds_per_step']} "
            f"s/step, curve {out['curve']}"
        )
        for key in RESULT_KEYS:
            results[env_id][algo][key].append(out.get(key))
        curves[env_id][algo].append(out["curve"])
    summarize(results)
    if args.out:
        write_outputs(args.out, results, curves, args.common_kwargs, args.mbddpg_kwargs)
        print(f"wrote {args.out}/results.json, curves.json, learning_curves.png")


def write_outputs(
    out: Path,
    results: dict[str, dict[str, dict[str, list]]],
    curves: dict[str, dict[str, list]],
    common_kwargs: dict[str, Any],
    mbddpg_kwargs: dict[str, Any],
) -> None:
    write_json(out / "results.json", results)
    write_json(
        out / "curves.json",
        {
            "command": command_line(),
            "common_kwargs": common_kwargs,
            "mbddpg_kwargs": mbddpg_kwargs,  # the overrides of its defaults
            "curves": curves,
        },
    )
    plot(curves, out / "learning_curves.png")


if __name__ == "__main__":
    main()
