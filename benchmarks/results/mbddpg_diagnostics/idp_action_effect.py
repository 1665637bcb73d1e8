"""A one-off check (issue 15, RESULTS.md): on InvertedDoublePendulum-v5, where the actor's
gradient comes from (r, V through G, p_T), and G's action Jacobian against the simulator's
central differences on the replay buffer's last 2000 states.

Run from the repository root as ``PYTHONPATH=. python
benchmarks/results/mbddpg_diagnostics/idp_action_effect.py 4000 0`` (env steps, seed); its
output is ``idp_action_effect_seed0_4000.log``.
"""

import sys

import gymnasium as gym
import numpy as np
import torch

from benchmarks.mbddpg_setup import make_model

ENV = "InvertedDoublePendulum-v5"


def main(steps: int, seed: int) -> None:
    torch.set_num_threads(1)
    model = make_model(ENV, "ModelBasedDDPG", seed, {}, {})
    model.learn(steps)
    print("spread of the state changes", model.normalizer.delta.std.numpy().round(3))
    buffer = model.replay_buffer
    idx = np.arange(max(0, buffer.pos - 2000), buffer.pos)
    obs = torch.as_tensor(buffer.observations[idx, 0], dtype=torch.float32)
    actions = model.actor(obs).detach().requires_grad_(True)

    next_obs, rewards, continues = model._model_step(obs, actions)
    values = model.critic(next_obs)
    parts = {
        "r": rewards,
        "gamma*c*V": model.gamma * continues * values,
        "via c (V fixed)": model.gamma * continues * values.detach(),
        "via V (c fixed)": model.gamma * continues.detach() * values,
    }
    for name, part in parts.items():
        (grad,) = torch.autograd.grad(part.sum(), actions, retain_graph=True)
        print(f"{name:18s} |dJ/da| median {grad.abs().median():.4g} mean {grad.abs().mean():.4g}")
    print("V mean", values.mean().item(), "p_T mean", (1 - continues).mean().item())

    sim = gym.make(ENV).unwrapped
    sim.reset(seed=0)
    simulated, modelled = [], []
    for i in np.random.default_rng(0).choice(len(idx), 200, replace=False):
        o = buffer.observations[idx[i], 0]
        # The observation holds x, sin and cos of both angles, and the velocities
        qpos = np.array([o[0], np.arctan2(o[1], o[3]), np.arctan2(o[2], o[4])])
        ends = []
        for da in (-0.05, 0.05):
            sim.set_state(qpos, o[5:8])
            ends.append(sim.step(np.clip(actions[i].detach().numpy() + da, -1, 1))[0])
        simulated.append((ends[1] - ends[0]) / 0.1)
        a = actions[i : i + 1].detach()
        s = obs[i : i + 1]
        jacobian = torch.autograd.functional.jacobian(
            lambda x, s=s: model.dynamics.predict_next_obs(s, x)[0], a
        )
        modelled.append(jacobian[:, 0, 0].numpy())
    simulated, modelled = np.array(simulated), np.array(modelled)
    for d in range(simulated.shape[1]):
        spread = simulated[:, d].std()
        corr = np.corrcoef(simulated[:, d], modelled[:, d])[0, 1] if spread > 1e-9 else np.nan
        print(
            f"dim {d}: |simulator| {np.abs(simulated[:, d]).mean():.4g} "
            f"|G| {np.abs(modelled[:, d]).mean():.4g} corr {corr:.3f}"
        )


if __name__ == "__main__":
    main(int(sys.argv[1]), int(sys.argv[2]))
