"""Why does a reacher student miss its goals? One seed of ``benchmarks.coachgan_reacher``, from
the expert ISV dataset and teacher it saved, students retrained with several student seeds.

For every (links, student seed) it reports:

- ``success``: the held-out goals reached with the student's pose held in the env (the study's
  score; the only env steps here);
- ``verdict``: the teacher's mean normalised score of the student's fingertips on validation
  goals (1: as the expert's own; no env step);
- for the goals the student misses, the teacher's score at the student's fingertip against its
  score at the goal itself: misses that score *below* the goal mean the student stopped short
  of what its teacher prefers (the generator's optimisation failed: a restart or a better
  start helps), misses that score *above* it mean the teacher misled it (the critic is wrong
  there);
- ``fake_expert_gap_m``: median distance between the student's fingertips and the teacher's
  fake expert's (its generator) for the same goals and noise;
- ``saturated_missed``, ``saturated_reached``: the fraction of joints in ``tanh``'s flat tail
  (pose action beyond ``tanh(SATURATION_BOUND)``, 1.3% of the half range from a limit) in the
  poses for the missed and the reached goals: a generator that pushed a joint there gets no
  gradient to bring it back (issue 19's collapsed students held their distal joints at the
  limit, folded, for the far goals).

``--links N ...`` names arms of N equal links, ``--arms NAME ...`` the study's arms (default
``--links 3 4``). ``--member K`` judges by start K of the saved teacher ensemble alone (does one
start mislead the students where the others do not?). ``--distance-warmup N`` and
``--saturation-penalty W`` train the students with those ``CoachGANStudent`` arguments (W = 0:
as before the penalty existed).

Writes ``OUT/diagnostics.json``. Usage::

    python -m benchmarks.coachgan_reacher --out runs/reacher
    python -m benchmarks.coachgan_reacher_diagnostics --run runs/reacher/seed0 --out runs/diag \\
        --links 3 4 --student-seeds 0 1 2 3
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch

import coachgan_envs  # noqa: F401  (registers the reachers)
from benchmarks.coachgan_reacher import STUDENT_ARMS
from benchmarks.harness import add_out, args_record, print_table, study_parser, write_json
from coachgan_sb3.coachgan import AnalyticFK, CoachGANStudent
from coachgan_sb3.coachgan.reacher.evaluation import disc_goals, score_student
from coachgan_sb3.coachgan.teacher import Teacher, TeacherEnsemble, load_teacher
from coachgan_sb3.nn import SATURATION_BOUND

#: The study's held-out goals and student training (benchmarks.coachgan_reacher's defaults).
HELD_OUT_SEED, HELD_OUT, STUDENT_STEPS = 12_345, 500, 4000
#: Validation goals for the teacher's verdict, apart from the held-out ones.
VALIDATION_SEED = 99


def diagnose(
    teacher: Teacher,
    arm_kwargs: dict[str, Any],
    student_seed: int,
    steps: int,
    goals: np.ndarray,
    distance_warmup: int = 0,
    saturation_penalty: float = 1.0,
) -> dict[str, float]:
    env = gym.make("PlanarReacher-v0", **arm_kwargs, control="pose")
    fk = AnalyticFK(env.unwrapped.arm, point="tool_tip")
    student = CoachGANStudent(
        "MlpPolicy",
        env,
        teacher=teacher,
        isv_map=fk,
        seed=student_seed,
        distance_warmup=distance_warmup,
        saturation_penalty=saturation_penalty,
    )
    student.learn(steps)
    scores, tips = score_student(student, env, goals, student_seed, env_seed=HELD_OUT_SEED)
    radius, disc = env.unwrapped.distance_threshold, env.unwrapped.target_radius
    validation = disc_goals(np.random.default_rng(VALIDATION_SEED), len(goals), radius=disc)

    def teacher_scores(conditions: np.ndarray, points: np.ndarray) -> np.ndarray:
        c, x = (torch.as_tensor(a, dtype=torch.float32) for a in (conditions, points))
        with torch.no_grad():
            return teacher.score(c, x).numpy().ravel()

    missed = np.linalg.norm(tips - goals, axis=1) > radius
    actions = env.unwrapped.arm.normalize(student.sample_poses(goals, seed=student_seed))
    saturated = np.abs(actions) > np.tanh(SATURATION_BOUND)
    gen = torch.Generator().manual_seed(student_seed)
    with torch.no_grad():
        z = torch.randn(len(goals), teacher.latent_dim, generator=gen)
        fake = teacher.generate(torch.as_tensor(goals, dtype=torch.float32), z).numpy()
    return {
        "success": scores["success"],
        "verdict": student.verdict(validation, seed=student_seed),
        "missed": int(missed.sum()),
        "missed_score_at_student": float(teacher_scores(goals, tips)[missed].mean())
        if missed.any()
        else float("nan"),
        "missed_score_at_goal": float(teacher_scores(goals, goals)[missed].mean())
        if missed.any()
        else float("nan"),
        "fake_expert_gap_m": float(np.median(np.linalg.norm(tips - fake, axis=1))),
        "saturated_missed": float(saturated[missed].mean()) if missed.any() else float("nan"),
        "saturated_reached": float(saturated[~missed].mean()) if (~missed).any() else float("nan"),
    }


def main() -> None:
    parser = study_parser(__doc__)
    parser.add_argument("--run", type=Path, required=True, help="a seed folder of the study")
    add_out(parser)
    parser.add_argument("--links", type=int, nargs="+", default=[], help="equal-link arms")
    parser.add_argument(
        "--arms", nargs="+", choices=list(STUDENT_ARMS), default=[], help="the study's arms"
    )
    parser.add_argument("--student-seeds", type=int, nargs="+", default=[0, 1, 2, 3])
    parser.add_argument("--steps", type=int, default=STUDENT_STEPS)
    parser.add_argument("--goals", type=int, default=HELD_OUT)
    parser.add_argument(
        "--distance-warmup", type=int, default=0, help="CoachGANStudent's distance_warmup"
    )
    parser.add_argument("--saturation-penalty", type=float, default=1.0, help="CoachGANStudent's")
    parser.add_argument(
        "--member", type=int, help="judge by this start of a teacher ensemble alone (from 0)"
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    teacher = load_teacher(args.run / "teacher.pt")
    if args.member is not None:
        members = teacher.members if isinstance(teacher, TeacherEnsemble) else [teacher]
        if not 0 <= args.member < len(members):
            parser.error(f"--member must be in [0, {len(members) - 1}] for this teacher")
        teacher = members[args.member]
    disc = gym.make("PlanarReacher-v0").unwrapped.target_radius
    goals = disc_goals(np.random.default_rng(HELD_OUT_SEED), args.goals, radius=disc)
    arms = {f"{n} links": {"n_links": n} for n in args.links or ([] if args.arms else [3, 4])}
    for name in args.arms:
        lengths = STUDENT_ARMS[name]
        arms[name.replace("_", " ")] = {"n_links": len(lengths), "link_lengths": lengths}
    rows = {
        f"{arm}, student seed {s}": diagnose(
            teacher, kwargs, s, args.steps, goals, args.distance_warmup, args.saturation_penalty
        )
        for arm, kwargs in arms.items()
        for s in args.student_seeds
    }
    print_table(
        [
            ("student", "<34"),
            ("success", ">8.3f"),
            ("verdict", ">8.3f"),
            ("missed", ">7d"),
            ("score@student", ">14.3f"),
            ("score@goal", ">11.3f"),
            ("gap to fake, m", ">15.4f"),
            ("sat. missed", ">12.2f"),
            ("sat. reached", ">13.2f"),
        ],
        [
            (name, r["success"], r["verdict"], r["missed"], r["missed_score_at_student"])
            + (r["missed_score_at_goal"], r["fake_expert_gap_m"])
            + (r["saturated_missed"], r["saturated_reached"])
            for name, r in rows.items()
        ],
    )
    write_json(args.out / "diagnostics.json", {"args": args_record(args), "students": rows})
    print(f"wrote {args.out / 'diagnostics.json'}")


if __name__ == "__main__":
    main()
