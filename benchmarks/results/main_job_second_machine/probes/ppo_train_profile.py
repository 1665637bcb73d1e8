import time, torch
torch.set_num_threads(1)
from coachgan_sb3.coachgan.tennis.expert import train_expert
from stable_baselines3 import PPO
import stable_baselines3.common.on_policy_algorithm as opa
from torch.profiler import profile
m=train_expert(4096, seed=0, n_joints=4, validation_launches=0)
m.learn(2048, reset_num_timesteps=False)
with profile() as p:
    m.train()
print(p.key_averages().table(sort_by="self_cpu_time_total", row_limit=30))
