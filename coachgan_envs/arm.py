"""Planar serial arms: one description (:class:`ArmSpec`) and its forward kinematics.

Everything that needs the arm's geometry reads it from an :class:`ArmSpec`: the pymunk physics
of Tennis2D, its renderer, the batched interception check, the MuJoCo models of the reachers
and the differentiable FK of the CoachGAN student. The forward kinematics below is written
once, for numpy arrays of any batch shape, and so is the map between joint angles and the
normalized poses of pose control (:meth:`ArmSpec.normalize`, :meth:`ArmSpec.denormalize`).

Conventions: joint ``0`` sits at ``base``; ``q[0]`` is the absolute angle of the first link from
the +x axis (counter-clockwise) and ``q[i]`` is the angle of link ``i`` relative to link ``i-1``.
The tool is a straight continuation of the last link, from the effector (the end of the last
link) out to the tool tip: Tennis2D's bat (its "bat position" is the tool centre), a reacher's
fingertip offset (the fingertip is the tool tip).

The tool's names before it had one, ``bat_length``, ``bat_radius``, ``bat_position``,
``bat_center`` and ``bat_tip``, still work and warn (``DeprecationWarning``); arm dicts saved
with the old keys load silently (:meth:`ArmSpec.from_dict`).
"""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from coachgan_envs.checks import check_int, check_number

#: Total length of the links (without the tool) of a default arm, whatever its joint count.
DEFAULT_LINK_REACH = 1.5
#: Tool length of a default arm: Tennis2D's bat.
DEFAULT_TOOL_LENGTH = 0.2
DEFAULT_BASE = (2.5, 0.0)
#: Default limits: the first joint keeps the first link above the floor, the others bend
#: up to 135 degrees either way.
DEFAULT_FIRST_JOINT_LIMITS = (0.0, math.pi)
DEFAULT_JOINT_LIMITS = (-0.75 * math.pi, 0.75 * math.pi)


#: The ``ArmSpec`` fields of the tool under their names before it had one.
_RENAMED_FIELDS = {"bat_length": "tool_length", "bat_radius": "tool_radius"}


def _deprecated(old: str, new: str) -> None:
    # stacklevel 3: the line that used the old name, past the alias that calls this.
    warnings.warn(f"{old} is deprecated, use {new}", DeprecationWarning, stacklevel=3)


class ArmKinematics(NamedTuple):
    """Result of :meth:`ArmSpec.forward_kinematics` for poses of batch shape ``B``."""

    joints: np.ndarray  #: ``B + (n_joints + 1, 2)``: joint positions, then the effector
    link_angles: np.ndarray  #: ``B + (n_joints,)``: absolute angle of every link
    tool_center: np.ndarray  #: ``B + (2,)``: centre of the tool (Tennis2D's "bat position")
    tool_tip: np.ndarray  #: ``B + (2,)``: free end of the tool (a reacher's fingertip)

    @property
    def effector(self) -> np.ndarray:
        """``B + (2,)``: end of the last link, where the tool is held."""
        return self.joints[..., -1, :]

    @property
    def bat_center(self) -> np.ndarray:
        """Deprecated alias of :attr:`tool_center`."""
        _deprecated("ArmKinematics.bat_center", "tool_center")
        return self.tool_center

    @property
    def bat_tip(self) -> np.ndarray:
        """Deprecated alias of :attr:`tool_tip`."""
        _deprecated("ArmKinematics.bat_tip", "tool_tip")
        return self.tool_tip


