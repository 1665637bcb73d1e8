"""The shared torch blocks: the WGAN-GP critic step's closed-form gradient penalty."""

import copy

import pytest
import torch
from torch import nn

from coachgan_sb3.nn import mlp, relu_mlp_input_gradient, relu_mlp_layers, wgan_critic_step


class Wrapped(nn.Module):
    """The same MLP behind a module that is not an ``nn.Sequential``: autograd's penalty."""

    def __init__(self, net: nn.Sequential) -> None:
        super().__init__()
        self.net = net

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)


def test_only_one_output_relu_mlps_get_the_closed_form():
    assert len(relu_mlp_layers(mlp(4, 1, [8, 8]))) == 3
    assert relu_mlp_layers(mlp(4, 2, [8])) is None  # two outputs
    assert relu_mlp_layers(nn.Sequential(nn.Linear(4, 8), nn.Tanh(), nn.Linear(8, 1))) is None
    assert relu_mlp_layers(Wrapped(mlp(4, 1, [8]))) is None
    assert relu_mlp_layers(nn.Sequential(nn.Linear(4, 8), nn.ReLU())) is None  # ends in ReLU

    class Doubled(nn.Sequential):
        def forward(self, x: torch.Tensor) -> torch.Tensor:
            return 2 * super().forward(x)

    assert relu_mlp_layers(Doubled(*mlp(4, 1, [8]))) is None


def test_closed_form_input_gradient_matches_autograd_with_its_weight_gradients():
    torch.manual_seed(0)
    net = mlp(5, 1, [16, 16])
    x = torch.randn(64, 5, requires_grad=True)
    (expected,) = torch.autograd.grad(net(x).sum(), x, create_graph=True)
    penalty = ((expected.norm(dim=-1) - 1) ** 2).mean()
    params = list(net.parameters())
    expected_weights = torch.autograd.grad(penalty, params, allow_unused=True)

    closed = relu_mlp_input_gradient(relu_mlp_layers(net), x.detach())
    torch.testing.assert_close(closed, expected)
    penalty = ((closed.norm(dim=-1) - 1) ** 2).mean()
    weights = torch.autograd.grad(penalty, params, allow_unused=True)
    # The biases move the gradient only through the ReLUs' pattern: zero (or no) gradient
    for got, want, p in zip(weights, expected_weights, params, strict=True):
        zero = torch.zeros_like(p)
        torch.testing.assert_close(zero if got is None else got, zero if want is None else want)
    assert weights[0].abs().max() > 0


@pytest.mark.parametrize("conditional", [False, True])
def test_critic_step_in_closed_form_updates_as_autograds_does(conditional):
    torch.manual_seed(1)
    net = mlp(7 if conditional else 2, 1, [32, 32])
    twin = Wrapped(copy.deepcopy(net))
    # SGD: Adam divides by the root of each gradient's running square, so a gradient near 0
    # would turn rounding into steps of up to its learning rate (one weight in 1024 moved by
    # 1.7e-5 more one way than the other on an AVX2 CPU)
    optimizers = [torch.optim.SGD(m.parameters(), lr=0.1) for m in (net, twin)]
    start = copy.deepcopy(net)
    for _ in range(5):
        real, fake, eps = torch.randn(128, 2), torch.randn(128, 2) + 1.0, torch.rand(128, 1)
        condition = torch.randn(128, 5) if conditional else None
        results = [
            wgan_critic_step(m, opt, real, fake, 10.0, condition, eps)
            for m, opt in zip((net, twin), optimizers, strict=True)
        ]
        for got, want in zip(*results, strict=True):
            torch.testing.assert_close(got, want, rtol=1e-4, atol=1e-5)
        assert results[0][2] > 0  # a penalty that could be wrong
    for p, q in zip(net.parameters(), twin.parameters(), strict=True):
        torch.testing.assert_close(p, q, rtol=1e-4, atol=1e-5)
    pairs = zip(net.parameters(), start.parameters(), strict=True)
    moved = [(p - p0).abs().max() for p, p0 in pairs]
    assert max(moved) > 1e-2  # far more than the tolerance: the steps were compared
