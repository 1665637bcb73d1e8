"""Is Tennis2D well posed? Measure, for arms of several joint counts:

- the fraction of sampled launches that *some* pose intercepts (an IK search, checked by the
  batched interception check), and
- the best interception rate of a *single fixed* pose: searched among every intercepting pose
  found plus random poses, the best 20 on the search launches then scored on as many held-out
  launches (a pose picked on a sample looks better on it than it is).

A well-posed task has the first near 1 (the task is solvable) and the second small (a policy
must look at the ball). Usage::

    python -m benchmarks.tennis_well_posed --launches 1000 --out runs/well_posed
"""

from __future__ import annotations

import time

import numpy as np

from benchmarks.harness import add_out, add_seed, args_record, print_table, study_parser, write_json
from coachgan_envs import ArmSpec, Court, LaunchRanges
from coachgan_envs.tennis.interception import fixed_pose_rates
from coachgan_envs.tennis.solver import find_intercepting_poses


def measure(n_joints: int, n_launches: int, n_random: int, seed: int) -> dict[str, float]:
    rng = np.random.default_rng(seed)
    arm, court = ArmSpec.default(n_joints), Court()
    launches = LaunchRanges().sample(rng, n_launches)
    held_out = LaunchRanges().sample(rng, n_launches)
    start = time.perf_counter()
    poses, found = find_intercepting_poses(arm, launches, rng, court)
    candidates = np.concatenate([poses[found], arm.sample_poses(rng, n_random)])
    rates = fixed_pose_rates(arm, candidates, launches, court)
    best = candidates[np.argsort(rates)[-20:]]
    return {
        "n_joints": n_joints,
        "launches": n_launches,
        "interceptable": float(found.mean()),
        "best_fixed_pose_search": float(rates.max()),
        "best_fixed_pose_held_out": float(fixed_pose_rates(arm, best, held_out, court).max()),
        "fixed_poses_tried": len(candidates),
        "seconds": time.perf_counter() - start,
    }


def main() -> None:
    parser = study_parser(__doc__)
    parser.add_argument("--launches", type=int, default=1000)
    parser.add_argument("--random-poses", type=int, default=500)
    parser.add_argument("--joints", type=int, nargs="+", default=[3, 4, 5, 6])
    add_seed(parser)
    add_out(parser, default="runs/well_posed")
    args = parser.parse_args()

    rows = [measure(n, args.launches, args.random_poses, args.seed) for n in args.joints]
    keys = ("n_joints", "interceptable", "best_fixed_pose_search", "best_fixed_pose_held_out")
    print_table(
        [
            ("joints", ">6"),
            ("interceptable", ">14.3f"),
            ("best fixed (search)", ">20.3f"),
            ("(held out)", ">11.3f"),
        ],
        ([r[k] for k in keys] for r in rows),
    )
    out = write_json(args.out / "well_posed.json", {"args": args_record(args), "results": rows})
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
