"""Torch building blocks written once for both algorithms: MLPs, standardisation, fused Adam's
arguments, the WGAN-GP gradient penalty (in closed form for ReLU MLPs) and critic step, the
tanh saturation penalty, and gradient freezing."""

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


#: Where the saturation penalty starts: ``tanh(2.5) = 0.987``, an output within 1.3% of its
#: half range from a bound.
SATURATION_BOUND = 2.5


def saturation_penalty(pre_tanh: torch.Tensor) -> torch.Tensor:
    """The squared excess of pre-``tanh`` outputs (batch, dim) over ``SATURATION_BOUND``, summed
    over the outputs and averaged over the batch. Past the bound ``tanh``'s gradient is under
    2.6% of its slope at 0, so a network pushed there by its loss gets almost no gradient back;
    the penalty's gradient does. Exactly 0, with a zero gradient, inside the bound."""
    excess = torch.relu(pre_tanh.abs() - SATURATION_BOUND)
    return (excess**2).sum(dim=-1).mean()


def as_float_tensor(array: Any, device: torch.device | str = "cpu") -> torch.Tensor:
    """A float32 tensor copy of an array-like (datasets hand out read-only arrays)."""
    return torch.tensor(np.asarray(array, dtype=np.float32), device=device)


#: Keyword arguments of Adam that choose its implementation: given one, the caller's choice holds.
_ADAM_IMPLEMENTATION_KWARGS = frozenset({"fused", "foreach", "differentiable"})


def fused_adam_kwargs(
    optimizer_class: type[torch.optim.Optimizer], optimizer_kwargs: dict[str, Any]
) -> dict[str, Any]:
    """``optimizer_kwargs``, plus ``fused=True`` for Adam unless they choose its implementation.

    Fused Adam updates each tensor in one pass, where the default makes about ten (on one CPU
    thread it halves the step of a [400, 300] network); its results differ from the default's
    in the last bits of float32 only.
    """
    if optimizer_class is torch.optim.Adam and not _ADAM_IMPLEMENTATION_KWARGS & set(
        optimizer_kwargs
    ):
        return {**optimizer_kwargs, "fused": True}
    return optimizer_kwargs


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


def relu_mlp_layers(module: nn.Module) -> list[nn.Linear] | None:
    """The linear layers of ``module`` if it is a ReLU MLP of one output (an ``nn.Sequential``
    alternating ``nn.Linear`` and ``nn.ReLU``, a linear layer last, as :func:`mlp` builds);
    ``None`` otherwise."""
    # Exactly nn.Sequential: a subclass may compute something else in its forward
    if type(module) is not nn.Sequential or len(module) % 2 == 0:
        return None
    linears, activations = list(module)[::2], list(module)[1::2]
    if not (
        all(type(m) is nn.Linear for m in linears)
        and all(type(m) is nn.ReLU for m in activations)
        and linears[-1].out_features == 1
    ):
        return None
    return linears


def relu_mlp_input_gradient(linears: Sequence[nn.Linear], x: torch.Tensor) -> torch.Tensor:
    """``d mlp(x) / dx`` row by row, ``(B, in_dim)``, for the ReLU MLP of ``linears``
    (:func:`relu_mlp_layers`), differentiable in the weights.

    The ReLUs' on/off pattern at ``x`` is locally constant, so the gradient is the product of
    the weights masked by it: one forward pass without a graph for the pattern, then a few
    matrix products, where autograd would keep the forward pass's graph and differentiate its
    backward pass (twice the work, ``wgan_critic_step``'s penalty being most of a critic step).
    """
    masks = []
    with torch.no_grad():
        h = x
        for linear in linears[:-1]:
            z = linear(h)
            masks.append(z > 0)
            h = torch.relu(z)
    grad = linears[-1].weight.expand(x.shape[0], -1)
    for linear, mask in zip(reversed(linears[:-1]), reversed(masks), strict=True):
        grad = (grad * mask) @ linear.weight
    return grad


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

    A ReLU MLP critic (:func:`relu_mlp_layers`) gets the penalty's gradient in closed form
    (:func:`relu_mlp_input_gradient`), any other through autograd's double backward; the two
    agree to float32 rounding.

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
    b, d = real.shape
    if eps is None:
        eps = torch.rand(b, 1, device=real.device)
    x_hat = eps * real + (1 - eps) * fake

    def with_condition(samples: torch.Tensor) -> torch.Tensor:
        if condition is None:
            return samples
        return torch.cat([condition.repeat(samples.shape[0] // b, 1), samples], -1)

    linears = relu_mlp_layers(critic)
    if linears is None:
        x_hat.requires_grad_(True)
        # Real, fake and interpolated rows in one forward pass: the nets are small, so the
        # number of calls, not their size, sets the time.
        out = critic(with_condition(torch.cat([real, fake, x_hat])))
        (grad,) = torch.autograd.grad(out[2 * b :].sum(), x_hat, create_graph=True)
    else:
        out = critic(with_condition(torch.cat([real, fake])))
        grad = relu_mlp_input_gradient(linears, with_condition(x_hat))[:, -d:]
    d_real, d_fake = out[:b].mean(), out[b : 2 * b].mean()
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
