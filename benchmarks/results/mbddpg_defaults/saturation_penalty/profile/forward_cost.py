"""What splitting the actor's forward at its tanh costs (one process, 2000 calls each, batch
256, Pendulum-v1's default actor [400, 300]): SB3's ``actor(obs)`` against
``tanh(_actor_pre_tanh(obs))``, and the ``mu[:-1]`` slice alone.

    cd benchmarks/results/mbddpg_defaults/saturation_penalty/profile
    PYTHONPATH=../../../../.. python forward_cost.py
"""

import time

import torch

from coachgan_sb3.mbddpg import ModelBasedDDPG

torch.set_num_threads(1)
model = ModelBasedDDPG("MlpPolicy", "Pendulum-v1", seed=0)
obs = torch.randn(256, 3)
calls = {
    "actor(obs)": lambda: model.actor(obs),
    "tanh(_actor_pre_tanh(obs))": lambda: torch.tanh(model._actor_pre_tanh(obs)),
    "actor.mu[:-1] alone": lambda: model.actor.mu[:-1],
}
for name, call in calls.items():
    for _ in range(50):
        call()
    start = time.perf_counter()
    for _ in range(2000):
        call()
    print(f"{name}: {(time.perf_counter() - start) / 2000 * 1e6:.1f} us")
