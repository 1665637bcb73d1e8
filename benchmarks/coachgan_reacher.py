"""CoachGAN on the planar reachers: a 2-link expert teaches students of 3 to 6 links.

For every seed: train the 2-link expert with SB3 (SAC with hindsight experience replay on
``PlanarReacherGoal-v0``, torque control, its sparse reward:
:mod:`coachgan_sb3.coachgan.reacher.expert`), record its ISV dataset
(:class:`~coachgan_envs.wrappers.GoalISVRecorder`) on random goals, train the teacher (a
conditional WGAN-GP on (goal, fingertip at the goal) pairs) and, through
:class:`~coachgan_sb3.CoachGANStudent` with the analytic fingertip kinematics
(:func:`~coachgan_sb3.coachgan.transfer.teach_student`: four starts screened for 500 steps by
the teacher's verdict, the best one trained on), students of 3, 4, 5 and 6 equal links and of
3 and 5 unequal links, 0.2 m in all as the expert's, that never step their env.

Success, on the same held-out goals for every model (drawn like the env's targets, uniform in
the disc of radius 0.2 m), with PlanarReacherGoal's radius of 0.02 m:

- expert: the goal is reached at some step of the 50-step episode (the fingertip ends a step
  within the radius), acting every step from the env's starting state;
  ``final_success``: within the radius after the last step.
- student: one pose sampled per goal, commanded at every step of the pose-control env for the
  50 steps of an episode from the starting state; success: the fingertip is within the radius
  after the last step (the held pose has settled), ``reached_at_some_step`` as the expert's
  measure, ``analytic_success``: the forward kinematics of the pose lies within the radius.

The ISV (``--isv``): ``final`` (default), the expert's fingertip after the last step of the
episodes that end within the radius, where its reach settled; or ``first``, the fingertip after
the first step within the radius (``info["fingertip_at_goal"]``), the event of reaching, which
lies towards the rim of the goal disc (the arm comes in from outside). On seed 0 the 3- and
4-link students' median errors were 8.8 and 8.1 mm with ``final``, 11.8 and 13.0 mm with
``first``, their success 0.84 and 0.91 against 0.90 and 0.92.

Writes ``OUT/results.json`` and ``OUT/coachgan_reacher.png``, and per seed the expert's ISV
dataset and the teacher (``OUT/seed<k>/isv_dataset.npz``, ``teacher.pt``), which
``python -m benchmarks.coachgan_reacher_diagnostics`` reads. Several seeds run side by side as
the runs of a sweep (:mod:`benchmarks.sweep`: Ray tasks, or ``--serial``), each kept in
``OUT/runs/`` as it finishes. ``--expert-from RUN`` takes each seed's expert scores and ISV
dataset from an earlier run's ``--out`` folder instead of training and playing the expert (the
same seed and preset gave them, so everything after them is what that run would compute with
the new settings): a teacher or student setting is tried on many seeds without training their
experts again. Usage::

    python -m benchmarks.coachgan_reacher --out runs/reacher             # ~8 min a seed
    python -m benchmarks.coachgan_reacher --out runs/reacher --seeds 2
    python -m benchmarks.coachgan_reacher --out runs/steps500 --expert-from runs/reacher \
        --teacher-steps 500
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch

import coachgan_envs  # noqa: F401  (registers the reachers)
from benchmarks.figures import mean_bars, pyplot, save_figure
from benchmarks.harness import (
    TEACHER_STUDENT_OVERRIDES,
    add_expert_from,
    add_out,
    add_preset,
    add_preset_overrides,
    add_seed_count,
    aggregate,
    checked_expert_from,
    preset_overrides,
    print_model_table,
    stats,
    study_parser,
    study_payload,
    timed,
    write_json,
)
from benchmarks.sweep import Run, SweepOptions, add_sweep_options, run_grid
from coachgan_envs.datasets import GoalISVDataset
from coachgan_sb3 import AnalyticFK
from coachgan_sb3.coachgan.experts import NormalizedPolicy
from coachgan_sb3.coachgan.reacher.evaluation import (
    disc_goals,
    goal_isv,
    reach_with_policy,
    score_student,
)
from coachgan_sb3.coachgan.reacher.expert import (
    EXPERT_ENV_ID,
    SAC_HER_KWARGS,
    VEC_NORMALIZE_KWARGS,
    train_expert,
)
from coachgan_sb3.coachgan.teacher import fit_teachers
from coachgan_sb3.coachgan.transfer import teach_student

EXPERT_LINKS = 2
#: Student arms: name -> link lengths (m), each 0.2 m in all, the expert's reach.
STUDENT_ARMS = {
    "3_links": (0.2 / 3,) * 3,
    "4_links": (0.05,) * 4,
    "5_links": (0.04,) * 5,
    "6_links": (0.2 / 6,) * 6,
    "3_unequal_links": (0.1, 0.06, 0.04),
    "5_unequal_links": (0.06, 0.05, 0.04, 0.03, 0.02),
}
HELD_OUT_SEED = 12_345


@dataclass(frozen=True)
class Preset:
    """A preset's sizes, of this study and of the Fetch study (:mod:`benchmarks.coachgan_fetch`)."""

    expert_steps: int
    isv_episodes: int
    teacher_steps: int
    student_steps: int
    restarts: int
    screen_steps: int
    teacher_members: int = 3
    held_out: int = 500


