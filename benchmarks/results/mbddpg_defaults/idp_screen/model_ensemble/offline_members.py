"""A one-off check (issue 15, RESULTS.md): on InvertedDoublePendulum-v5, does the mean of K
independently fitted G's get the action derivative right where one G does not?

The defaults learn for STEPS env steps (seed SEED); then K fresh G's (the same architecture,
re-initialised) are fitted on the replay buffer for UPDATES Adam steps each (batch 256, lr
1e-3), member k's batches drawn with seed BATCH_SEED * k (0: the same batches for all). On 300
of the buffer's last 2000 states, each G's action Jacobian of the next observation is
compared with the simulator's (central differences from the state), per observation dimension
(correlation), and by the sign of the actor's gradient through V (the share of states where
J_G^T grad V and J_sim^T grad V agree). Run from the repository root as ``PYTHONPATH=. python
benchmarks/results/mbddpg_defaults/idp_screen/model_ensemble/offline_members.py STEPS SEED K
UPDATES BATCH_SEED``; the outputs of ``4000 0 5 4000 1`` and ``4000 0 5 4000 0`` are
``offline_members_batches_apart.log`` and ``offline_members_same_batches.log``.
"""

import copy
import sys
import time

import gymnasium as gym
import numpy as np
import torch
from torch.nn import functional as F

from benchmarks.mbddpg_setup import make_model

ENV = "InvertedDoublePendulum-v5"
torch.set_num_threads(1)
steps, seed, K = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
model = make_model(ENV, "ModelBasedDDPG", seed, {}, {})
t0 = time.time()
model.learn(steps)
print("learn s", time.time() - t0, flush=True)
buf = model.replay_buffer
n = buf.pos
obs_all = torch.as_tensor(buf.observations[:n, 0]).float()
act_all = torch.as_tensor(buf.actions[:n, 0]).float()
next_all = torch.as_tensor(buf.next_observations[:n, 0]).float()
model.normalizer.set_statistics(model._obs_rms, model._delta_rms)
idx = np.arange(max(0, n - 2000), n)
rng = np.random.default_rng(0)
pick = idx[rng.choice(len(idx), 300, replace=False)]
obs = obs_all[pick]
acts = model.actor(obs).detach()
# simulator's d next_obs / da
sim = gym.make(ENV).unwrapped
sim.reset(seed=0)
J_sim = []
for i in range(len(pick)):
    o = obs[i].numpy()
    qpos = np.array([o[0], np.arctan2(o[1], o[3]), np.arctan2(o[2], o[4])])
    ends = []
    for da in (-0.05, 0.05):
        sim.set_state(qpos, o[5:8])
        ends.append(sim.step(np.clip(acts[i].numpy() + da, -1, 1))[0])
    J_sim.append((ends[1] - ends[0]) / 0.1)
J_sim = torch.as_tensor(np.array(J_sim), dtype=torch.float32)


def jac(net_fn):
    a = acts.clone().requires_grad_(True)
    nxt = net_fn(obs, a)
    cols = [
        torch.autograd.grad(nxt[:, d].sum(), a, retain_graph=True)[0][:, 0]
        for d in range(nxt.shape[1])
    ]
    return torch.stack(cols, 1).detach(), nxt.detach()


def gradV(nxt):
    x = nxt.clone().requires_grad_(True)
    (g,) = torch.autograd.grad(model.critic(x).sum(), x)
    return g


J_online, nxt_online = jac(lambda s, a: model.dynamics.predict_next_obs(s, a))
gv = gradV(nxt_online)


def show(name, J):
    corr = [np.corrcoef(J_sim[:, d], J[:, d])[0, 1] for d in range(8) if J_sim[:, d].std() > 1e-6]
    agree = ((gv * J).sum(1) * (gv * J_sim).sum(1) > 0).float().mean().item()
    print(f"{name:14s} corr {np.round(corr, 3)} sign agreement of dV/da {agree:.3f}", flush=True)


show("online G", J_online)


def fresh(k, updates, arch=None):
    g = copy.deepcopy(model.dynamics)
    torch.manual_seed(100 + k)
    for m in g.net.modules():
        if isinstance(m, torch.nn.Linear):
            m.reset_parameters()
    opt = torch.optim.Adam(g.net.parameters(), lr=1e-3)
    gen = torch.Generator().manual_seed(int(sys.argv[5]) * k)
    for _ in range(updates):
        b = torch.randint(n, (256,), generator=gen)
        pred = g.net(g.inputs(obs_all[b], act_all[b]))
        loss = F.mse_loss(pred, model.normalizer.delta(next_all[b] - obs_all[b]))
        opt.zero_grad()
        loss.backward()
        opt.step()
    return g


Js = []
for k in range(K):
    g = fresh(k, int(sys.argv[4]))
    J, _ = jac(lambda s, a, g=g: g.predict_next_obs(s, a))
    Js.append(J)
    show(f"fresh {k}", J)
    show(f"mean of {k + 1}", torch.stack(Js).mean(0))
