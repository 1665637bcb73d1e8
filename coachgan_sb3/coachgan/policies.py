"""The CoachGAN student's policy: a conditional generator G_S(c, z) of normalised poses."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, TypeVar

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import Schedule

from coachgan_envs.checks import check_int, check_ints
from coachgan_sb3.nn import fused_adam_kwargs, mlp

ObsType = TypeVar("ObsType", np.ndarray, torch.Tensor)


def _check_condition_slice(
    condition_slice: Sequence[int] | None, observation_space: spaces.Space, condition_dim: int
) -> tuple[int, int]:
    """``condition_slice`` as ``(start, stop)`` within the flat observation; ``None``: its last
    ``condition_dim`` entries."""
    if not isinstance(observation_space, spaces.Box) or len(observation_space.shape) != 1:
        raise ValueError(f"the student needs a flat Box observation space, got {observation_space}")
    obs_dim = observation_space.shape[0]
    if condition_slice is None:
        return obs_dim - condition_dim, obs_dim
    bounds = [int(v) for v in condition_slice]
    if (
        len(bounds) != 2
        or not 0 <= bounds[0] < bounds[1] <= obs_dim
        or (bounds[1] - bounds[0] != condition_dim)
    ):
        raise ValueError(
            f"condition_slice must be (start, stop) with 0 <= start < stop <= {obs_dim} (the "
            f"observation size) and stop - start = {condition_dim} (the condition size), got "
            f"{tuple(condition_slice)}"
        )
    return bounds[0], bounds[1]


class CoachGANPolicy(BasePolicy):
    """Student generator ``G_S(c, z)``: a task condition and Gaussian noise to a pose action.

    The condition is the observation's entries ``condition_slice = (start, stop)`` (by default
    the last ``len(condition_low)`` entries: Tennis2D's launch condition), scaled to ``[-1, 1]``
    with the env's condition bounds. The output passes through ``tanh``: a pose action in
    ``[-1, 1]`` (the joint limits), as the env's pose control expects.

    Args:
        observation_space: the env's observation space, a flat ``Box``.
        action_space: the env's pose action space, ``Box(-1, 1, (n_joints,))``.
        lr_schedule: learning rate schedule of the generator's optimiser.
        condition_low, condition_high: bounds of the condition (the env's ``condition_space``).
        net_arch: hidden layer widths, each >= 1 (paper: two layers of 128 ReLU units).
        latent_dim: size of the noise ``z``, >= 1 (paper: 16).
        optimizer_class, optimizer_kwargs: the generator's optimiser; Adam is fused
            (:func:`~coachgan_sb3.nn.fused_adam_kwargs`) unless ``optimizer_kwargs`` set
            ``fused``, ``foreach`` or ``differentiable``.
        condition_slice: ``(start, stop)`` of the condition in the observation (the env's
            ``condition_slice``, e.g. PlanarReacher's target), ``stop - start`` equal to
            ``len(condition_low)``; ``None``: the last entries.

    Raises:
        ValueError: for a non-flat observation space, a slice that does not fit it or the
            condition bounds, or a layer width or ``latent_dim`` below 1.
    """

    def __init__(
        self,
        observation_space: spaces.Box,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        condition_low: Sequence[float],
        condition_high: Sequence[float],
        net_arch: Sequence[int] = (128, 128),
        latent_dim: int = 16,
        optimizer_class: type[torch.optim.Optimizer] = torch.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
        condition_slice: Sequence[int] | None = None,
    ) -> None:
        super().__init__(
            observation_space,
            action_space,
            optimizer_class=optimizer_class,
            optimizer_kwargs=optimizer_kwargs,
            squash_output=True,
        )
        low = np.asarray(condition_low, dtype=np.float32)
        high = np.asarray(condition_high, dtype=np.float32)
        self.condition_low, self.condition_high = low.tolist(), high.tolist()
        self.condition_slice = _check_condition_slice(condition_slice, observation_space, low.size)
        self.net_arch = list(check_ints("net_arch", net_arch))
        self.latent_dim = check_int("latent_dim", latent_dim)
        self.register_buffer("condition_mid", torch.as_tensor((low + high) / 2))
        self.register_buffer("condition_half", torch.as_tensor(np.maximum((high - low) / 2, 1e-6)))
        self.generator = mlp(low.size + self.latent_dim, action_space.shape[0], self.net_arch)
        self.optimizer = self.optimizer_class(
            self.parameters(),
            lr=lr_schedule(1),
            **fused_adam_kwargs(self.optimizer_class, self.optimizer_kwargs),
        )

    @property
    def condition_dim(self) -> int:
        return len(self.condition_low)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            condition_low=self.condition_low,
            condition_high=self.condition_high,
            net_arch=self.net_arch,
            latent_dim=self.latent_dim,
            optimizer_class=self.optimizer_class,
            optimizer_kwargs=self.optimizer_kwargs,
            lr_schedule=self._dummy_schedule,
            condition_slice=list(self.condition_slice),
        )
        return data

    def extract_condition(self, observation: ObsType) -> ObsType:
        """The condition entries of observations ``(..., obs_dim)`` (arrays or tensors)."""
        start, stop = self.condition_slice
        return observation[..., start:stop]

    def preactivation(self, condition: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
        """The generator's output before ``tanh`` for conditions ``(B, condition_dim)`` and
        noise ``z``."""
        c = (condition - self.condition_mid) / self.condition_half
        return self.generator(torch.cat([c, z], dim=-1))

    def generate(self, condition: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
        """Pose actions in ``[-1, 1]`` for conditions ``(B, condition_dim)`` and noise ``z``."""
        return torch.tanh(self.preactivation(condition, z))

    def forward(self, obs: torch.Tensor, deterministic: bool = False) -> torch.Tensor:
        return self._predict(obs, deterministic)

    def _predict(self, observation: torch.Tensor, deterministic: bool = False) -> torch.Tensor:
        condition = self.extract_condition(observation).float()
        shape = (condition.shape[0], self.latent_dim)
        # Deterministic: the generator's output at the centre of its noise distribution.
        z = (
            torch.zeros(shape, device=self.device)
            if deterministic
            else torch.randn(shape, device=self.device)
        )
        return self.generate(condition, z)
