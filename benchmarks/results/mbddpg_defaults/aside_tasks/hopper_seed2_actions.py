"""Why ModelBasedDDPG's seed 2 on Hopper-v5 stays at a return of 38: every 500 env steps, one
deterministic episode's mean |action| per joint and length, the share of the last 2000 buffer
states whose actor output lies within 1% of the bounds, and V's mean there (the run's own
settings, as aside.py; stopped by hand after 5500 steps).

    cd benchmarks/results/mbddpg_defaults/aside_tasks
    PYTHONPATH=../../../.. python hopper_seed2_actions.py 2 6000
"""

import sys
from dataclasses import replace

import gymnasium as gym
import numpy as np
import torch

from benchmarks import mbddpg_setup

torch.set_num_threads(1)
seed, steps = int(sys.argv[1]), int(sys.argv[2])
env_id = "Hopper-v5"
shared = mbddpg_setup.ENVS["InvertedPendulum-v5"]
mbddpg_setup.ENVS[env_id] = replace(
    shared, threshold=1000.0, steps=steps, eval_freq=2000, gym_id=env_id
)
model = mbddpg_setup.make_model(env_id, "ModelBasedDDPG", seed, {}, {})
env = gym.make(env_id)
for _ in range(steps // 500):
    model.learn(500, reset_num_timesteps=False)
    obs, _ = env.reset(seed=100)
    actions, total, done, length = [], 0.0, False, 0
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        actions.append(action)
        obs, reward, terminated, truncated, _ = env.step(action)
        total, length, done = total + reward, length + 1, terminated or truncated
    buffer = model.replay_buffer
    states = buffer.observations[: buffer.size()].reshape(-1, 11)[-2000:]
    with torch.no_grad():
        states = torch.as_tensor(states, dtype=torch.float32)
        saturated = float((model.actor(states).abs() > 0.99).float().mean())
        value = model.critic(states).mean().item()
    print(
        f"{model.num_timesteps:6d} eval return {total:7.1f} len {length:4d} "
        f"|a| {np.abs(actions).mean(0).round(2)} saturated {saturated:.2f} V {value:7.2f} "
        f"buffer dones {buffer.dones[: buffer.size()].mean():.3f}",
        flush=True,
    )
