"""Held-out interception of a main-job run's three students, with noise seeds 0-4 and with
z = 0. Usage: ``PYTHONPATH=. python students_deterministic.py RUN/seed0``."""

import sys

import numpy as np
import torch

import benchmarks.coachgan_transfer as study
from coachgan_envs import ArmSpec, LaunchRanges
from coachgan_sb3 import CoachGANStudent
from coachgan_sb3.coachgan.tennis.evaluation import interception_score

torch.set_num_threads(1)
run = sys.argv[1]
held = LaunchRanges().sample(np.random.default_rng(study.HELD_OUT_SEED), 500)
arm = ArmSpec.default(study.STUDENT_JOINTS)
for name in ("actual_kinematics", "approximated_kinematics", "rebound_speed"):
    student = CoachGANStudent.load(f"{run}/student_{name}.zip", env=study.student_env())
    noisy = [interception_score(arm, student.sample_poses(held, seed=s), held) for s in range(5)]
    zero = interception_score(arm, student.sample_poses(held, deterministic=True), held)
    print(name, "stochastic seeds 0-4", noisy, "deterministic", zero)
