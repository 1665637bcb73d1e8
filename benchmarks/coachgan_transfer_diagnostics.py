"""Why does a tennis student miss? One seed of ``benchmarks.coachgan_transfer``, from the
teachers and ISV maps its students saved, students retrained with several student seeds. The
student seed that is the study's own seed gives the study's student again (the study builds
each student just before it learns).

For every (student kind, student seed) it reports, on the study's 500 held-out launches:

- ``interception``: the launches the student's sampled pose intercepts, held still (the study's
  score, by the batched check);
- ``verdict``: the teacher's mean normalised score of the student's ISV on 512 validation
  launches (1: as the expert's own; no env step);
- ``link_first``, ``no_contact``: the misses split into those where a link of the arm meets
  the ball before the bat and those where nothing meets it (the bat is off the ball's path);
- ``bat_blocked``, ``bat_beside``: the link-first misses split again, into a link in front of
  a bat that would have met the ball (a teacher of bat positions cannot see the links) and a
  bat that passes beside the ball, which a link behind it then catches (the bat is just off
  the path).

A verdict above 1 with a low interception says the teacher is misled (it prefers ISV that do
not intercept); equal verdicts with different interceptions say it cannot tell the students
apart; a low verdict that restarts lift says the student's start was at fault.

``--refit-rebound far near`` also fits the rebound predictor and teacher again from the run's
ISV dataset, with far misses only and with the near misses too (the study's), and diagnoses
their rebound students: whether the predictor's blind spot beside the ball's path is what
the students' no-contact misses come from.

``--rebound-members 1 3`` fits the rebound teacher again through the run's own rebound
predictor (its first member) averaged with 0 and 2 more, fitted as the study fits its members,
and diagnoses their students: whether students fail through one predictor's own errors.

Writes ``OUT/diagnostics.json``. Usage::

    python -m benchmarks.coachgan_transfer --out runs/transfer
    python -m benchmarks.coachgan_transfer_diagnostics --run runs/transfer/seed0 --out runs/diag
    python -m benchmarks.coachgan_transfer_diagnostics --run runs/transfer/seed0 --out runs/diag \
        --kinds rebound_speed --refit-rebound far near
    python -m benchmarks.coachgan_transfer_diagnostics --run runs/transfer/seed9 --out runs/diag \
        --kinds --rebound-members 1 3
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

import coachgan_envs  # noqa: F401  (registers Tennis2D-v0)
from benchmarks.coachgan_transfer import (
    EXPERT_JOINTS,
    HELD_OUT_SEED,
    PRESETS,
    REBOUND_MEMBER_SEED_STRIDE,
    REBOUND_TEACHER_SEED_OFFSET,
    STUDENT_JOINTS,
    fit_rebound_member,
    fit_rebound_predictor,
)
from benchmarks.harness import add_out, args_record, print_table, study_parser, write_json
from coachgan_envs import ArmSpec, LaunchRanges, Tennis2DEnv
from coachgan_envs.datasets import ISVDataset
from coachgan_envs.tennis.interception import check_interception, tool_touches
from coachgan_sb3 import AnalyticFK, CoachGANStudent, ISVChain, ReboundEnsemble
from coachgan_sb3.coachgan.teacher import Teacher, fit_teachers
from coachgan_sb3.coachgan.tennis.isv_data import held_bat_rebounds

#: The main job's held-out launches and student training (benchmarks.coachgan_transfer).
HELD_OUT, STUDENT_STEPS = PRESETS["small"].held_out, PRESETS["small"].student_steps
#: Validation launches for the teacher's verdict, apart from the held-out ones.
VALIDATION_SEED = 777
KINDS = ("actual_kinematics", "approximated_kinematics", "rebound_speed")


def diagnose(
    teacher: Teacher,
    isv_map: torch.nn.Module,
    arm: ArmSpec,
    student_seed: int,
    steps: int,
    held: np.ndarray,
    validation: np.ndarray,
) -> dict[str, float]:
    """A student of ``arm`` taught by ``teacher`` through ``isv_map``, from ``student_seed``."""
    env = Tennis2DEnv(n_joints=arm.n_joints, control="pose")
    student = CoachGANStudent(
        "MlpPolicy", env, teacher=teacher, isv_map=isv_map, seed=student_seed
    ).learn(steps)
    poses = student.sample_poses(held, seed=student_seed)
    check = check_interception(arm, poses, held)
    missed = ~check.intercepted
    link_first = missed & (check.contact_substep >= 0)
    bat_meets = tool_touches(arm, poses, held)
    return {
        "interception": float(check.intercepted.mean()),
        "verdict": student.verdict(validation, seed=student_seed),
        "link_first": int(link_first.sum()),
        "bat_blocked": int((link_first & bat_meets).sum()),
        "bat_beside": int((link_first & ~bat_meets).sum()),
        "no_contact": int((missed & (check.contact_substep < 0)).sum()),
    }


def rebound_teacher(
    rebounds: ISVDataset, seed: int, predictor: torch.nn.Module, teacher_steps: int
) -> tuple[Teacher, ISVChain]:
    """The rebound teacher fitted again on a run's held-bat ``rebounds`` through
    ``predictor`` as the study fits it, and the students' ISV map through the same."""
    teacher = fit_teachers(
        rebounds.condition,
        rebounds.bat_position,
        teacher_steps,
        PRESETS["small"].teacher_members,
        seed + REBOUND_TEACHER_SEED_OFFSET,
        isv_transform=predictor,
    )
    return teacher, ISVChain(AnalyticFK(ArmSpec.default(STUDENT_JOINTS)), predictor)


