"""A check of the tennis transfer on arms no benchmark or test uses: the main job's teacher
(``OUT/seed<k>/teacher.pt`` of ``python -m benchmarks.coachgan_transfer --out OUT``) teaches
students of other shapes on the constructor's defaults, as a user would write it
(``CoachGANStudent("MlpPolicy", env, teacher=teacher, isv_map="analytic", seed=s)``,
``learn(1500)``), each scored on the study's 500 held-out launches (one sampled pose per
ball, the arm held still), beside the share of those launches for which the IK search finds an
intercepting pose of the arm (``find_intercepting_poses``: what any pose-holding policy can
reach). Nothing was tuned on these arms.

    PYTHONPATH=. python benchmarks/results/new_arms/new_arms.py RUN/seed0 [SEEDS ...]

Prints one JSON line per (arm, seed).
"""

import json
import sys
import time
from functools import partial
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

import coachgan_envs  # noqa: F401  (registers Tennis2D-v0)
from coachgan_envs import LaunchRanges
from coachgan_envs.tennis.solver import find_intercepting_poses
from coachgan_sb3 import CoachGANStudent
from coachgan_sb3.coachgan.teacher import load_teacher
from coachgan_sb3.coachgan.tennis.evaluation import interception_score

#: name -> link lengths (m). The expert's arm is 4 equal links of 0.375 m (1.5 m).
ARMS = {
    "2 joints (0.9, 0.6)": (0.9, 0.6),
    "4 joints, growing (0.2, 0.3, 0.4, 0.6)": (0.2, 0.3, 0.4, 0.6),
    "7 equal joints (1.5 m)": (1.5 / 7,) * 7,
    "8 joints, long base (0.6, 0.2, 0.15, 0.15, 0.1 x 4)": (
        0.6,
        0.2,
        0.15,
        0.15,
        0.1,
        0.1,
        0.1,
        0.1,
    ),
    "3 joints, 1.8 m (0.8, 0.6, 0.4)": (0.8, 0.6, 0.4),
    "3 joints, 1.35 m (0.55, 0.45, 0.35)": (0.55, 0.45, 0.35),
    "3 joints, 1.2 m (0.5, 0.4, 0.3)": (0.5, 0.4, 0.3),
}

torch.set_num_threads(1)
run = Path(sys.argv[1])
seeds = [int(s) for s in sys.argv[2:]] or [0]
teacher = load_teacher(run / "teacher.pt")
held = LaunchRanges().sample(np.random.default_rng(12_345), 500)
for name, lengths in ARMS.items():
    make_env = partial(
        gym.make, "Tennis2D-v0", n_joints=len(lengths), link_lengths=lengths, control="pose"
    )
    arm = make_env().unwrapped.arm
    _, found = find_intercepting_poses(arm, held, np.random.default_rng(0))
    for seed in seeds:
        env = make_env()
        student = CoachGANStudent("MlpPolicy", env, teacher=teacher, isv_map="analytic", seed=seed)
        untrained = interception_score(arm, student.sample_poses(held, seed=seed), held)
        start = time.perf_counter()
        student.learn(1500)
        seconds = time.perf_counter() - start
        score = interception_score(arm, student.sample_poses(held, seed=seed), held)
        print(
            json.dumps(
                {
                    "arm": name,
                    "links": list(lengths),
                    "seed": seed,
                    "reachable": float(found.mean()),
                    "untrained": untrained,
                    "interception": score,
                    "seconds": round(seconds, 1),
                }
            ),
            flush=True,
        )
