"""Episodes to solve the Unity-style reacher (``UnityReacher-v0``) with many arms at once.

The reference: the paper reports solving Unity's Reacher in about 184 episodes with 20 arms and
548 with one (:data:`PAPER`). This script trains ModelBasedDDPG (and, for comparison, SB3's DDPG
or TD3) on ``--arms`` copies of ``UnityReacher-v0`` in one vectorised env and scores the run the
way Unity/Udacity do (:class:`coachgan_envs.reacher.unity.UnityScoreTracker`):

- An *episode* is 1000 env steps of every arm at once (all arms start and end together, as in
  Unity's 20-arm build); an arm's score is the undiscounted sum of its rewards (+0.1 per step
  with the hand in the goal, so at most 100); the episode's score is the mean over the arms.
- *Solved* at episode ``k`` (1-based) when ``k >= 100`` and the mean of episodes ``k-99 .. k``
  is at least 30; ``solved_episode`` is that ``k`` (Udacity's convention counts the same window).

Matched settings (``unity_settings``): DDPG and ModelBasedDDPG get Reacher-v5's shared settings
(``mbddpg_setup.ENVS``, from ``coachgan_sb3/hyperparams/mbddpg.yml``: learning rate 1e-3, batch
256, tau 0.005, actor/critic ``[400, 300]``, Gaussian action noise 0.1) with the changes a
1000-step, 20-arm task calls for: gamma 0.99 (the usual value for Unity's Reacher; 0.98 in
``mbddpg_vs_ddpg`` suits 50-200-step episodes), a replay buffer of 1e6 transitions (50 episodes of
20 arms) and a warm-up of 300 uniformly random steps *per arm* (``learning_starts`` counts
transitions, 20 of them per vectorised step). ``train_freq`` is one vectorised step (one step of
every arm), with one gradient step per vectorised step; ModelBasedDDPG's own settings are its
constructor's defaults, as in ``mbddpg_vs_ddpg`` (TD3 and SAC: SB3's defaults). One update per 20
transitions is already more than the "10 updates every 20 steps" (0.5 per vectorised step) of the
usual Udacity DDPG solutions, and about what a CPU affords: an episode is 1000 vectorised steps,
so each update per step is 1000 updates per episode (stepping the 20 arms is under 2 ms of each
step; RESULTS.md has the measured seconds per episode).
``--common-kwargs`` and ``--mbddpg-kwargs`` (JSON) override them.

A run stops at the first of: solved, ``--max-episodes`` episodes, ``--max-minutes`` of
wall-clock (a partly run episode is then not counted). Writes ``DIR/results.json``, shaped
``{algo: {"arms", "episodes_run", "solved_episode" (null if not), "episode_scores",
"moving_average", "episode_seconds", "seconds", "seconds_per_episode", "steps_run",
"seconds_per_step", "stopped_by": "solved"|"max_episodes"|"max_minutes"}, "paper": {...},
"command": [...], "settings": {...}}`` (``seconds_per_step``: wall-clock per vectorised step
once learning has started, so 1000 times it is an episode's cost after the warm-up;
``steps_run`` counts vectorised steps, a partly run last episode included), and
``DIR/scores.png`` (each episode's score, its 100-episode moving average and the line at 30),
and prints a line per episode. The algorithms are runs of a sweep (:mod:`benchmarks.sweep`:
side by side as Ray tasks, or ``--serial``), each kept in ``DIR/runs/<algo>.json`` as it
finishes, so the same command again runs only the missing ones. MuJoCo writes its warnings to
``MUJOCO_LOG.TXT`` in the working directory.

Timing:      python -m benchmarks.mbddpg_unity_reacher --arms 20 --max-minutes 2 \
                 --algos ModelBasedDDPG --out /tmp/unity_timing
Benchmark:   nice -n 10 python -m benchmarks.mbddpg_unity_reacher --arms 20 --max-episodes 300 \
                 --algos ModelBasedDDPG DDPG --seed 0 --out benchmarks/results/mbddpg_unity_reacher
"""

from __future__ import annotations

import copy
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.env_util import make_vec_env

