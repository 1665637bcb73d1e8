"""Seconds of PPO's collecting and updating in 40960 steps of the expert's recipe (no
validation): SB3's two phases, timed by wrapping them."""

import time

import torch
from stable_baselines3 import PPO
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm

from coachgan_sb3.coachgan.tennis.expert import train_expert

torch.set_num_threads(1)
seconds = {"collect": 0.0, "train": 0.0}


def timed_phase(name, method):
    def wrapper(self, *args, **kwargs):
        start = time.perf_counter()
        result = method(self, *args, **kwargs)
        seconds[name] += time.perf_counter() - start
        return result

    return wrapper


OnPolicyAlgorithm.collect_rollouts = timed_phase("collect", OnPolicyAlgorithm.collect_rollouts)
PPO.train = timed_phase("train", PPO.train)
start = time.perf_counter()
train_expert(40960, seed=0, n_joints=4, validation_launches=0)
print(seconds, time.perf_counter() - start)
