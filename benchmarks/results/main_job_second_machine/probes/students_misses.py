"""The launches a main-job run's actual-kinematics student misses (noise seed 0), and how many
of 20000 random held poses of its arm intercept each. Usage: ``PYTHONPATH=. python
students_misses.py RUN/seed0``."""

import sys

import numpy as np
import torch

import benchmarks.coachgan_transfer as study
from coachgan_envs import ArmSpec, LaunchRanges
from coachgan_envs.tennis.interception import check_interception, tool_touches
from coachgan_sb3 import CoachGANStudent

torch.set_num_threads(1)
run = sys.argv[1]
held = LaunchRanges().sample(np.random.default_rng(study.HELD_OUT_SEED), 500)
arm = ArmSpec.default(study.STUDENT_JOINTS)
student = CoachGANStudent.load(f"{run}/student_actual_kinematics.zip", env=study.student_env())
poses = student.sample_poses(held, seed=0)
result = check_interception(arm, poses, held)
missed = np.flatnonzero(~result.intercepted)
tool = tool_touches(arm, poses, held)
contacts = (result.contact_substep[missed] >= 0).sum()
print("missed", len(missed), "contact", contacts, "tool alone would touch", tool[missed].sum())
rng = np.random.default_rng(0)
for i in missed:
    candidates = arm.sample_poses(rng, 20000)
    hits = check_interception(arm, candidates, np.repeat(held[i : i + 1], len(candidates), 0))
    print(
        i, held[i].round(2), "random held poses intercepting:", hits.intercepted.sum(), "of", 20000
    )