import coachgan_envs  # noqa: F401  (registers UnityReacher-v0)
from benchmarks.callbacks import LearningTimer
from benchmarks.figures import pyplot, save_figure
from benchmarks.harness import (
    add_kwargs_option,
    add_out,
    add_seed,
    command_line,
    study_parser,
    write_json,
)
from benchmarks.mbddpg_setup import ALGORITHMS, ENVS, action_noise, algorithm_kwargs
from benchmarks.sweep import Run, SweepOptions, add_sweep_options, run_grid
from coachgan_envs.reacher.unity import SOLVED_SCORE, SOLVED_WINDOW, UnityScoreTracker

ENV_ID = "UnityReacher-v0"
EPISODE_STEPS = 1000  # UnityReacher-v0's registered time limit (Unity's MaxStep 4000 / 4)
PAPER = {"episodes_to_solve_20_arms": 184, "episodes_to_solve_1_arm": 548}
#: The reachers' settings (coachgan_sb3/hyperparams/mbddpg.yml), changed for 20 arms below
REACHER = ENVS["Reacher-v5"]
WARMUP_STEPS_PER_ARM = REACHER.common["learning_starts"]  # per arm
ACTION_NOISE_STD = REACHER.action_noise_std


def unity_settings(arms: int) -> dict[str, Any]:
    """The shared settings for ``arms`` arms (see the module docstring)."""
    return dict(
        copy.deepcopy(REACHER.common),
        gamma=0.99,
        buffer_size=1_000_000,
        learning_starts=WARMUP_STEPS_PER_ARM * arms,
        train_freq=1,
        gradient_steps=1,
    )


class UnityScoreCallback(LearningTimer):
    """Feeds every vectorised step's rewards and dones to a :class:`UnityScoreTracker`, prints a
    line per episode, and stops training when solved, after ``max_episodes`` episodes or after
    ``max_seconds`` of wall-clock."""

    def __init__(self, arms: int, max_episodes: int, max_seconds: float, label: str = ""):
        super().__init__()
        self.tracker = UnityScoreTracker(arms)
        self.max_episodes = max_episodes
        self.max_seconds = max_seconds
        self.label = label
        self.moving_average: list[float] = []
        self.episode_seconds: list[float] = []
        self.stopped_by = "max_episodes"  # if learn() runs out of timesteps first
        self.start = 0.0
        self._last = 0.0

    def _on_training_start(self) -> None:
        self.start = self._last = time.perf_counter()

    def elapsed(self) -> float:
        return time.perf_counter() - self.start

    def _on_timed_step(self) -> bool:
        tracker = self.tracker
        for score in tracker.update(self.locals["rewards"], self.locals["dones"]):
            now = time.perf_counter()
            self.episode_seconds.append(now - self._last)
            self._last = now
            self.moving_average.append(tracker.moving_average)
            print(
                f"{self.label} episode {len(tracker.episode_scores):4d}  score {score:6.2f}  "
                f"avg{tracker.window} {tracker.moving_average:6.2f}  "
                f"elapsed {now - self.start:8.1f} s",
                flush=True,
            )
        if tracker.solved:
            self.stopped_by = "solved"
        elif len(tracker.episode_scores) >= self.max_episodes:
            self.stopped_by = "max_episodes"
        elif self.elapsed() >= self.max_seconds:
            self.stopped_by = "max_minutes"
        else:
            return True
        return False


def run(
    algo: str,
    arms: int,
    seed: int,
    max_episodes: int,
    max_minutes: float,
    kwargs: dict[str, Any],
    episode_steps: int = EPISODE_STEPS,
) -> dict[str, Any]:
    env_kwargs = {} if episode_steps == EPISODE_STEPS else {"max_episode_steps": episode_steps}
    env = make_vec_env(ENV_ID, n_envs=arms, seed=seed, env_kwargs=env_kwargs)
    # SB3 gives each of the arms its own copy of the noise process
    noise = action_noise(algo, ACTION_NOISE_STD, env.action_space.shape[0])
    model = ALGORITHMS[algo]("MlpPolicy", env, **kwargs, action_noise=noise, seed=seed)
    callback = UnityScoreCallback(arms, max_episodes, 60.0 * max_minutes, label=algo)
    # One vectorised step more than max_episodes needs: the callback stops the run
    model.learn((max_episodes * episode_steps + 1) * arms, callback=callback)
    seconds = callback.elapsed()
    # Per vectorised step (one step of every arm, with its updates) once learning started
    seconds_per_step = callback.seconds_per_step(timesteps_per_step=arms)
    env.close()
    tracker = callback.tracker
    episodes = len(tracker.episode_scores)
    return {
        "arms": arms,
        "episodes_run": episodes,
        "solved_episode": tracker.solved_episode,
        "episode_scores": tracker.episode_scores,
        "moving_average": callback.moving_average,
        "episode_seconds": callback.episode_seconds,
        "seconds": seconds,
        "seconds_per_episode": seconds / episodes if episodes else None,
        "steps_run": model.num_timesteps // arms,
        "seconds_per_step": seconds_per_step,
        "stopped_by": callback.stopped_by,
    }