def main() -> None:
    parser = study_parser(__doc__)
    parser.add_argument("--run", type=Path, required=True, help="a seed folder of the study")
    add_out(parser)
    parser.add_argument("--kinds", nargs="*", choices=KINDS, default=list(KINDS))
    parser.add_argument("--student-seeds", type=int, nargs="+", default=[0, 1, 2, 3])
    parser.add_argument("--steps", type=int, default=STUDENT_STEPS)
    parser.add_argument("--launches", type=int, default=HELD_OUT)
    parser.add_argument(
        "--refit-rebound",
        choices=("far", "near"),
        nargs="+",
        default=[],
        help="also fit the rebound predictor and teacher again from the run's ISV dataset, with "
        "far misses only or with the near misses too, and diagnose their rebound students",
    )
    parser.add_argument(
        "--rebound-members",
        type=int,
        nargs="+",
        default=[],
        help="also fit the rebound teacher again through the run's own rebound predictor "
        "averaged with K - 1 more members, for each K, and diagnose their rebound students",
    )
    parser.add_argument(
        "--seed",
        type=int,
        help="the run's study seed, for --refit-rebound and --rebound-members (default: from "
        "--run)",
    )
    parser.add_argument(
        "--teacher-steps",
        type=int,
        default=PRESETS["small"].teacher_steps,
        help="steps of each refitted teacher start",
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    held = LaunchRanges().sample(np.random.default_rng(HELD_OUT_SEED), args.launches)
    validation = LaunchRanges().sample(np.random.default_rng(VALIDATION_SEED), 512)
    judged = {}  # name -> (teacher, ISV map, arm)
    for kind in args.kinds:
        saved = CoachGANStudent.load(args.run / f"student_{kind}.zip")
        judged[kind] = (saved.teacher, saved.isv_map, saved.arm)
    if any(k < 1 for k in args.rebound_members):
        parser.error(f"--rebound-members must be >= 1, got {args.rebound_members}")
    if args.refit_rebound or args.rebound_members:
        study_seed = args.seed
        if study_seed is None:
            try:
                study_seed = int(args.run.name.removeprefix("seed"))
            except ValueError:
                parser.error(f"--run {args.run} is not a seed<k> folder: give --seed")
        # The held-bat replays, once for both fits
        data = ISVDataset.load(args.run / "isv_dataset.npz").intercepted_only()
        rebounds = held_bat_rebounds(data, EXPERT_JOINTS)
    student_arm = ArmSpec.default(STUDENT_JOINTS)
    for misses in args.refit_rebound:
        predictor, _ = fit_rebound_predictor(
            rebounds, study_seed, misses == "near", PRESETS["small"].rebound_members
        )
        judged[f"rebound_speed, refit, {misses} misses"] = (
            *rebound_teacher(rebounds, study_seed, predictor, args.teacher_steps),
            student_arm,
        )
    if args.rebound_members:
        own = CoachGANStudent.load(args.run / "student_rebound_speed.zip").isv_map.rebound
        own = own.members[0] if isinstance(own, ReboundEnsemble) else own
        more = [
            fit_rebound_member(rebounds, study_seed + REBOUND_MEMBER_SEED_STRIDE * k)[0]
            for k in range(1, max(args.rebound_members))
        ]
        for k in args.rebound_members:
            predictor = ReboundEnsemble([own, *more[: k - 1]])
            judged[f"rebound_speed, own predictor and {k - 1} more"] = (
                *rebound_teacher(rebounds, study_seed, predictor, args.teacher_steps),
                student_arm,
            )
    rows = {}
    for name, (teacher, isv_map, arm) in judged.items():
        for seed in args.student_seeds:
            rows[f"{name}, student seed {seed}"] = diagnose(
                teacher, isv_map, arm, seed, args.steps, held, validation
            )
    print_table(
        [
            ("student", "<60"),
            ("interception", ">13.3f"),
            ("verdict", ">8.3f"),
            ("link first", ">11d"),
            ("bat blocked", ">12d"),
            ("bat beside", ">11d"),
            ("no contact", ">11d"),
        ],
        [
            (
                name,
                r["interception"],
                r["verdict"],
                r["link_first"],
                r["bat_blocked"],
                r["bat_beside"],
                r["no_contact"],
            )
            for name, r in rows.items()
        ],
    )
    write_json(args.out / "diagnostics.json", {"args": args_record(args), "students": rows})
    print(f"wrote {args.out / 'diagnostics.json'}")


if __name__ == "__main__":
    main()
