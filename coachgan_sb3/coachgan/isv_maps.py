"""Differentiable ISV maps R_ISV: from a student's joint angles to what the teacher judges.

The three configurations of the CoachGAN paper, section 4.2:

1. :class:`AnalyticFK` (actual kinematics): the tool centre (Tennis2D's bat position) or
   another point of the arm (a reacher's fingertip: the tool tip) from the arm's own forward
   kinematics, no trainable parameters; :class:`AnalyticFK3D` is the same for the 3D arms of
   :class:`~coachgan_envs.arm3d.Arm3DSpec`.
2. :class:`LearnedFK` (approximated kinematics): an MLP fitted to the arm's forward kinematics on
   random poses, without any task interaction.
3. ball rebound speed: a task model of ``(condition, point)`` behind a kinematics map
   (:class:`ISVChain`); Tennis2D's is
   :class:`~coachgan_sb3.coachgan.tennis.isv_maps.ReboundPredictor`.

Every map is called as ``isv_map(condition, joint_angles)`` on batches of torch tensors and
can be saved by :mod:`coachgan_sb3.serialization` (``get_config``/``from_config``).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from torch import nn

from coachgan_envs.arm import ArmSpec
from coachgan_envs.arm3d import Arm3DSpec, quat_to_matrix
from coachgan_sb3.nn import Standardizer, fit_regression, mlp
from coachgan_sb3.serialization import build_module, module_spec

#: Points of the arm :class:`AnalyticFK` can return, named as in
#: :class:`~coachgan_envs.arm.ArmKinematics`, and how far beyond the effector, in tool lengths
#: along the last link, each lies.
FK_POINTS = {"tool_center": 0.5, "tool_tip": 1.0, "effector": 0.0}
#: The points' names before the arm's tool had one.
_RENAMED_POINTS = {"bat_center": "tool_center", "bat_tip": "tool_tip"}


class AnalyticFK(nn.Module):
    """A point of ``arm`` for joint angles ``q``: :meth:`ArmSpec.forward_kinematics` in torch.

    Reads the link lengths, base and tool length from the same :class:`ArmSpec` as the
    simulator, and is held against it by the tests.

    Args:
        arm: the arm's geometry.
        point: which point of :class:`~coachgan_envs.arm.ArmKinematics` to return:
            ``"tool_center"`` (default: the bat position of Tennis2D's ISV), ``"tool_tip"`` (the
            free end of the tool: a reacher's fingertip, see
            :func:`~coachgan_envs.reacher.mjcf.reacher_arm`) or ``"effector"`` (the end of the
            last link). ``"bat_center"`` and ``"bat_tip"``, their deprecated names, warn.
    """

    def __init__(self, arm: ArmSpec, point: str = "tool_center") -> None:
        super().__init__()
        if point in _RENAMED_POINTS:
            warnings.warn(
                f"AnalyticFK(point={point!r}) is deprecated, use point={_RENAMED_POINTS[point]!r}",
                DeprecationWarning,
                stacklevel=2,
            )
            point = _RENAMED_POINTS[point]
        if point not in FK_POINTS:
            raise ValueError(f"point must be one of {list(FK_POINTS)}, got {point!r}")
        self.arm, self.point = arm, point
        self.tool_fraction = FK_POINTS[point]
        self.register_buffer("lengths", torch.tensor(arm.link_lengths, dtype=torch.float64))
        self.register_buffer("base", torch.tensor(arm.base, dtype=torch.float64))

    def get_config(self) -> dict[str, Any]:
        return {"arm": self.arm.to_dict(), "point": self.point}

    @classmethod
    def from_config(cls, config: dict[str, Any]) -> AnalyticFK:
        """The map of a :meth:`get_config`, also as saved before the tool was named (old point
        names load silently) or before ``point`` existed (then it meant the tool centre)."""
        point = config.get("point", "tool_center")
        return cls(ArmSpec.from_dict(config["arm"]), point=_RENAMED_POINTS.get(point, point))

    def forward(self, condition: torch.Tensor, q: torch.Tensor) -> torch.Tensor:
        lengths, base = self.lengths.to(q.dtype), self.base.to(q.dtype)
        angles = torch.cumsum(q, dim=-1)
        units = torch.stack([torch.cos(angles), torch.sin(angles)], dim=-1)
        effector = base + (units * lengths[:, None]).sum(dim=-2)
        return effector + self.tool_fraction * self.arm.tool_length * units[..., -1, :]


class AnalyticFK3D(nn.Module):
    """The tool point of a 3D ``arm`` for joint angles ``q``:
    :meth:`Arm3DSpec.forward_kinematics <coachgan_envs.arm3d.Arm3DSpec.forward_kinematics>` in
    torch, differentiable and batched (any batch shape), in the dtype of ``q``.

    Called as ``fk(condition, q)`` like :class:`AnalyticFK` (the condition is ignored); returns
    ``B + (3,)`` tool positions for ``q`` of shape ``B + (n_joints,)``. No trainable parameters.

    Args:
        arm: the arm's geometry.
    """

    def __init__(self, arm: Arm3DSpec) -> None:
        super().__init__()
        if not isinstance(arm, Arm3DSpec):
            raise ValueError(f"arm must be an Arm3DSpec, got {type(arm).__name__}")
        self.arm = arm
        # K @ u == cross(axis, u): the columns of K are cross(axis, e_j).
        axes = np.array(arm.axes)
        skews = np.swapaxes(np.cross(axes[:, None, :], np.eye(3)), -1, -2)
        buffers = {
            "offsets": np.array(arm.offsets),
            "rotations": quat_to_matrix(arm.rotations),
            "anchors": np.array(arm.anchors),
            "skews": skews,
            "skews2": skews @ skews,
            "base_position": np.array(arm.base_position),
            "base_rotation": quat_to_matrix(arm.base_rotation),
            "tool_offset": np.array(arm.tool_offset),
            "tool_rotation": quat_to_matrix(arm.tool_rotation),
        }
        for name, value in buffers.items():
            self.register_buffer(name, torch.tensor(value, dtype=torch.float64))

    def get_config(self) -> dict[str, Any]:
        return {"arm": self.arm.to_dict()}

    @classmethod
    def from_config(cls, config: dict[str, Any]) -> AnalyticFK3D:
        return cls(Arm3DSpec.from_dict(config["arm"]))

    def kinematics(self, q: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Joint anchors ``B + (n_joints, 3)``, tool point ``B + (3,)`` and tool frame
        ``B + (3, 3)`` for poses ``q`` of shape ``B + (n_joints,)``."""
        n = self.arm.n_joints
        if q.ndim == 0 or q.shape[-1] != n:
            raise ValueError(
                f"q must have shape (..., {n}) for a {n}-joint arm, got {tuple(q.shape)}"
            )
        b = {name: buf.to(dtype=q.dtype, device=q.device) for name, buf in self.named_buffers()}
        batch = q.shape[:-1]
        sin, one_minus_cos = torch.sin(q)[..., None, None], (1.0 - torch.cos(q))[..., None, None]
        eye = torch.eye(3, dtype=q.dtype, device=q.device)
        pos = b["base_position"].expand(*batch, 3)
        rot = b["base_rotation"].expand(*batch, 3, 3)
        joints = []
        for k in range(n):
            pos = pos + rot @ b["offsets"][k]
            rot = rot @ b["rotations"][k]
            anchor = pos + rot @ b["anchors"][k]
            joints.append(anchor)
            turn = (
                eye
                + sin[..., k, :, :] * b["skews"][k]
                + one_minus_cos[..., k, :, :] * b["skews2"][k]
            )
            rot = rot @ turn
            pos = anchor - rot @ b["anchors"][k]
        tool = pos + rot @ b["tool_offset"]
        return torch.stack(joints, dim=-2), tool, rot @ b["tool_rotation"]

    def forward(self, condition: torch.Tensor | None, q: torch.Tensor) -> torch.Tensor:
        return self.kinematics(q)[1]


