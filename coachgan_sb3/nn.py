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


def gradient_penalty(critic: nn.Module, real: torch.Tensor, fake: torch.Tensor) -> torch.Tensor:
    """WGAN-GP penalty: (||grad critic(x)|| - 1)^2 at random points between real and fake."""
    alpha = torch.rand(real.shape[0], 1, device=real.device)
    mixed = (alpha * real + (1 - alpha) * fake).requires_grad_(True)
    (grads,) = torch.autograd.grad(critic(mixed).sum(), mixed, create_graph=True)
    return ((grads.norm(2, dim=1) - 1) ** 2).mean()


def wgan_critic_step(
    critic: nn.Module,
    optimizer: torch.optim.Optimizer,
    real: torch.Tensor,
    fake: torch.Tensor,
    penalty_weight: float,
) -> tuple[torch.Tensor, torch.Tensor]:
    """One WGAN-GP update of ``critic``: ascend critic(real) - critic(fake), the Wasserstein
    estimate, less ``penalty_weight`` times :func:`gradient_penalty`.

    Returns:
        The loss and the Wasserstein estimate, detached.
    """
    wasserstein = critic(real).mean() - critic(fake).mean()
    loss = -wasserstein + penalty_weight * gradient_penalty(critic, real, fake)
    optimizer.zero_grad()
    loss.backward()
    optimizer.step()
    return loss.detach(), wasserstein.detach()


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
