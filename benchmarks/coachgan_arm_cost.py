"""What one more student arm costs once the teacher exists: CoachGAN against PPO from scratch.

The tennis study's teacher (``OUT/seed<k>/teacher.pt`` of ``benchmarks.coachgan_transfer``)
teaches three new arms of 3, 5 and 6 joints with unequal links (1.5 m of reach, as the
default arms), through their analytic kinematics (:class:`~coachgan_sb3.CoachGANStudent`,
never stepping their env). Beside each, PPO learns the same arm from scratch with the expert's
recipe (:func:`~coachgan_sb3.coachgan.tennis.expert.train_expert`: 800k steps keeping the best
of its validations, the second core idle).

Both are scored as in the study, on its 500 held-out launches: PPO's policy playing each ball
from the rest pose, the student's one sampled pose held still. Each learning curve is the
held-out interception against the training's wall-clock seconds (evaluations left out): PPO's
from its validations (then the kept weights are scored on the held-out launches), the
student's every 100 gradient steps. The cost of an arm for CoachGAN is the student's
training time to reach PPO's final interception, against PPO's whole training time.

Writes ``OUT/results.json`` and ``OUT/arm_cost.png``. Usage::

    python -m benchmarks.coachgan_transfer --out runs/transfer
    python -m benchmarks.coachgan_arm_cost --run runs/transfer/seed0 --out runs/arm_cost  # ~20 min
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import torch

import coachgan_envs  # noqa: F401  (registers Tennis2D-v0)
from benchmarks.figures import pyplot, save_figure
from benchmarks.harness import add_out, print_table, study_parser, study_payload, write_json
from coachgan_envs import ArmSpec, LaunchRanges, Tennis2DEnv
from coachgan_sb3 import AnalyticFK, CoachGANStudent
from coachgan_sb3.coachgan.experts import NormalizedPolicy
from coachgan_sb3.coachgan.teacher import Teacher, load_teacher
from coachgan_sb3.coachgan.tennis.evaluation import interception_score, play_policy
from coachgan_sb3.coachgan.tennis.expert import (
    VALIDATION_SEED,
    KeepBestInterception,
    train_expert,
)

#: The study's held-out launches (benchmarks.coachgan_transfer).
HELD_OUT_SEED, HELD_OUT = 12_345, 500
#: New arms: name -> link lengths (m), 1.5 m in all as ArmSpec.default.
ARMS = {
    "3_joints": (0.7, 0.5, 0.3),
    "5_joints": (0.45, 0.35, 0.3, 0.25, 0.15),
    "6_joints": (0.15, 0.2, 0.25, 0.3, 0.3, 0.3),
}
STUDENT_CHUNK = 100


class TimedValidation(KeepBestInterception):
    """:class:`KeepBestInterception` that also records the training seconds (its own
    evaluations left out) at each validation."""

    def _on_training_start(self) -> None:
        super()._on_training_start()
        self.start, self.excluded, self.seconds = time.perf_counter(), 0.0, []

    def _evaluate(self) -> None:
        begin = time.perf_counter()
        self.seconds.append(begin - self.start - self.excluded)
        super()._evaluate()
        self.excluded += time.perf_counter() - begin


def ppo_from_scratch(
    lengths: tuple[float, ...], steps: int, seed: int, held: np.ndarray
) -> dict[str, object]:
    env = Tennis2DEnv(link_lengths=lengths, n_joints=len(lengths), control="pose")
    launches = LaunchRanges().sample(np.random.default_rng(VALIDATION_SEED), 200)
    validation = TimedValidation(env, launches, eval_freq=50_000)
    start = time.perf_counter()
    model = train_expert(
        steps,
        seed=seed,
        n_joints=len(lengths),
        env_kwargs={"link_lengths": lengths},
        validation_launches=0,
        callback=validation,
    )
    seconds = time.perf_counter() - start
    return {
        "interception": play_policy(NormalizedPolicy(model), env, held)["interception"],
        "train_seconds": seconds,
        "curve": {
            "seconds": validation.seconds,
            "steps": [steps for steps, _ in validation.history],
            "validation_interception": [score for _, score in validation.history],
        },
    }


def student_until(
    teacher: Teacher,
    lengths: tuple[float, ...],
    steps: int,
    seed: int,
    held: np.ndarray,
) -> dict[str, object]:
    env = Tennis2DEnv(link_lengths=lengths, n_joints=len(lengths), control="pose")
    arm: ArmSpec = env.arm
    student = CoachGANStudent("MlpPolicy", env, teacher=teacher, isv_map=AnalyticFK(arm), seed=seed)
    seconds, curve = 0.0, {"seconds": [0.0], "interception": []}
    curve["interception"].append(
        interception_score(arm, student.sample_poses(held, seed=seed), held)
    )
    while student.num_timesteps < steps:
        start = time.perf_counter()
        student.learn(STUDENT_CHUNK, reset_num_timesteps=student.num_timesteps == 0)
        seconds += time.perf_counter() - start
        curve["seconds"].append(seconds)
        curve["interception"].append(
            interception_score(arm, student.sample_poses(held, seed=seed), held)
        )
    return {"interception": curve["interception"][-1], "train_seconds": seconds, "curve": curve}


def seconds_to_reach(curve: dict[str, list[float]], key: str, target: float) -> float | None:
    """The first training second at which ``curve[key]`` reaches ``target`` (None: never)."""
    for seconds, value in zip(curve["seconds"], curve[key], strict=True):
        if value >= target:
            return seconds
    return None


def make_figure(rows: dict, out: Path) -> Path:
    plt = pyplot()
    fig, axes = plt.subplots(1, len(rows), figsize=(5 * len(rows), 4), sharey=True)
    for ax, (name, row) in zip(np.atleast_1d(axes), rows.items(), strict=True):
        ppo, student = row["ppo_from_scratch"], row["coachgan_student"]
        ax.plot(
            ppo["curve"]["seconds"],
            ppo["curve"]["validation_interception"],
            "o-",
            label="PPO from scratch (validation)",
        )
        ax.plot(
            np.maximum(student["curve"]["seconds"], 0.1),
            student["curve"]["interception"],
            "-",
            label="CoachGAN student (held-out)",
        )
        ax.axhline(ppo["interception"], ls="--", color="0.4", label="PPO's final (held-out)")
        ax.set_xscale("log")
        ax.set_xlabel("training wall-clock (s)")
        ax.set_title(f"{name.replace('_', ' ')}: {row['links']}")
    np.atleast_1d(axes)[0].set_ylabel("interception")
    np.atleast_1d(axes)[0].legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    return save_figure(fig, out / "arm_cost.png", dpi=110)


def main() -> None:
    parser = study_parser(__doc__)
    parser.add_argument("--run", type=Path, required=True, help="a seed folder of the study")
    add_out(parser)
    parser.add_argument("--ppo-steps", type=int, default=800_000)
    parser.add_argument(
        "--student-steps", type=int, default=6000, help="(the curve shows where it levels off)"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--held-out", type=int, default=HELD_OUT, help="the study's 500")
    parser.add_argument("--arms", nargs="+", choices=sorted(ARMS), default=list(ARMS))
    args = parser.parse_args()
    torch.set_num_threads(1)
    teacher = load_teacher(args.run / "teacher.pt")
    held = LaunchRanges().sample(np.random.default_rng(HELD_OUT_SEED), args.held_out)

    rows = {}
    for name in args.arms:
        lengths = ARMS[name]
        print(f"{name} {lengths}: PPO from scratch, {args.ppo_steps} steps", flush=True)
        ppo = ppo_from_scratch(lengths, args.ppo_steps, args.seed, held)
        print(f"{name}: CoachGAN student, {args.student_steps} steps", flush=True)
        student = student_until(teacher, lengths, args.student_steps, args.seed, held)
        reached = seconds_to_reach(student["curve"], "interception", ppo["interception"])
        rows[name] = {
            "links": list(lengths),
            "ppo_from_scratch": ppo,
            "coachgan_student": student,
            "student_seconds_to_ppo_final": reached,
            "cost_ratio": None if reached is None else reached / ppo["train_seconds"],
        }
    print_table(
        [
            ("arm", "<10"),
            ("PPO", ">7.3f"),
            ("PPO s", ">8.0f"),
            ("student", ">8.3f"),
            ("student s", ">10.1f"),
            ("s to PPO's", ">11"),
            ("ratio", ">8"),
        ],
        [
            (
                name,
                row["ppo_from_scratch"]["interception"],
                row["ppo_from_scratch"]["train_seconds"],
                row["coachgan_student"]["interception"],
                row["coachgan_student"]["train_seconds"],
                "never"
                if row["student_seconds_to_ppo_final"] is None
                else f"{row['student_seconds_to_ppo_final']:.1f}",
                "n/a" if row["cost_ratio"] is None else f"1/{1 / row['cost_ratio']:.0f}",
            )
            for name, row in rows.items()
        ],
    )
    settings = {
        "teacher": str(args.run / "teacher.pt"),
        "ppo_steps": args.ppo_steps,
        "student_steps": args.student_steps,
        "seed": args.seed,
        "held_out": args.held_out,
    }
    write_json(
        args.out / "results.json", study_payload(settings, {"arms": rows}, [], torch_threads=1)
    )
    print(f"wrote {args.out / 'results.json'} and {make_figure(rows, args.out)}")


if __name__ == "__main__":
    main()
