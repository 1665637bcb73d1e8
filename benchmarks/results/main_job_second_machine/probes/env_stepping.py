"""Seconds of the expert's 8 Tennis2D envs stepping 40960 steps of random actions, no policy."""

import time

import numpy as np
import torch

from coachgan_sb3.coachgan.tennis.expert import make_tennis_vec_env

torch.set_num_threads(1)
venv = make_tennis_vec_env(8, 0, 4)
venv.reset()
actions = np.random.default_rng(0).uniform(-1, 1, size=(5120, 8, 4)).astype(np.float32)
start = time.perf_counter()
for action in actions:
    venv.step(action)
print("dummy env-only s for 40960 steps", time.perf_counter() - start)