PRESETS = {
    "smoke": Preset(
        expert_steps=1500,
        isv_episodes=200,
        teacher_steps=20,
        student_steps=20,
        restarts=2,
        screen_steps=10,
        teacher_members=2,
        held_out=20,
    ),
    "default": Preset(
        expert_steps=20_000,
        isv_episodes=2000,
        teacher_steps=1500,
        student_steps=8000,
        restarts=4,
        screen_steps=500,
    ),
}


#: What an earlier run's expert must share with this run's for ``--expert-from`` to take it.
EXPERT_FIELDS = ("expert_steps", "isv_episodes", "held_out")


def saved_expert_files(run: Path, seed: int) -> tuple[Path, Path]:
    """Where ``run`` (an earlier run's ``--out``) keeps ``seed``'s ISV dataset and its run's
    record, which ``--expert-from`` reads."""
    return run / f"seed{seed}" / "isv_dataset.npz", run / "runs" / f"seed{seed}.json"


def load_saved_expert(
    run: Path, seed: int, results: dict[str, Any], seconds: dict[str, float]
) -> tuple[Path, dict[str, Any]]:
    """What ``--expert-from run`` gives ``seed``: its expert's scores (``results["expert"]``)
    and the expert's and ISV dataset's ``seconds``, filled in from the run's record; returns
    the saved ISV dataset's path and that record (the seed's result)."""
    dataset_path, record_path = saved_expert_files(run, seed)
    record = json.loads(record_path.read_text())["result"]
    results["expert"] = record["results"]["expert"]
    for key in ("expert", "isv_dataset"):
        seconds[key] = record["seconds"][key]
    return dataset_path, record


def saved_expert_problems(run: Path, seed: int, preset: Preset) -> list[str]:
    """Why ``--expert-from run`` cannot give ``seed``'s expert to a run of ``preset``: the files
    of :func:`saved_expert_files` that ``run`` lacks, or the preset fields of
    :data:`EXPERT_FIELDS` in which its run differs."""
    needed = saved_expert_files(run, seed)
    missing = [str(path) for path in needed if not path.is_file()]
    if missing:
        return missing
    theirs = json.loads(needed[1].read_text())["kwargs"]["preset"]
    return [
        f"seed{seed}'s {field} is {theirs[field]}, this run's {getattr(preset, field)}"
        for field in EXPERT_FIELDS
        if theirs[field] != getattr(preset, field)
    ]


