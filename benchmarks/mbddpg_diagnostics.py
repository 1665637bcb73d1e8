"""Where ModelBasedDDPG goes wrong on an env: every ``--every`` env steps, play
``--episodes`` deterministic episodes and print, on the states the actor visits,

- the mean return,
- the mean |action| (in the env's units) and the fraction of saturated actions (within 1% of
  the action space's bound),
- G's one-step error relative to the true change of state (mean over the dimensions that
  change),
- the reward model's squared error against the env's rewards (and their variance),
- the critic V(s) against the discounted Monte-Carlo return from s,
- on MuJoCo envs, whether the model knows what the action does: on up to ``--gradient-states``
  visited states, the cosine between the actor's gradient through the model,
  d V(G(s, a)) / da, and the same gradient with the simulator's action Jacobian of the next
  state in place of G's, J^T grad V(s') (J by central differences of ``--fd-step`` per action
  dimension, each from the saved simulator state). 1 is the simulator's direction; 0 none.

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
from coachgan_sb3.mbddpg import ModelBasedDDPG


def action_gradient_cosines(
    model: ModelBasedDDPG,
    env: gym.Env,
    states: list[tuple[np.ndarray, np.ndarray, np.ndarray]],
    fd_step: float,
) -> np.ndarray:
    """Per visited state ``(obs, qpos, qvel)`` of a MuJoCo ``env``, the cosine between
    d V(G(s, a)) / da and J^T grad V(s') at a = pi(s), s' = G(s, a), J the simulator's
    Jacobian of the next observation in the action (central differences of ``fd_step``)."""
    sim = env.unwrapped
    low, high = env.action_space.low, env.action_space.high
    cosines = []
    for o, qpos, qvel in states:
        s = th.as_tensor(o[None], dtype=th.float32)
        a = model.actor(s).detach().requires_grad_(True)
        next_obs = model.dynamics.predict_next_obs(s, a)
        leaf = next_obs.detach().requires_grad_(True)
        (grad_v,) = th.autograd.grad(model.critic(leaf).sum(), leaf)
        (through_model,) = th.autograd.grad((next_obs * grad_v).sum(), a)
        # The actor's actions are in [-1, 1]; the env's are SB3's rescaling of them
        action = model.policy.unscale_action(a.detach().numpy()[0])
        jacobian = []
        for k in range(action.shape[0]):
            ends = []
            for sign in (-1.0, 1.0):
                sim.set_state(qpos, qvel)
                step = np.zeros_like(action)
                step[k] = sign * fd_step * 0.5 * (high[k] - low[k])
                ends.append(sim.step(action + step)[0])
            jacobian.append((ends[1] - ends[0]) / (2 * fd_step))
        through_sim = th.as_tensor(np.array(jacobian), dtype=th.float32) @ grad_v[0]
        cosines.append(th.nn.functional.cosine_similarity(through_model[0], through_sim, dim=0))
    return th.stack(cosines).numpy()


class Diagnostics(BaseCallback):
    def __init__(
        self,
        env: gym.Env,
        every: int,
        episodes: int,
        seed: int,
        gradient_states: int = 0,
        fd_step: float = 0.01,
    ) -> None:
        super().__init__()
        self.env, self.every, self.episodes, self.seed = env, every, episodes, seed
        self.fd_step = fd_step
        # The action-gradient check needs the simulator's state: MuJoCo envs only
        mujoco = hasattr(env.unwrapped, "set_state")
        self.gradient_states = gradient_states if mujoco else 0

    def _on_step(self) -> bool:
        if self.num_timesteps % self.every == 0:
            print(self.diagnose(), flush=True)
        return True

    def diagnose(self) -> str:
        model = self.model
        obs, actions, next_obs, rewards, returns, mc, sim_states = [], [], [], [], [], [], []
        for episode in range(self.episodes):
            o, _ = self.env.reset(seed=self.seed + self.num_timesteps + episode)
            episode_rewards, done = [], False
            while not done:
                if self.gradient_states:
                    data = self.env.unwrapped.data
                    sim_states.append((o, data.qpos.copy(), data.qvel.copy()))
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
        bound = th.as_tensor(self.env.action_space.high, dtype=th.float32)
        saturated = (a.abs() > 0.99 * bound).float().mean()
        gradient = ""
        if sim_states:
            rng = np.random.default_rng(self.num_timesteps)
            picked = rng.choice(len(sim_states), min(self.gradient_states, len(sim_states)), False)
            cos = action_gradient_cosines(
                model, self.env, [sim_states[i] for i in picked], self.fd_step
            )
            gradient = (
                f", action gradient's cosine with the simulator's {cos.mean():.2f} "
                f"(positive on {(cos > 0).mean():.2f} of {len(cos)} states)"
            )
        return (
            f"step {self.num_timesteps}: return {np.mean(returns):.2f}, "
            f"|a| {a.abs().mean():.2f} (saturated {saturated:.2f}), "
            f"G relative error {relative:.3f}, reward error {reward_error:.4f} "
            f"(variance {r.var():.4f}), V {value:.2f} vs Monte-Carlo {np.mean(mc):.2f}{gradient}"
        )


def main() -> None:
    parser = study_parser(__doc__)
    parser.add_argument("--env", default="Reacher-v5", choices=list(ENVS))
    parser.add_argument("--steps", type=int, default=8000)
    parser.add_argument("--every", type=int, default=1000)
    parser.add_argument("--episodes", type=int, default=5)
    parser.add_argument(
        "--gradient-states", type=int, default=200, help="0: no action-gradient check"
    )
    parser.add_argument("--fd-step", type=float, default=0.01, help="of the action's half-range")
    add_seed(parser)
    add_kwargs_option(parser, "--mbddpg-kwargs", help="JSON overriding ModelBasedDDPG's settings")
    args = parser.parse_args()

    th.set_num_threads(1)
    model = make_model(args.env, "ModelBasedDDPG", args.seed, {}, args.mbddpg_kwargs)
    config = ENVS[args.env]
    eval_env = gym.make(config.gym_id or args.env, **config.make_kwargs)
    diagnostics = Diagnostics(
        eval_env, args.every, args.episodes, 10_000, args.gradient_states, args.fd_step
    )
    model.learn(args.steps, callback=diagnostics)


if __name__ == "__main__":
    main()
