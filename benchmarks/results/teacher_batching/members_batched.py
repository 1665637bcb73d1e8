"""A one-off check (issue 14, item 2; RESULTS.md): does training a teacher ensemble's three
critics as one batched network (weights stacked, ``baddbmm``) save time over three networks?
One WGAN-GP critic step of the main job's teacher shape (batch 256, condition 5, bat position
2, hidden 128 x 128) for each of 3 members, both ways, one torch thread, side by side in one
process, twice in turn. Run from the repository root: ``PYTHONPATH=. python
benchmarks/results/teacher_batching/members_batched.py``; its output is ``members_batched.log``.
"""

import time

import torch
from torch import nn

from coachgan_sb3.nn import mlp, wgan_critic_step

BATCH, CONDITION, SAMPLE, HIDDEN, MEMBERS = 256, 5, 2, 128, 3


def separate():
    critics = [mlp(CONDITION + SAMPLE, 1, (HIDDEN, HIDDEN)) for _ in range(MEMBERS)]
    optimizers = [torch.optim.Adam(c.parameters(), lr=3e-4, betas=(0.5, 0.9)) for c in critics]

    def step():
        for critic, optimizer in zip(critics, optimizers, strict=True):
            condition = torch.randn(BATCH, CONDITION)
            real, fake = torch.randn(BATCH, SAMPLE), torch.randn(BATCH, SAMPLE)
            wgan_critic_step(critic, optimizer, real, fake, 10.0, condition)

    return step


class StackedLinear(nn.Module):
    def __init__(self, members: int, fan_in: int, fan_out: int) -> None:
        super().__init__()
        self.weight = nn.Parameter(torch.randn(members, fan_in, fan_out) / fan_in**0.5)
        self.bias = nn.Parameter(torch.zeros(members, 1, fan_out))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.baddbmm(self.bias, x, self.weight)


def batched():
    net = nn.Sequential(
        StackedLinear(MEMBERS, CONDITION + SAMPLE, HIDDEN),
        nn.ReLU(),
        StackedLinear(MEMBERS, HIDDEN, HIDDEN),
        nn.ReLU(),
        StackedLinear(MEMBERS, HIDDEN, 1),
    )
    optimizer = torch.optim.Adam(net.parameters(), lr=3e-4, betas=(0.5, 0.9))

    def step():
        condition = torch.randn(MEMBERS, BATCH, CONDITION)
        real, fake = torch.randn(MEMBERS, BATCH, SAMPLE), torch.randn(MEMBERS, BATCH, SAMPLE)
        eps = torch.rand(MEMBERS, BATCH, 1)
        x_hat = (eps * real + (1 - eps) * fake).requires_grad_(True)
        samples = torch.cat([real, fake, x_hat], 1)
        out = net(torch.cat([condition.repeat(1, 3, 1), samples], -1))
        d_real, d_fake = out[:, :BATCH].mean(1), out[:, BATCH : 2 * BATCH].mean(1)
        (grad,) = torch.autograd.grad(out[:, 2 * BATCH :].sum(), x_hat, create_graph=True)
        penalty = ((grad.norm(dim=-1) - 1) ** 2).mean(1)
        loss = (d_fake - d_real + 10 * penalty).sum()
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()

    return step


if __name__ == "__main__":
    torch.set_num_threads(1)
    for name, step in (("three networks", separate()), ("one batched network", batched())) * 2:
        for _ in range(20):
            step()
        start = time.perf_counter()
        for _ in range(300):
            step()
        ms = (time.perf_counter() - start) / 300 * 1e3
        print(f"{name}: {ms:.2f} ms per critic step of the {MEMBERS} members")