def preset_and_expert_from(
    parser: argparse.ArgumentParser, args: argparse.Namespace, presets: dict[str, Preset]
) -> tuple[Preset, range, str | None]:
    """A reaching study's preset (``--preset`` with the teacher and student overrides), its
    seeds, and ``--expert-from``'s folder checked against them (None without it): a usage
    error, before anything trains, for a bad override or an earlier run that cannot serve."""
    preset = replace(
        presets[args.preset], **preset_overrides(parser, args, TEACHER_STUDENT_OVERRIDES)
    )
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    expert_from = checked_expert_from(
        parser,
        args.expert_from,
        seeds,
        lambda run, seed: saved_expert_problems(run, seed, preset),
    )
    return preset, seeds, expert_from


def run_seed(seed: int, preset: dict, isv: str, out: str, expert_from: str | None = None) -> dict:
    """One seed of the study (a run of the sweep, ``preset`` a :class:`Preset` as a dict): its
    results, seconds and extras, and under ``"figure"`` what :func:`make_figure` draws of it.
    With ``expert_from`` (the folder of an earlier run) the expert's scores, ISV dataset and
    their seconds are that run's."""
    preset = Preset(**preset)
    torch.manual_seed(seed)

    def log(msg: str) -> None:
        print(msg, flush=True)

    expert_env = gym.make(EXPERT_ENV_ID, n_links=EXPERT_LINKS)
    radius = expert_env.unwrapped.target_radius
    held = disc_goals(np.random.default_rng(HELD_OUT_SEED), preset.held_out, radius)
    results, seconds, extra = {}, {}, {}
    if expert_from is None:
        log(f"[seed {seed}] expert: SAC + HER, {preset.expert_steps} steps")
        model, seconds["expert"] = timed(
            train_expert, preset.expert_steps, seed=seed, n_links=EXPERT_LINKS
        )
        expert = NormalizedPolicy(model)
        played = reach_with_policy(expert, expert_env, held, seed=HELD_OUT_SEED)
        results["expert"] = {
            "success": float(played.goal_reached.mean()),
            "final_success": float(played.final_success.mean()),
            "median_final_error_m": float(np.median(played.final_distance)),
        }
        expert_fingertips = played.final_fingertip.tolist()
        log(f"[seed {seed}] ISV dataset: {preset.isv_episodes} expert episodes on random goals")
        goals = disc_goals(np.random.default_rng(seed + 1), preset.isv_episodes, radius)
        dataset, seconds["isv_dataset"] = timed(
            reach_with_policy, expert, expert_env, goals, seed=seed + 1
        )
    else:
        log(f"[seed {seed}] expert and ISV dataset: loaded from {expert_from}")
        dataset_path, record = load_saved_expert(Path(expert_from), seed, results, seconds)
        expert_fingertips = record["figure"]["expert_fingertips"]
        dataset = GoalISVDataset.load(dataset_path)
        extra["expert_from"] = expert_from
    log(f"  expert: {results['expert']}")

    conditions, fingertips = goal_isv(dataset, isv)
    extra["isv"] = {**dataset.summary(), "teacher_pairs": len(conditions)}
    if len(conditions) < 2:
        raise SystemExit(f"the expert gave {len(conditions)} (goal, ISV) pairs: train it longer")

    log(
        f"[seed {seed}] teacher: {preset.teacher_members} x {preset.teacher_steps} steps on "
        f"{len(conditions)} pairs"
    )
    teacher, seconds["teacher"] = timed(
        fit_teachers, conditions, fingertips, preset.teacher_steps, preset.teacher_members, seed
    )
    extra["teacher_calibration"] = teacher.calibration
    # What a rerun needs to diagnose this seed (benchmarks.coachgan_reacher_diagnostics)
    artifacts = Path(out) / f"seed{seed}"
    dataset.save(artifacts / "isv_dataset.npz")
    teacher.save(artifacts / "teacher.pt")

    figure = {
        "held": held.tolist(),
        "expert_fingertips": expert_fingertips,
        "students": {},
    }
    for arm_name, lengths in STUDENT_ARMS.items():
        env = gym.make(
            "PlanarReacher-v0", n_links=len(lengths), link_lengths=lengths, control="pose"
        )
        fk = AnalyticFK(env.unwrapped.arm, point="tool_tip")
        name = f"student_{arm_name}"
        untrained = teach_student(env, teacher, fk, n_steps=0, seed=seed)
        results[f"untrained_{name}"], _ = score_student(
            untrained, env, held, seed, env_seed=HELD_OUT_SEED
        )
        seconds[f"untrained_{name}"] = 0.0
        log(
            f"[seed {seed}] {name}: {preset.restarts} starts x {preset.screen_steps} steps, "
            f"the best to {preset.student_steps}"
        )
        student, seconds[name] = timed(
            teach_student,
            env,
            teacher,
            fk,
            n_steps=preset.student_steps,
            seed=seed,
            restarts=preset.restarts,
            screen_steps=preset.screen_steps,
        )
        results[name], tips = score_student(student, env, held, seed, env_seed=HELD_OUT_SEED)
        figure["students"][arm_name] = {
            "poses": [arm_line(env.unwrapped.arm, student, g, k) for k, g in enumerate(held[:4])],
            "fingertips": tips.tolist(),
        }
        log(f"  {name}: {results[name]}")
    return {"results": results, "seconds": seconds, "extra": extra, "figure": figure}