class LearnedFK(nn.Module):
    """An MLP approximating the tool centre of an arm (Tennis2D's bat position) from its joint
    angles.

    The angles enter scaled to their limits and as their cosines and sines: the map it learns
    is a sum of trigonometric terms, and the features make that a small network's job.

    Args:
        arm: the arm whose kinematics is learned (it supplies the joint limits that scale the
            input, and the poses to fit on).
        hidden: hidden layer widths.
    """

    def __init__(self, arm: ArmSpec, hidden: Sequence[int] = (128, 128, 128)) -> None:
        super().__init__()
        self.arm, self.hidden = arm, tuple(int(h) for h in hidden)
        limits = torch.tensor(arm.limits_array, dtype=torch.float32)
        self.register_buffer("q_mid", limits.mean(dim=1))
        self.register_buffer("q_half", 0.5 * (limits[:, 1] - limits[:, 0]))
        self.output_norm = Standardizer(2)
        self.net = mlp(3 * arm.n_joints, 2, self.hidden)

    def get_config(self) -> dict[str, Any]:
        return {"arm": self.arm.to_dict(), "hidden": list(self.hidden)}

    @classmethod
    def from_config(cls, config: dict[str, Any]) -> LearnedFK:
        return cls(ArmSpec.from_dict(config["arm"]), hidden=config["hidden"])

    def _features(self, q: torch.Tensor) -> torch.Tensor:
        q = q.float()
        return torch.cat([(q - self.q_mid) / self.q_half, torch.cos(q), torch.sin(q)], dim=-1)

    def forward(self, condition: torch.Tensor, q: torch.Tensor) -> torch.Tensor:
        return self.output_norm.inverse(self.net(self._features(q)))

    def fit(
        self,
        n_poses: int = 50_000,
        n_steps: int = 6_000,
        batch_size: int = 512,
        learning_rate: float = 2e-3,
        seed: int = 0,
    ) -> dict[str, float]:
        """Fit on the arm's own forward kinematics at random poses inside the joint limits.

        Returns the fit error in metres on as many held-out random poses: ``mean_error``,
        ``p95_error`` and ``max_error`` (distance between predicted and true tool centre).
        """
        rng = np.random.default_rng(seed)
        gen = torch.Generator().manual_seed(seed)
        q = self.arm.sample_poses(rng, 2 * n_poses)
        x = self.arm.tool_position(q)
        q_t, x_t = torch.as_tensor(q, dtype=torch.float32), torch.as_tensor(x, dtype=torch.float32)
        train_q, train_x, test_q, test_x = (
            q_t[:n_poses],
            x_t[:n_poses],
            q_t[n_poses:],
            x_t[n_poses:],
        )
        self.output_norm.fit(train_x)
        with torch.no_grad():
            features, targets = self._features(train_q), self.output_norm(train_x)
        fit_regression(self.net, features, targets, n_steps, batch_size, learning_rate, gen)
        with torch.no_grad():
            error = (self(None, test_q) - test_x).norm(dim=-1)
        return {
            "mean_error": error.mean().item(),
            "p95_error": error.quantile(0.95).item(),
            "max_error": error.max().item(),
        }


class ISVChain(nn.Module):
    """``rebound(c, kinematics(c, q))``: a kinematics map followed by a map of the condition
    and the point it returns (e.g. Tennis2D's ``ReboundPredictor``)."""

    def __init__(self, kinematics: nn.Module, rebound: nn.Module) -> None:
        super().__init__()
        self.kinematics, self.rebound = kinematics, rebound

    def get_config(self) -> dict[str, Any]:
        return {"kinematics": module_spec(self.kinematics), "rebound": module_spec(self.rebound)}

    @classmethod
    def from_config(cls, config: dict[str, Any]) -> ISVChain:
        return cls(build_module(config["kinematics"]), build_module(config["rebound"]))

    def forward(self, condition: torch.Tensor, q: torch.Tensor) -> torch.Tensor:
        return self.rebound(condition, self.kinematics(condition, q).float())
