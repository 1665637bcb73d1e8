"""The share of the teacher's generated contacts (one per launch, 4096 launches) farther from
the arm's base than its bat centre can get (links stretched out plus half the bat), for three
arms of the check: what a warning by distance would see.

    PYTHONPATH=. python benchmarks/results/new_arms/reach_share.py RUN/seed0
"""

import sys
from pathlib import Path

import numpy as np
import torch

from coachgan_envs import ArmSpec, LaunchRanges
from coachgan_sb3.coachgan.teacher import load_teacher

torch.manual_seed(0)
teacher = load_teacher(Path(sys.argv[1]) / "teacher.pt")
launches = LaunchRanges().sample(np.random.default_rng(0), 4096)
c = torch.as_tensor(launches, dtype=torch.float32)
with torch.no_grad():
    contacts = teacher.isv(c, teacher.generate(c)).double().numpy()
for lengths in [(0.375,) * 4, (0.55, 0.45, 0.35), (0.5, 0.4, 0.3)]:
    arm = ArmSpec(link_lengths=lengths)
    reach = sum(lengths) + arm.tool_length / 2
    beyond = np.linalg.norm(contacts - np.asarray(arm.base), axis=-1) > reach
    print(f"links {lengths}: bat centre reach {reach:.2f} m, share beyond {beyond.mean():.3f}")
