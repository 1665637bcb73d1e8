"""Torch building blocks written once for both algorithms: MLPs, standardisation, the WGAN-GP
gradient penalty and critic step, and gradient freezing."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.torch_layers import create_mlp
from torch import nn


def mlp(in_dim: int, out_dim: int, hidden: Sequence[int]) -> nn.Sequential:
    """A ReLU multilayer perceptron with a linear output layer (SB3's ``create_mlp``)."""
    return nn.Sequential(*create_mlp(in_dim, out_dim, list(hidden)))


class Standardizer(nn.Module):
    """Per-feature ``(x - mean) / std``, with statistics fitted once on data (saved as buffers)."""

    def __init__(self, dim: int) -> None:
        super().__init__()
        self.register_buffer("mean", torch.zeros(dim))
        self.register_buffer("std", torch.ones(dim))

    def fit(self, data: torch.Tensor) -> None:
        self.mean.copy_(data.mean(dim=0))
        self.std.copy_(data.std(dim=0).clamp_min(1e-6))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self.mean) / self.std

    def inverse(self, x: torch.Tensor) -> torch.Tensor:
        return x * self.std + self.mean


def as_float_tensor(array: Any, device: torch.device | str = "cpu") -> torch.Tensor:
    """A float32 tensor copy of an array-like (datasets hand out read-only arrays)."""
    return torch.tensor(np.asarray(array, dtype=np.float32), device=device)


def fit_regression(
    net: nn.Module,
    inputs: torch.Tensor,
    targets: torch.Tensor,
    n_steps: int,
    batch_size: int,
    learning_rate: float,
    generator: torch.Generator,
) -> None:
    """Fit ``net(inputs) ~ targets`` by mean squared error: ``n_steps`` Adam steps on
    minibatches drawn with ``generator``, the learning rate annealed to 0 on a cosine."""
    optimizer = torch.optim.Adam(net.parameters(), lr=learning_rate)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, n_steps)
    for _ in range(n_steps):
        idx = torch.randint(inputs.shape[0], (batch_size,), generator=generator)
        loss = ((net(inputs[idx]) - targets[idx]) ** 2).mean()
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        schedule.step()


def wgan_critic_step(
    critic: nn.Module,
    optimizer: torch.optim.Optimizer,
    real: torch.Tensor,
    fake: torch.Tensor,
    penalty_weight: float,
    condition: torch.Tensor | None = None,
    eps: torch.Tensor | None = None,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """One WGAN-GP update of ``critic`` (Gulrajani et al. 2017): minimise
    ``critic(fake) - critic(real) + penalty_weight * (||grad critic(x_hat)|| - 1)^2`` at
    ``x_hat = eps * real + (1 - eps) * fake``.

    Args:
        critic: the critic; it reads ``cat([condition, x])`` when a condition is given.
        optimizer: the critic's optimizer.
        real, fake: ``(B, d)`` samples.
        penalty_weight: the gradient penalty's weight (lambda).
        condition: ``(B, c)`` conditions of a conditional critic; the penalty then takes the
            gradient with respect to the samples only (a condition is the same for both).
        eps: ``(B, 1)`` interpolation weights; drawn uniformly if ``None``.

    Returns:
        The loss, the Wasserstein estimate ``mean critic(real) - mean critic(fake)`` and the
        penalty, detached.
    """
    b = real.shape[0]
    if eps is None:
        eps = torch.rand(b, 1, device=real.device)
    x_hat = (eps * real + (1 - eps) * fake).requires_grad_(True)
    # Real, fake and interpolated rows in one forward pass: the nets are small, so the number
    # of calls, not their size, sets the time.
    samples = torch.cat([real, fake, x_hat])
    inputs = samples if condition is None else torch.cat([condition.repeat(3, 1), samples], -1)
    out = critic(inputs)
    d_real, d_fake = out[:b].mean(), out[b : 2 * b].mean()
    (grad,) = torch.autograd.grad(out[2 * b :].sum(), x_hat, create_graph=True)
    penalty = ((grad.norm(dim=-1) - 1.0) ** 2).mean()
    loss = d_fake - d_real + penalty_weight * penalty
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    optimizer.step()
    return loss.detach(), (d_real - d_fake).detach(), penalty.detach()


@contextmanager
def frozen(*modules: nn.Module | None) -> Iterator[None]:
    """Let gradients flow through ``modules`` without computing (or storing) their own."""
    params = [p for m in modules if m is not None for p in m.parameters() if p.requires_grad]
    for p in params:
        p.requires_grad_(False)
    try:
        yield
    finally:
        for p in params:
            p.requires_grad_(True)
