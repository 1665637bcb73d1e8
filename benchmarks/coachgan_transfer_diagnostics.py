"""Why does a tennis student miss? One seed of ``benchmarks.coachgan_transfer``, from the
teachers and ISV maps its students saved, students retrained with several student seeds.

For every (student kind, student seed) it reports, on the study's 500 held-out launches:

- ``interception``: the launches the student's sampled pose intercepts, held still (the study's
  score, by the batched check);
- ``verdict``: the teacher's mean normalised score of the student's ISV on 512 validation
  launches (1: as the expert's own; no env step);
- ``link_first``, ``no_contact``: the misses split into those where a link of the arm meets
  the ball before the bat (a teacher of bat positions cannot see the links) and those where
  nothing meets it (the bat is off the ball's path).

A verdict above 1 with a low interception says the teacher is misled (it prefers ISV that do
not intercept); equal verdicts with different interceptions say it cannot tell the students
apart; a low verdict that restarts lift says the student's start was at fault.

Writes ``OUT/diagnostics.json``. Usage::

    python -m benchmarks.coachgan_transfer --out runs/transfer
    python -m benchmarks.coachgan_transfer_diagnostics --run runs/transfer/seed0 --out runs/diag
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

import coachgan_envs  # noqa: F401  (registers Tennis2D-v0)
from benchmarks.harness import add_out, args_record, print_table, study_parser, write_json
from coachgan_envs import LaunchRanges, Tennis2DEnv
from coachgan_envs.tennis.interception import check_interception
from coachgan_sb3 import CoachGANStudent

#: The study's held-out launches and student training (benchmarks.coachgan_transfer).
HELD_OUT_SEED, HELD_OUT, STUDENT_STEPS = 12_345, 500, 3000
#: Validation launches for the teacher's verdict, apart from the held-out ones.
VALIDATION_SEED = 777
KINDS = ("actual_kinematics", "approximated_kinematics", "rebound_speed")


def diagnose(
    saved: CoachGANStudent, student_seed: int, steps: int, held: np.ndarray, validation: np.ndarray
) -> dict[str, float]:
    """A student of ``saved``'s arm, teacher and ISV map, trained from ``student_seed``."""
    env = Tennis2DEnv(n_joints=saved.arm.n_joints, control="pose")
    student = CoachGANStudent(
        "MlpPolicy", env, teacher=saved.teacher, isv_map=saved.isv_map, seed=student_seed
    ).learn(steps)
    check = check_interception(saved.arm, student.sample_poses(held, seed=student_seed), held)
    missed = ~check.intercepted
    return {
        "interception": float(check.intercepted.mean()),
        "verdict": student.verdict(validation, seed=student_seed),
        "link_first": int((missed & (check.contact_substep >= 0)).sum()),
        "no_contact": int((missed & (check.contact_substep < 0)).sum()),
    }


def main() -> None:
    parser = study_parser(__doc__)
    parser.add_argument("--run", type=Path, required=True, help="a seed folder of the study")
    add_out(parser)
    parser.add_argument("--kinds", nargs="+", choices=KINDS, default=list(KINDS))
    parser.add_argument("--student-seeds", type=int, nargs="+", default=[0, 1, 2, 3])
    parser.add_argument("--steps", type=int, default=STUDENT_STEPS)
    parser.add_argument("--launches", type=int, default=HELD_OUT)
    args = parser.parse_args()
    torch.set_num_threads(1)
    held = LaunchRanges().sample(np.random.default_rng(HELD_OUT_SEED), args.launches)
    validation = LaunchRanges().sample(np.random.default_rng(VALIDATION_SEED), 512)
    rows = {}
    for kind in args.kinds:
        saved = CoachGANStudent.load(args.run / f"student_{kind}.zip")
        for seed in args.student_seeds:
            rows[f"{kind}, student seed {seed}"] = diagnose(
                saved, seed, args.steps, held, validation
            )
    print_table(
        [
            ("student", "<38"),
            ("interception", ">13.3f"),
            ("verdict", ">8.3f"),
            ("link first", ">11d"),
            ("no contact", ">11d"),
        ],
        [
            (name, r["interception"], r["verdict"], r["link_first"], r["no_contact"])
            for name, r in rows.items()
        ],
    )
    write_json(args.out / "diagnostics.json", {"args": args_record(args), "students": rows})
    print(f"wrote {args.out / 'diagnostics.json'}")


if __name__ == "__main__":
    main()
