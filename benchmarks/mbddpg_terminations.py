"""ModelBasedDDPG with and without its termination model, side by side, on an env that ends by
true terminations: steps to the threshold, and the bias of the model's return at terminal states.

Both arms get the benchmark's settings (:mod:`benchmarks.mbddpg_setup`: the matched ones and
ModelBasedDDPG's own, its constructor's defaults) and differ only in ``termination_model``. Every
``--eval-freq`` env steps a run records the mean return of ``--eval-episodes`` deterministic
episodes and, on the replay buffer's last ``--probe`` transitions that ended by a true
termination (``dones`` without the time-limit truncations) and on as many others drawn at
random, the model's one-step return r(s, a) + gamma * (1 - p_T(s, a)) * V(G(s, a)) (p_T = 0
without the termination model) against the real one, r + gamma * (1 - done) * V(s'), with the
same V: ``bias_terminal`` and ``bias_other`` are the means of model minus real. At a terminal
transition the real return is r alone, so without the termination model the bias there is about
gamma * V(G(s, a)), the value of a state the episode never goes on from.

Writes ``OUT/results.json``: ``{"command", "settings", "machine", "summary": {arm:
{"steps_to_threshold": [per seed, null if never], "median_steps"}}, "runs": {arm: [per seed:
{"seed", "steps_to_threshold", "seconds", "curve": [{"step", "return", "bias_terminal",
"bias_other", "p_terminal", "p_other"}, ...]}]}}`` and prints a table. The (seed, arm) runs are
a sweep (:mod:`benchmarks.sweep`: side by side as Ray tasks, or ``--serial``), each kept in
``OUT/runs/`` as it finishes.

Smoke run:  python -m benchmarks.mbddpg_terminations --seeds 0 --steps 2000 --eval-freq 1000
Study:      python -m benchmarks.mbddpg_terminations --env InvertedPendulum-v5 --seeds 0 1 2 \\
                --steps 10000 --stop-at-threshold --out benchmarks/results/mbddpg_terminations
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.evaluation import evaluate_policy

from benchmarks.harness import (
    add_kwargs_option,
    command_line,
    machine,
    print_table,
    study_parser,
    write_json,
)
from benchmarks.mbddpg_setup import ENVS, make_env, make_model
from benchmarks.sweep import Run, SweepOptions, add_sweep_options, run_grid
from coachgan_sb3.mbddpg import ModelBasedDDPG

ARMS = {"termination model": True, "no termination model": False}


def return_bias(model: ModelBasedDDPG, n: int, rng: np.random.Generator) -> dict[str, float]:
    """The model's one-step return minus the real one (see the docstring) on the buffer's last
    ``n`` truly terminal transitions and on ``n`` others; NaN where there are none yet."""
    buffer = model.replay_buffer
    assert buffer is not None
    size = buffer.buffer_size if buffer.full else buffer.pos
    terminal = (buffer.dones[:size] * (1 - buffer.timeouts[:size])).astype(bool)
    rows, cols = np.nonzero(terminal)
    others = np.argwhere(~terminal)
    picks = {
        "terminal": (rows[-n:], cols[-n:]),
        "other": tuple(others[rng.choice(len(others), min(n, len(others)), replace=False)].T),
    }
    out: dict[str, float] = {}
    for name, (i, j) in picks.items():
        if len(i) == 0:
            out[f"bias_{name}"] = out[f"p_{name}"] = float("nan")
            continue

        def tensor(array: np.ndarray, i: np.ndarray = i, j: np.ndarray = j) -> torch.Tensor:
            return torch.as_tensor(array[i, j], dtype=torch.float32, device=model.device)

        obs, actions = tensor(buffer.observations), tensor(buffer.actions)
        next_obs = tensor(buffer.next_observations)
        rewards = tensor(buffer.rewards).reshape(-1, 1)
        dones = tensor(terminal).reshape(-1, 1)
        with torch.no_grad():
            modelled = model.model_return(obs, actions)
            real = rewards + model.gamma * (1 - dones) * model.critic(next_obs)
            p_terminal = (
                model.termination_probability(obs, actions).mean().item()
                if model.termination_model
                else float("nan")
            )
        out[f"bias_{name}"] = (modelled - real).mean().item()
        out[f"p_{name}"] = p_terminal
    return out


class TerminationProbe(BaseCallback):
    """Every ``eval_freq`` steps once learning has started: the deterministic evaluation and
    :func:`return_bias`; stops at the threshold when ``stop``."""

    def __init__(
        self,
        eval_env: Any,
        eval_freq: int,
        n_episodes: int,
        n_probe: int,
        threshold: float,
        stop: bool,
        seed: int,
    ):
        super().__init__()
        self.eval_env = eval_env
        self.eval_freq = eval_freq
        self.n_episodes = n_episodes
        self.n_probe = n_probe
        self.threshold = threshold
        self.stop = stop
        self.rng = np.random.default_rng(seed)
        self.curve: list[dict[str, float]] = []

    def _on_step(self) -> bool:
        if (
            self.num_timesteps % self.eval_freq != 0
            or self.num_timesteps <= self.model.learning_starts
        ):
            return True
        mean_return, _ = evaluate_policy(
            self.model, self.eval_env, n_eval_episodes=self.n_episodes, deterministic=True
        )
        point = {"step": self.num_timesteps, "return": float(mean_return)}
        point.update(return_bias(self.model, self.n_probe, self.rng))  # type: ignore[arg-type]
        self.curve.append(point)
        print(
            "   ",
            ", ".join(
                f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in point.items()
            ),
            flush=True,
        )
        return not (self.stop and mean_return >= self.threshold)


def run(
    env: str,
    seed: int,
    termination_model: bool,
    steps: int,
    eval_freq: int,
    eval_episodes: int,
    probe: int,
    stop_at_threshold: bool,
    mbddpg_kwargs: dict[str, Any],
) -> dict[str, Any]:
    """One (seed, arm) run of the sweep: its steps to the threshold, seconds and curve."""
    overrides = {**mbddpg_kwargs, "termination_model": termination_model}
    model = make_model(env, "ModelBasedDDPG", seed, {}, overrides)
    threshold = ENVS[env].threshold
    probe = TerminationProbe(
        make_env(env, seed + 10_000),
        eval_freq,
        eval_episodes,
        probe,
        threshold,
        stop_at_threshold,
        seed,
    )
    start = time.perf_counter()
    model.learn(steps, callback=probe)
    reached = [p["step"] for p in probe.curve if p["return"] >= threshold]
    return {
        "seed": seed,
        "steps_to_threshold": reached[0] if reached else None,
        "seconds": time.perf_counter() - start,
        "curve": probe.curve,
    }


def summarize(runs: dict[str, list[dict[str, Any]]]) -> dict[str, Any]:
    summary = {}
    for arm, per_seed in runs.items():
        steps = [r["steps_to_threshold"] for r in per_seed]
        reached = all(s is not None for s in steps) and steps
        summary[arm] = {
            "steps_to_threshold": steps,
            "median_steps": float(np.median(steps)) if reached else None,
        }
    return summary


def main() -> None:
    parser = study_parser(__doc__)
    parser.add_argument("--env", default="InvertedPendulum-v5", choices=list(ENVS))
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--steps", type=int, help="env steps per run (default: the env's)")
    parser.add_argument("--eval-freq", type=int, default=1000)
    parser.add_argument("--eval-episodes", type=int, default=5)
    parser.add_argument("--probe", type=int, default=256, help="transitions of each kind probed")
    parser.add_argument(
        "--stop-at-threshold", action="store_true", help="end a run at its first evaluation >= it"
    )
    add_kwargs_option(
        parser, "--mbddpg-kwargs", help="JSON overriding ModelBasedDDPG's settings (both arms)"
    )
    parser.add_argument("--out", type=Path, help="directory for results.json and the runs")
    add_sweep_options(parser)
    args = parser.parse_args()
    args.steps = args.steps or ENVS[args.env].steps

    torch.set_num_threads(1)
    grid = [
        Run(
            f"{arm.replace(' ', '_')}/seed{seed}",
            run,
            dict(
                env=args.env,
                seed=seed,
                termination_model=flag,
                steps=args.steps,
                eval_freq=args.eval_freq,
                eval_episodes=args.eval_episodes,
                probe=args.probe,
                stop_at_threshold=args.stop_at_threshold,
                mbddpg_kwargs=args.mbddpg_kwargs,
            ),
        )
        for seed in args.seeds
        for arm, flag in ARMS.items()
    ]
    finished = run_grid(grid, args.out, SweepOptions.from_args(args))
    runs: dict[str, list[dict[str, Any]]] = {arm: [] for arm in ARMS}
    for one in grid:
        arm = next(a for a, flag in ARMS.items() if flag == one.kwargs["termination_model"])
        runs[arm].append(finished[one.name])
    if args.out:
        payload = {
            "command": command_line(),
            "settings": {k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items()},
            "machine": machine(),
            "summary": summarize(runs),
            "runs": runs,
        }
        write_json(args.out / "results.json", payload)

    def last(per_seed: list[dict[str, Any]], key: str) -> str:
        values = [r["curve"][-1][key] for r in per_seed if r["curve"]]
        return ", ".join(f"{v:.2f}" for v in values)

    summary = summarize(runs)
    print_table(
        [
            ("arm", "<22"),
            ("steps to threshold", "<24"),
            ("median", ">8"),
            ("bias at terminal (last eval)", "<30"),
            ("bias elsewhere", "<24"),
        ],
        (
            (
                arm,
                str(summary[arm]["steps_to_threshold"]),
                str(summary[arm]["median_steps"]),
                last(per_seed, "bias_terminal"),
                last(per_seed, "bias_other"),
            )
            for arm, per_seed in runs.items()
        ),
    )
    if args.out:
        print(f"wrote {args.out}/results.json")


if __name__ == "__main__":
    main()
