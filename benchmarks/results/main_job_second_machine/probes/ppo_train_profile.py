"""torch's profile of one ``PPO.train`` call (80 minibatch steps) of the expert's recipe."""

import torch
from torch.profiler import profile

from coachgan_sb3.coachgan.tennis.expert import train_expert

torch.set_num_threads(1)
model = train_expert(4096, seed=0, n_joints=4, validation_launches=0)
model.learn(2048, reset_num_timesteps=False)
with profile() as profiler:
    model.train()
print(profiler.key_averages().table(sort_by="self_cpu_time_total", row_limit=30))
