"""A screen of the tennis transfer to arms of other shapes (RESULTS.md, "Eight more arm
shapes"): one saved kinematic teacher teaches a student per arm through its analytic kinematics
for 3000 steps (``benchmarks.coachgan_arm_cost.student_until``, student seed 0), scored on the
study's 500 held-out launches. Usage, from the repository root::

    PYTHONPATH=. python benchmarks/results/coachgan_arm_shapes/arm_shapes.py RUN/seed0/teacher.pt
"""

import sys

import numpy as np
import torch

from benchmarks.coachgan_arm_cost import HELD_OUT, HELD_OUT_SEED, student_until
from coachgan_envs import LaunchRanges
from coachgan_sb3.coachgan.teacher import load_teacher

#: name -> link lengths (m); the expert's arm has 1.5 m of links (and a 0.2 m bat) as these,
#: but for the two reach variants.
ARMS = {
    "2 joints (0.8, 0.7)": (0.8, 0.7),
    "3 equal joints": (0.5, 0.5, 0.5),
    "4 joints (0.6, 0.4, 0.3, 0.2)": (0.6, 0.4, 0.3, 0.2),
    "7 equal joints": (1.5 / 7,) * 7,
    "8 joints, 0.25 and 0.125 alternating": (0.25, 0.125) * 4,
    "6 joints, long base (0.6, 0.3, 0.2, 0.2, 0.1, 0.1)": (0.6, 0.3, 0.2, 0.2, 0.1, 0.1),
    "5 joints, 1.2 m of links": (0.24,) * 5,
    "5 joints, 1.8 m of links": (0.36,) * 5,
}


def main(teacher_path: str) -> None:
    torch.set_num_threads(1)
    teacher = load_teacher(teacher_path)
    held = LaunchRanges().sample(np.random.default_rng(HELD_OUT_SEED), HELD_OUT)
    for name, lengths in ARMS.items():
        run = student_until(teacher, lengths, 3000, 0, held)
        curve = run["curve"]["interception"]
        print(
            f"{name}: final {run['interception']:.3f}, best of the curve {max(curve):.3f}, "
            f"untrained {curve[0]:.3f}, {run['train_seconds']:.1f} s",
            flush=True,
        )


if __name__ == "__main__":
    main(sys.argv[1])
