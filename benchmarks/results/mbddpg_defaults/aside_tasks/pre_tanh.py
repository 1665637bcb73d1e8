"""How far past tanh's knee the benchmark envs' actors go: ModelBasedDDPG on its defaults (the
benchmark's settings, seed 0) for the steps its seed 0 took to the threshold, and every 500 steps
the actor's pre-tanh outputs on the last 2000 buffer states: the largest |u| and the share with
|u| > 2.5 (tanh(2.5) = 0.987, where CoachGANStudent's saturation_penalty starts).

    PYTHONPATH=. python benchmarks/results/mbddpg_defaults/aside_tasks/pre_tanh.py ENV STEPS
"""

import sys

import torch

from benchmarks import mbddpg_setup

torch.set_num_threads(1)
env_id, steps = sys.argv[1], int(sys.argv[2])
model = mbddpg_setup.make_model(env_id, "ModelBasedDDPG", 0, {}, {})
actor = model.actor
for _ in range(steps // 500):
    model.learn(500, reset_num_timesteps=False)
    buffer = model.replay_buffer
    states = buffer.observations[: buffer.size()]
    states = torch.as_tensor(states.reshape(len(states), -1)[-2000:], dtype=torch.float32)
    with torch.no_grad():
        pre_tanh = actor.mu[:-1](actor.extract_features(states, actor.features_extractor))
    print(
        f"{env_id} {model.num_timesteps:6d} max |u| {pre_tanh.abs().max():6.2f} "
        f"share |u| > 2.5 {(pre_tanh.abs() > 2.5).float().mean():.3f}",
        flush=True,
    )