def _as_float_tuple(name: str, values: Any, length: int | None = None) -> tuple[float, ...]:
    try:
        arr = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a sequence of numbers, got {values!r}") from exc
    if arr.ndim != 1 or (length is not None and arr.shape[0] != length):
        want = f"{length} numbers" if length is not None else "a flat sequence of numbers"
        raise ValueError(f"{name} must be {want}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return tuple(float(v) for v in arr)


def _renamed_keywords(cls: type) -> type:
    """Let ``cls(...)`` take the tool's old keyword names, with a ``DeprecationWarning``."""
    init = cls.__init__

    @functools.wraps(init)
    def __init__(self, *args: Any, **kwargs: Any) -> None:
        for old, new in _RENAMED_FIELDS.items():
            if old in kwargs:
                if new in kwargs:
                    raise TypeError(f"give {new} or its deprecated name {old}, not both")
                _deprecated(f"ArmSpec({old}=...)", f"{new}=")
                kwargs[new] = kwargs.pop(old)
        init(self, *args, **kwargs)

    cls.__init__ = __init__
    return cls


class JointPoses:
    """Poses inside joint limits, for an arm class with ``limits_array`` (``(n_joints, 2)``
    radians) and ``n_joints``: the normalised pose-control scale ``[-1, 1]`` and its inverse,
    clipping and uniform sampling. Shared by :class:`ArmSpec` and
    :class:`~coachgan_envs.arm3d.Arm3DSpec`."""

    limits_array: np.ndarray
    n_joints: int

    @property
    def pose_center(self) -> np.ndarray:
        """``(n_joints,)`` joint angles of the normalized pose 0: the middle of each range."""
        lim = self.limits_array
        return 0.5 * (lim[:, 0] + lim[:, 1])

    @property
    def pose_half_range(self) -> np.ndarray:
        """``(n_joints,)`` radians per unit of normalized pose: half of each joint's range."""
        lim = self.limits_array
        return 0.5 * (lim[:, 1] - lim[:, 0])

    def normalize(self, q: np.ndarray) -> np.ndarray:
        """Map joint angles inside the limits to ``[-1, 1]`` (the pose-control action scale)."""
        lim = self.limits_array
        return 2.0 * (np.asarray(q, dtype=np.float64) - lim[:, 0]) / (lim[:, 1] - lim[:, 0]) - 1.0

    def denormalize(self, a: np.ndarray) -> np.ndarray:
        """Map a normalized pose in ``[-1, 1]`` to joint angles inside the limits:
        ``low + (a + 1) * pose_half_range``, the one numpy form of this map (Tennis2D's step
        computes it on floats from the same arrays)."""
        low = self.limits_array[:, 0]
        return low + (np.asarray(a, dtype=np.float64) + 1.0) * self.pose_half_range

    def clip(self, q: np.ndarray) -> np.ndarray:
        """Clip joint angles to the joint limits."""
        lim = self.limits_array
        return np.clip(q, lim[:, 0], lim[:, 1])

    def sample_poses(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``(n, n_joints)`` poses drawn uniformly inside the joint limits."""
        lim = self.limits_array
        return rng.uniform(lim[:, 0], lim[:, 1], size=(n, self.n_joints))


@_renamed_keywords
@dataclass(frozen=True)
class ArmSpec(JointPoses):
    """Geometry of a planar serial arm with a tool at its end, in line with the last link.

    Tennis2D's tool is its bat; a reacher's is the offset of its fingertip beyond the last
    link (see :func:`~coachgan_envs.reacher.mjcf.reacher_arm`).

    Args:
        link_lengths: length of every link in metres (one per joint, each > 0).
        tool_length: length of the tool in metres (> 0), held in line with the last link
            (``bat_length``: its deprecated name).
        base: ``(x, y)`` position of the first joint in metres.
        joint_limits: ``(low, high)`` in radians for every joint, ``low < high``. ``None`` gives
            ``(0, pi)`` for the first joint and ``(-0.75 pi, 0.75 pi)`` for the others.
        link_radius: half thickness of the links in metres (> 0), used for collisions.
        tool_radius: half thickness of the tool in metres (> 0), used for collisions
            (``bat_radius``: its deprecated name).

    Raises:
        ValueError: naming the field, for zero joints, non-positive or non-finite lengths and
            radii, limits of the wrong shape, non-finite limits or ``low >= high``.
        TypeError: for a field given under both its name and its deprecated name.
    """

    link_lengths: tuple[float, ...]
    tool_length: float = DEFAULT_TOOL_LENGTH
    base: tuple[float, float] = DEFAULT_BASE
    joint_limits: tuple[tuple[float, float], ...] | None = None
    link_radius: float = 0.02
    tool_radius: float = 0.025

    def __post_init__(self) -> None:
        lengths = _as_float_tuple("link_lengths", self.link_lengths)
        if len(lengths) == 0:
            raise ValueError("link_lengths must hold at least one link (n_joints >= 1), got ()")
        if min(lengths) <= 0:
            raise ValueError(f"link_lengths must all be > 0, got {list(lengths)}")
        object.__setattr__(self, "link_lengths", lengths)
        # Arrays cached for link_frames, which runs in every env step.
        object.__setattr__(self, "_lengths_xy", np.repeat(np.array(lengths)[:, None], 2, axis=1))
        for name in ("tool_length", "link_radius", "tool_radius"):
            value = check_number(name, getattr(self, name), low=0.0, strict=True)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "base", _as_float_tuple("base", self.base, length=2))
        object.__setattr__(self, "_base", np.array(self.base))

        n = len(lengths)
        if self.joint_limits is None:
            limits = np.array([DEFAULT_FIRST_JOINT_LIMITS] + [DEFAULT_JOINT_LIMITS] * (n - 1))
        else:
            try:
                limits = np.asarray(self.joint_limits, dtype=np.float64)
            except (TypeError, ValueError) as exc:
                raise ValueError(
                    f"joint_limits must be {n} (low, high) pairs, got {self.joint_limits!r}"
                ) from exc
        if limits.shape != (n, 2):
            raise ValueError(
                f"joint_limits must have shape ({n}, 2) (one (low, high) pair per joint), "
                f"got {limits.shape}"
            )
        if not np.all(np.isfinite(limits)):
            raise ValueError(f"joint_limits must be finite, got {limits.tolist()}")
        bad = np.flatnonzero(limits[:, 0] >= limits[:, 1])
        if bad.size:
            raise ValueError(
                f"joint_limits must satisfy low < high for every joint, joint {int(bad[0])} "
                f"has {tuple(limits[bad[0]])}"
            )
        object.__setattr__(self, "joint_limits", tuple(tuple(map(float, p)) for p in limits))

    @classmethod
    def default(cls, n_joints: int = 4, **kwargs: Any) -> ArmSpec:
        """An arm of ``n_joints`` equal links sharing the default reach of 1.5 m (plus the
        tool); ``kwargs`` are the other fields."""
        n_joints = check_int("n_joints", n_joints)
        return cls(link_lengths=(DEFAULT_LINK_REACH / n_joints,) * n_joints, **kwargs)

    # --- derived geometry -------------------------------------------------------------------

    @property
    def n_joints(self) -> int:
        return len(self.link_lengths)

    @property
    def reach(self) -> float:
        """Distance from the base to the tool tip with the arm stretched out."""
        return sum(self.link_lengths) + self.tool_length

    @property
    def bat_length(self) -> float:
        """Deprecated alias of :attr:`tool_length`."""
        _deprecated("ArmSpec.bat_length", "tool_length")
        return self.tool_length

    @property
    def bat_radius(self) -> float:
        """Deprecated alias of :attr:`tool_radius`."""
        _deprecated("ArmSpec.bat_radius", "tool_radius")
        return self.tool_radius

    @property
    def limits_array(self) -> np.ndarray:
        """``(n_joints, 2)`` float64 array of ``(low, high)`` joint limits."""
        return np.array(self.joint_limits, dtype=np.float64)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able description, the inverse of :meth:`from_dict`."""
        return {
            "n_joints": self.n_joints,
            "link_lengths": list(self.link_lengths),
            "tool_length": self.tool_length,
            "base": list(self.base),
            "joint_limits": [list(p) for p in self.joint_limits],
            "link_radius": self.link_radius,
            "tool_radius": self.tool_radius,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ArmSpec:
        """The arm of a :meth:`to_dict` description; ``n_joints`` is optional. Descriptions
        saved before the tool was named (``bat_length``, ``bat_radius``) load too, silently:
        they sit in files the reader did not write."""
        fields = {_RENAMED_FIELDS.get(k, k): v for k, v in data.items() if k != "n_joints"}
        return cls(**fields)

    # --- kinematics ---------------------------------------------------------------------------

    def link_frames(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Joint positions ``B + (n_joints + 1, 2)`` (base first, effector last) and absolute
        link angles ``B + (n_joints,)`` for poses ``q`` of shape ``B + (n_joints,)``.

        The core of the forward kinematics; the env calls it every step, so it keeps to a few
        array operations (numpy's per-call overhead dominates on arrays this small).
        """
        q = np.asarray(q, dtype=np.float64)
        n = self.n_joints
        if q.ndim == 0 or q.shape[-1] != n:
            raise ValueError(f"q must have shape (..., {n}) for a {n}-joint arm, got {q.shape}")
        angles = np.add.accumulate(q, axis=-1)
        joints = np.empty(q.shape[:-1] + (n + 1, 2))
        joints[..., 0, :] = self._base
        np.cos(angles, out=joints[..., 1:, 0])
        np.sin(angles, out=joints[..., 1:, 1])
        joints[..., 1:, :] *= self._lengths_xy
        np.add.accumulate(joints, axis=-2, out=joints)
        return joints, angles

    def forward_kinematics(self, q: np.ndarray | Sequence[float]) -> ArmKinematics:
        """Joint, effector and tool positions for poses ``q`` of shape ``B + (n_joints,)``."""
        joints, angles = self.link_frames(q)
        effector = joints[..., -1, :]
        direction = (effector - joints[..., -2, :]) / self.link_lengths[-1]
        return ArmKinematics(
            joints=joints,
            link_angles=angles,
            tool_center=effector + (0.5 * self.tool_length) * direction,
            tool_tip=effector + self.tool_length * direction,
        )

    def tool_position(self, q: np.ndarray | Sequence[float]) -> np.ndarray:
        """Centre of the tool (Tennis2D's bat position) for poses ``q`` of shape
        ``B + (n_joints,)``."""
        return self.forward_kinematics(q).tool_center

    def bat_position(self, q: np.ndarray | Sequence[float]) -> np.ndarray:
        """Deprecated alias of :meth:`tool_position`."""
        _deprecated("ArmSpec.bat_position", "tool_position")
        return self.tool_position(q)

    def segments(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Collision capsules of the arm: ``(ends, radii)``.

        ``ends`` has shape ``B + (n_joints + 1, 2, 2)``: the ``n_joints`` links, then the tool,
        each as (start, end) points; ``radii`` has shape ``(n_joints + 1,)``.
        """
        kin = self.forward_kinematics(q)
        links = np.stack([kin.joints[..., :-1, :], kin.joints[..., 1:, :]], axis=-2)
        tool = np.stack([kin.effector, kin.tool_tip], axis=-2)[..., None, :, :]
        radii = np.array([self.link_radius] * self.n_joints + [self.tool_radius])
        return np.concatenate([links, tool], axis=-3), radii
