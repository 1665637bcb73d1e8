"""A one-off check (issue 15, item 5; RESULTS.md): ModelBasedDDPG on Reacher-v5 from the study's
demonstrations alone, every 2000 env steps the two terms of the env's own return (distance and
torques, from ``info``), the mean |action| and the final distance, over 5 deterministic
episodes.

Run from the repository root as ``PYTHONPATH=. python
benchmarks/results/mbddpg_demonstrations/reacher_reward_split.py DEMOS STEPS FORM`` with the
study's ``demonstrations/Reacher-v5.npz``, e.g. 10000 steps and ``difference`` or ``state``
(``demo_reward_form``); the logs beside it are its output (seed 0).
"""

import sys

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback

from benchmarks.mbddpg_setup import make_model


class RewardSplit(BaseCallback):
    def _on_step(self) -> bool:
        if self.num_timesteps % 2000:
            return True
        env = gym.make("Reacher-v5")
        dist = ctrl = 0.0
        actions, final = [], []
        for episode in range(5):
            obs, _ = env.reset(seed=10_000 + episode)
            done = False
            while not done:
                action, _ = self.model.predict(obs, deterministic=True)
                actions.append(np.abs(action).mean())
                obs, _, terminated, truncated, info = env.step(action)
                dist += info["reward_dist"] / 5
                ctrl += info["reward_ctrl"] / 5
                done = terminated or truncated
            final.append(np.linalg.norm(obs[8:10]))
        print(
            f"{self.num_timesteps}: reward_dist {dist:.2f} reward_ctrl {ctrl:.2f} "
            f"|a| {np.mean(actions):.3f} final distance {np.mean(final):.3f}",
            flush=True,
        )
        return True


def main(demonstrations: str, steps: int, form: str) -> None:
    torch.set_num_threads(1)
    demos = np.load(demonstrations)
    print(f"expert: |a| {np.abs(demos['actions']).mean():.3f}")
    own = {"demonstrations": demonstrations, "demo_reward": "replace", "demo_reward_form": form}
    model = make_model("Reacher-v5", "ModelBasedDDPG", 0, {}, own)
    model.learn(steps, callback=RewardSplit())


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), sys.argv[3])