def arm_line(arm, student, goal: np.ndarray, seed: int) -> list[list[float]]:
    """The joints and the fingertip of the student's pose sampled for ``goal``, base first."""
    kinematics = arm.forward_kinematics(student.sample_poses(goal[None], seed=seed)[0])
    return np.vstack([kinematics.joints, kinematics.tool_tip]).tolist()


def summarize(per_seed: list[dict]) -> dict[str, dict]:
    """:func:`~benchmarks.harness.aggregate` of every score, and each model's success as a
    fraction of the expert's (NaN where the expert never succeeded)."""
    summary = aggregate(per_seed)
    expert = summary["expert"]["success"]["mean"]
    for name, row in summary.items():
        if name != "expert":
            row["success_vs_expert"] = row["success"]["mean"] / expert if expert else float("nan")
    return summary


def make_figure(figs: dict, summary: dict, out: Path) -> Path:
    """The first seed's student poses and fingertips on the held-out goals (its run's
    ``"figure"`` entry), and every model's success over the seeds."""
    plt = pyplot()
    held, radius = np.asarray(figs["held"]), 0.02
    fig, axes = plt.subplots(1, 3, figsize=(16, 5.2))
    ax = axes[0]
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]  # 10 colours, 6 arms
    colours = dict(zip(figs["students"], cycle, strict=False))
    for k, goal in enumerate(held[:4]):
        ax.add_patch(plt.Circle(goal, radius, color="tab:red", alpha=0.25))
        ax.plot(*goal, "x", color="tab:red")
        for name, drawn in figs["students"].items():
            line = np.asarray(drawn["poses"][k])
            label = name.replace("_", " ") if k == 0 else None
            ax.plot(*line.T, "-o", ms=2, lw=1.2, color=colours[name], alpha=0.8, label=label)
    ax.add_patch(plt.Circle((0, 0), 0.2, fill=False, ls="--", color="0.5"))
    ax.set_aspect("equal")
    ax.set_xlim(-0.23, 0.23)
    ax.set_ylim(-0.23, 0.23)
    ax.legend(fontsize=7, loc="lower left")
    ax.set_title("Student poses for four held-out goals")

    ax = axes[1]
    ax.add_patch(plt.Circle((0, 0), 1000 * radius, fill=False, color="tab:red", lw=1.5))
    offsets = {"expert (final fingertip)": (figs["expert_fingertips"], "k")}
    for name, drawn in figs["students"].items():
        offsets[name.replace("_", " ")] = (drawn["fingertips"], colours[name])
    for label, (tips, colour) in offsets.items():
        d = 1000 * (np.asarray(tips) - held)
        ax.scatter(d[:, 0], d[:, 1], s=4, alpha=0.5, color=colour, label=label)
    ax.set_xlim(-60, 60)
    ax.set_ylim(-60, 60)
    ax.set_aspect("equal")
    ax.set_xlabel("fingertip - goal, x (mm)")
    ax.set_ylabel("y (mm)")
    ax.legend(fontsize=7, loc="upper right", markerscale=3)
    ax.set_title("Fingertips relative to their goals (circle: 20 mm radius)")

    ax = axes[2]
    # "student_5_unequal_links" -> "5 unequal links"
    labels = [n.replace("student_", "").replace("_", " ") for n in summary]
    means, stds = mean_bars(ax, summary, "success", labels, color="0.6", capsize=3)
    for i, (m, sd) in enumerate(zip(means, stds, strict=True)):
        ax.text(i, m + sd + 0.02, f"{m:.2f}", ha="center", fontsize=7)
    ax.tick_params(axis="x", labelsize=7, labelrotation=60)
    ax.set_ylim(0, 1.15)
    ax.set_ylabel("success rate")
    ax.set_title(
        "Success on the held-out goals (expert: reached at some step;\n"
        "students: held pose within the radius after 50 steps)",
        fontsize=9,
    )
    fig.tight_layout()
    return save_figure(fig, out / "coachgan_reacher.png", dpi=110)


