"""Where ModelBasedDDPG goes wrong on an env: every ``--every`` env steps, play
``--episodes`` deterministic episodes and print, on the states the actor visits,

- the mean return,
- the mean |action| and the fraction of saturated actions,
- G's one-step error relative to the true change of state (mean over the dimensions that
  change),
- the reward model's squared error against the env's rewards (and their variance),
- the critic V(s) against the discounted Monte-Carlo return from s.

A critic far above the Monte-Carlo return on these states means the actor found states where
V extrapolates high. Same settings as ``mbddpg_vs_ddpg`` (:mod:`benchmarks.mbddpg_setup`; on the
reachers, with the critic's policy correction; turn it off to see V drift)::

    python -m benchmarks.mbddpg_diagnostics --env Reacher-v5 --steps 8000
    python -m benchmarks.mbddpg_diagnostics --env Reacher-v5 \
        --mbddpg-kwargs '{"policy_correction": false}'
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback

from benchmarks.harness import add_kwargs_option, add_seed, study_parser
from benchmarks.mbddpg_setup import ENVS, make_model


class Diagnostics(BaseCallback):
    def __init__(self, env: gym.Env, every: int, episodes: int, seed: int) -> None:
        super().__init__()
        self.env, self.every, self.episodes, self.seed = env, every, episodes, seed

    def _on_step(self) -> bool:
        if self.num_timesteps % self.every == 0:
            print(self.diagnose(), flush=True)
        return True

    def diagnose(self) -> str:
        model = self.model
        obs, actions, next_obs, rewards, returns, mc = [], [], [], [], [], []
        for episode in range(self.episodes):
            o, _ = self.env.reset(seed=self.seed + self.num_timesteps + episode)
            episode_rewards, done = [], False
            while not done:
                a, _ = model.predict(o, deterministic=True)
                n, r, terminated, truncated, _ = self.env.step(a)
                obs.append(o)
                actions.append(a)
                next_obs.append(n)
                episode_rewards.append(r)
                o, done = n, terminated or truncated
            g, discounted = 0.0, []
            for r in reversed(episode_rewards):
                g = r + model.gamma * g
                discounted.append(g)
            mc.extend(reversed(discounted))
            rewards.extend(episode_rewards)
            returns.append(sum(episode_rewards))

        def tensor(x: list) -> th.Tensor:
            return th.as_tensor(np.array(x), dtype=th.float32)

        s, a, s2, r = tensor(obs), tensor(actions), tensor(next_obs), tensor(rewards)
        with th.no_grad():
            true_delta = s2 - s
            moving = true_delta.abs().amax(0) > 0
            error = ((model.dynamics.predict_next_obs(s, a) - s2) ** 2).mean(0)
            relative = (error[moving] / (true_delta[:, moving] ** 2).mean(0)).mean()
            predicted_rewards = model.reward_model(model.dynamics.inputs(s, a)).squeeze(-1)
            reward_error = ((predicted_rewards - r) ** 2).mean()
            value = model.critic(s).mean()
        return (
            f"step {self.num_timesteps}: return {np.mean(returns):.2f}, "
            f"|a| {a.abs().mean():.2f} (saturated {(a.abs() > 0.99).float().mean():.2f}), "
            f"G relative error {relative:.3f}, reward error {reward_error:.4f} "
            f"(variance {r.var():.4f}), V {value:.2f} vs Monte-Carlo {np.mean(mc):.2f}"
        )


def main() -> None:
    parser = study_parser(__doc__)
    parser.add_argument("--env", default="Reacher-v5", choices=list(ENVS))
    parser.add_argument("--steps", type=int, default=8000)
    parser.add_argument("--every", type=int, default=1000)
    parser.add_argument("--episodes", type=int, default=5)
    add_seed(parser)
    add_kwargs_option(parser, "--mbddpg-kwargs", help="JSON overriding ModelBasedDDPG's settings")
    args = parser.parse_args()

    th.set_num_threads(1)
    model = make_model(args.env, "ModelBasedDDPG", args.seed, {}, args.mbddpg_kwargs)
    config = ENVS[args.env]
    eval_env = gym.make(config.gym_id or args.env, **config.make_kwargs)
    model.learn(args.steps, callback=Diagnostics(eval_env, args.every, args.episodes, 10_000))


if __name__ == "__main__":
    main()