def plot(results: dict[str, dict[str, Any]], path: Path) -> None:
    fig, ax = pyplot().subplots(figsize=(8, 4.5))
    for i, (algo, res) in enumerate(results.items()):
        x = np.arange(1, len(res["episode_scores"]) + 1)
        ax.plot(x, res["episode_scores"], color=f"C{i}", alpha=0.35, label=f"{algo} episode")
        ax.plot(
            x, res["moving_average"], color=f"C{i}", label=f"{algo} {SOLVED_WINDOW}-episode mean"
        )
        if res["solved_episode"]:
            ax.axvline(res["solved_episode"], color=f"C{i}", linestyle=":", linewidth=1)
    ax.axhline(SOLVED_SCORE, color="k", linestyle="--", linewidth=1, label="solved (30)")
    arms = next(iter(results.values()))["arms"] if results else "?"
    ax.set(
        title=f"{ENV_ID}, {arms} arms (paper: solved in {PAPER['episodes_to_solve_20_arms']} "
        f"episodes with 20 arms, {PAPER['episodes_to_solve_1_arm']} with 1)",
        xlabel="episode",
        ylabel="score (mean over the arms)",
    )
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, dpi=100)


def main() -> None:
    parser = study_parser(__doc__)
    parser.add_argument("--arms", type=int, default=20)
    parser.add_argument("--max-episodes", type=int, default=300)
    parser.add_argument("--algos", nargs="+", default=["ModelBasedDDPG"], choices=list(ALGORITHMS))
    add_seed(parser)
    parser.add_argument(
        "--max-minutes", type=float, default=math.inf, help="wall-clock limit per algorithm"
    )
    parser.add_argument(
        "--episode-steps",
        type=int,
        default=EPISODE_STEPS,
        help="for smoke tests only: shorter episodes than Unity's 1000 steps",
    )
    add_kwargs_option(
        parser, "--common-kwargs", help="JSON overriding the matched settings of every algorithm"
    )
    add_kwargs_option(parser, "--mbddpg-kwargs", help="JSON overriding ModelBasedDDPG's settings")
    add_out(parser)
    add_sweep_options(parser)
    args = parser.parse_args()
    if args.arms < 1 or args.max_episodes < 1 or args.episode_steps < 1:
        parser.error("--arms, --max-episodes and --episode-steps must be >= 1")

    th.set_num_threads(1)
    common = unity_settings(args.arms)
    settings = {
        algo: algorithm_kwargs(algo, common, args.common_kwargs, args.mbddpg_kwargs)
        for algo in args.algos
    }
    runs = [
        Run(
            algo,
            run,
            dict(
                algo=algo,
                arms=args.arms,
                seed=args.seed,
                max_episodes=args.max_episodes,
                max_minutes=args.max_minutes,
                kwargs=settings[algo],
                episode_steps=args.episode_steps,
            ),
        )
        for algo in args.algos
    ]
    results = run_grid(runs, args.out, SweepOptions.from_args(args))
    for algo, res in results.items():
        print(
            f"{algo}: {res['episodes_run']} episodes in {res['seconds']:.0f} s "
            f"({res['seconds_per_episode']} s/episode), solved at {res['solved_episode']}, "
            f"stopped by {res['stopped_by']} (paper: {PAPER['episodes_to_solve_20_arms']} "
            f"episodes with 20 arms, {PAPER['episodes_to_solve_1_arm']} with 1)",
            flush=True,
        )
    out = {
        **results,
        "paper": PAPER,
        "command": command_line(),
        "settings": {
            "env_id": ENV_ID,
            "episode_steps": args.episode_steps,
            "seed": args.seed,
            "action_noise_std": ACTION_NOISE_STD,
            "torch_threads": th.get_num_threads(),
            "algorithms": settings,
        },
    }
    write_json(args.out / "results.json", out)
    plot(results, args.out / "scores.png")
    print(f"wrote {args.out}/results.json and scores.png")


if __name__ == "__main__":
    main()