def main() -> None:
    parser = study_parser(__doc__)
    add_out(parser)
    add_seed_count(parser, default=1, help="how many seeds")
    add_preset(parser, PRESETS, default="default")
    parser.add_argument("--isv", choices=("final", "first"), default="final")
    add_preset_overrides(parser, TEACHER_STUDENT_OVERRIDES)
    add_expert_from(parser, "the expert's scores and ISV dataset (same preset)")
    add_sweep_options(parser)
    args = parser.parse_args()
    preset, seeds, expert_from = preset_and_expert_from(parser, args, PRESETS)
    torch.set_num_threads(1)
    args.out.mkdir(parents=True, exist_ok=True)

    runs = [
        Run(
            f"seed{seed}",
            run_seed,
            dict(
                seed=seed,
                preset=asdict(preset),
                isv=args.isv,
                out=str(args.out),
                expert_from=expert_from,
            ),
        )
        for seed in seeds
    ]
    finished = list(run_grid(runs, args.out, SweepOptions.from_args(args)).values())
    figure = finished[0]["figure"]
    per_seed = [{k: v for k, v in result.items() if k != "figure"} for result in finished]
    summary = summarize(per_seed)
    settings = {
        "preset": asdict(preset),
        "isv": args.isv,
        "success": {
            "expert": "goal reached at some step of the 50-step episode (distance <= 0.02 m)",
            "student": "sampled pose held 50 steps in pose control: distance <= 0.02 m at the end",
        },
        "expert_algorithm": {
            "algo": "SAC",
            "env": EXPERT_ENV_ID,
            "vec_normalize": VEC_NORMALIZE_KWARGS,
            **SAC_HER_KWARGS,
        },
    }
    # The rest of the transfer: recording the expert's episodes, fitting the teacher.
    transfer_seconds = {
        step: stats(s["seconds"][step] for s in per_seed) for step in ("isv_dataset", "teacher")
    }
    payload = study_payload(
        settings, {**summary, "transfer_seconds": transfer_seconds}, per_seed, torch_threads=1
    )
    write_json(args.out / "results.json", payload)
    path = make_figure(figure, summary, args.out)
    print_model_table(summary, "success")
    print(f"wrote {args.out / 'results.json'} and {path}")


if __name__ == "__main__":
    main()
