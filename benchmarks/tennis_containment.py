"""Does the ball stay in the Tennis2D court at every speed the arm can give it?

Random play (uniform actions) with ``gym.make("Tennis2D-v0", ...)`` for a number of env steps
per setting. After every step the ball centre is checked against the court's boundary lines
(the wall ``x = 0``, the floor ``y = 0``, the out line ``x = court.width``): a ball whose centre
is past one of them has left the court. Reported per setting: episodes, episodes in which the
ball was ever outside the court, and how the episodes ended (``info["terminated_by"]`` or
truncated). Usage::

    python -m benchmarks.tennis_containment --steps 100000 --out benchmarks/results
"""

from __future__ import annotations

import time
from collections import Counter

import gymnasium as gym
import numpy as np

import coachgan_envs  # noqa: F401  (registers Tennis2D-v0)
from benchmarks.harness import add_out, add_seed, args_record, print_table, study_parser, write_json

SETTINGS = {
    "velocity, 4 joints": {"control": "velocity"},
    "pose, 4 joints": {"control": "pose"},
    "velocity, 6 joints": {"control": "velocity", "n_joints": 6},
    "pose, 6 joints": {"control": "pose", "n_joints": 6},
    "velocity, max_joint_speed=100": {"control": "velocity", "max_joint_speed": 100.0},
    "pose, max_joint_speed=100": {"control": "pose", "max_joint_speed": 100.0},
    # Beyond about 470 rad/s a joint crosses its whole range in one 0.02 s step: every faster
    # setting moves the arm the same way, from limit to limit.
    "velocity, max_joint_speed=1e4": {"control": "velocity", "max_joint_speed": 1e4},
    "pose, max_joint_speed=1e4": {"control": "pose", "max_joint_speed": 1e4},
}


def outside(ball: np.ndarray, width: float) -> bool:
    x, y = ball[0], ball[1]
    return bool(x < 0.0 or y < 0.0 or x > width)


def measure(kwargs: dict, n_steps: int, seed: int) -> dict:
    env = gym.make("Tennis2D-v0", **kwargs)
    env.action_space.seed(seed)
    width = env.unwrapped.court.width
    env.reset(seed=seed)
    episodes, escaped, was_outside, ends, max_speed = 0, 0, False, Counter(), 0.0
    start = time.perf_counter()
    for _ in range(n_steps):
        _, _, terminated, truncated, info = env.step(env.action_space.sample())
        ball = env.unwrapped.ball_state
        was_outside |= outside(ball, width)
        max_speed = max(max_speed, float(np.hypot(ball[2], ball[3])))
        if terminated or truncated:
            episodes += 1
            escaped += was_outside
            ends[info.get("terminated_by", "") if terminated else "truncated"] += 1
            was_outside = False
            env.reset()
    env.close()
    return {
        "kwargs": kwargs,
        "steps": n_steps,
        "episodes": episodes,
        "ball_left_court": escaped,
        "ends": dict(ends),
        "max_ball_speed": max_speed,
        "seconds": time.perf_counter() - start,
    }


def main() -> None:
    parser = study_parser(__doc__)
    parser.add_argument("--steps", type=int, default=100_000, help="env steps per setting")
    add_seed(parser)
    add_out(parser, default="runs/containment")
    args = parser.parse_args()

    rows = {name: measure(kwargs, args.steps, args.seed) for name, kwargs in SETTINGS.items()}
    print_table(
        [
            ("setting", "<32"),
            ("episodes", ">8"),
            ("left court", ">10"),
            ("max speed", ">10.1f"),
            ("ends", ""),
        ],
        (
            (
                name,
                r["episodes"],
                r["ball_left_court"],
                r["max_ball_speed"],
                ", ".join(f"{k} {v}" for k, v in sorted(r["ends"].items())),
            )
            for name, r in rows.items()
        ),
    )
    payload = {"args": args_record(args), "results": rows}
    out = write_json(args.out / "containment.json", payload)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
