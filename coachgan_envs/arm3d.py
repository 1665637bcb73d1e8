"""Serial arms of hinge joints in 3D: one description (:class:`Arm3DSpec`) and its kinematics.

The 3D counterpart of :class:`~coachgan_envs.arm.ArmSpec`, with the same pose protocol
(``n_joints``, ``joint_limits``, ``limits_array``, ``normalize``, ``denormalize``, ``clip``,
``sample_poses``, ``tool_position``, ``to_dict``/``from_dict``) so that a 3D student env can
expose one as its ``arm``. The torch version of its forward kinematics is
:class:`~coachgan_sb3.coachgan.isv_maps.AnalyticFK3D`.

Conventions follow MuJoCo: quaternions are ``(w, x, y, z)``; every joint ``k`` has a body frame
placed at ``offsets[k]`` and rotated by ``rotations[k]`` in the frame of the body before it
(body ``k - 1`` after its own joint's rotation, or the fixed base frame for ``k = 0``); the hinge
turns that body frame by ``q[k]`` radians about ``axes[k]`` (in the body frame) through the point
``anchors[k]`` (MuJoCo's ``jnt_pos``, in the body frame). The tool point sits at ``tool_offset``
in the last body's frame, with the fixed orientation ``tool_rotation``. A joint's position is its
anchor in the world (MuJoCo's ``xanchor``).

An arm comes from its parameters, from :meth:`Arm3DSpec.generated` (yaw base, then pitch and roll
joints), from any MuJoCo model (:meth:`Arm3DSpec.from_mujoco`), or ready made
(:func:`shipped_arm`: a generated 4-joint and 6-joint arm, and Gymnasium's ``Pusher-v5`` arm,
:func:`pusher_arm`). :meth:`Arm3DSpec.to_mjcf` writes a MuJoCo model of an arm to simulate it.

MuJoCo is imported only by the functions that read or write MuJoCo models.
"""

from __future__ import annotations

import importlib.resources
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from coachgan_envs.arm import JointPoses
from coachgan_envs.checks import check_int, check_number

#: ``(w, x, y, z)`` of no rotation.
IDENTITY_QUAT = (1.0, 0.0, 0.0, 0.0)
#: Limits of a hinge that has none (an unlimited MuJoCo hinge): one full turn.
FULL_TURN_LIMITS = (-math.pi, math.pi)
#: Default limits of :meth:`Arm3DSpec.generated` by axis letter: yaw and roll joints turn all
#: the way, pitch joints bend up to 108 degrees either way.
GENERATED_LIMITS = {
    "z": FULL_TURN_LIMITS,
    "x": FULL_TURN_LIMITS,
    "y": (-0.6 * math.pi, 0.6 * math.pi),
}
#: Name of the tool site in the models of :meth:`Arm3DSpec.to_mjcf`.
MJCF_TOOL_SITE = "tool"

#: The 7 arm hinges of Gymnasium's ``Pusher-v5`` model, base to tool.
PUSHER_JOINTS = (
    "r_shoulder_pan_joint",
    "r_shoulder_lift_joint",
    "r_upper_arm_roll_joint",
    "r_elbow_flex_joint",
    "r_forearm_roll_joint",
    "r_wrist_flex_joint",
    "r_wrist_roll_joint",
)
#: The body whose origin ``Pusher-v5`` observes as its fingertip (``get_body_com("tips_arm")``).
PUSHER_TOOL_BODY = "tips_arm"
#: Names of the arms of :func:`shipped_arm`.
SHIPPED_ARMS = ("arm4", "arm6", "pusher")

_UNIT_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


class Arm3DKinematics(NamedTuple):
    """Result of :meth:`Arm3DSpec.forward_kinematics` for poses of batch shape ``B``."""

    joints: np.ndarray  #: ``B + (n_joints, 3)``: every joint's anchor (MuJoCo's ``xanchor``)
    axes: np.ndarray  #: ``B + (n_joints, 3)``: every hinge's unit axis in the world (``xaxis``)
    tool_position: np.ndarray  #: ``B + (3,)``: the tool point
    tool_rotation: np.ndarray  #: ``B + (3, 3)``: the tool frame's axes as columns, in the world


# --- quaternions (w, x, y, z) ---------------------------------------------------------------


def quat_to_matrix(quat: np.ndarray | Sequence[float]) -> np.ndarray:
    """Rotation matrices ``B + (3, 3)`` of unit quaternions ``B + (4,)`` in ``(w, x, y, z)``."""
    w, x, y, z = np.moveaxis(np.asarray(quat, dtype=np.float64), -1, 0)
    rows = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ]
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def _axis_angle_quat(axis: np.ndarray, angle: float) -> np.ndarray:
    return np.concatenate([[math.cos(0.5 * angle)], math.sin(0.5 * angle) * axis])


# --- argument checks -------------------------------------------------------------------------


def _float_array(name: str, values: Any, shape: tuple[int, ...], what: str) -> np.ndarray:
    try:
        arr = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be {what}, got {values!r}") from exc
    if arr.shape != shape:
        raise ValueError(f"{name} must be {what} (shape {shape}), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def _unit_rows(name: str, arr: np.ndarray, what: str) -> np.ndarray:
    """The rows of ``arr`` scaled to unit length; a zero row is an error."""
    norms = np.linalg.norm(arr, axis=-1, keepdims=True)
    zero = np.flatnonzero(norms.reshape(-1) < 1e-12)
    if zero.size:
        index = f"[{int(zero[0])}]" if arr.ndim > 1 else ""
        raise ValueError(
            f"{name}{index} must be a non-zero {what} (it is scaled to unit length), "
            f"got {arr.reshape(-1, arr.shape[-1])[zero[0]].tolist()}"
        )
    # Rows already of unit length are kept as they are: normalising twice gives the same arm.
    return np.where(np.abs(norms - 1.0) > 1e-12, arr / norms, arr)


def _as_tuples(arr: np.ndarray) -> tuple:
    if arr.ndim == 1:
        return tuple(float(v) for v in arr)
    return tuple(_as_tuples(row) for row in arr)


def _f(x: float) -> str:
    # repr keeps every bit: a model read back gives the same arm.
    return repr(float(x))


def _fs(values: Sequence[float]) -> str:
    return " ".join(_f(v) for v in values)


@dataclass(frozen=True)
class Arm3DSpec(JointPoses):
    """Geometry of a serial arm of hinge joints in 3D, with a tool point on its last body.

    Args:
        offsets: ``(n_joints, 3)``: position in metres of every joint's body frame in the frame
            before it (the base frame for joint 0, else the previous joint's body frame).
        axes: ``(n_joints, 3)``: every hinge's axis in its body frame; non-zero, scaled to unit
            length.
        rotations: ``(n_joints, 4)``: orientation ``(w, x, y, z)`` of every body frame in the
            frame before it; non-zero, scaled to unit length. ``None``: no rotations.
        anchors: ``(n_joints, 3)``: the point in metres, in its body frame, that each hinge
            turns about (MuJoCo's ``jnt_pos``). ``None``: the body origins.
        joint_limits: ``(low, high)`` in radians for every joint, ``low < high``. ``None``:
            ``(-pi, pi)`` for every joint.
        base_position: ``(x, y, z)`` of the fixed base frame in the world, in metres.
        base_rotation: ``(w, x, y, z)`` of the base frame in the world; non-zero, scaled to unit
            length.
        tool_offset: ``(x, y, z)`` of the tool point in the last body's frame, in metres.
        tool_rotation: ``(w, x, y, z)`` of the tool frame in the last body's frame; non-zero,
            scaled to unit length.

    Raises:
        ValueError: naming the field, for zero joints, fields of the wrong shape, non-finite
            values, zero axes or quaternions, or limits with ``low >= high``.
    """

    offsets: tuple[tuple[float, float, float], ...]
    axes: tuple[tuple[float, float, float], ...]
    rotations: tuple[tuple[float, float, float, float], ...] | None = None
    anchors: tuple[tuple[float, float, float], ...] | None = None
    joint_limits: tuple[tuple[float, float], ...] | None = None
    base_position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    base_rotation: tuple[float, float, float, float] = IDENTITY_QUAT
    tool_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    tool_rotation: tuple[float, float, float, float] = IDENTITY_QUAT

    def __post_init__(self) -> None:
        try:
            n = len(self.offsets)
        except TypeError as exc:
            raise ValueError(
                f"offsets must be a sequence of (x, y, z) offsets, got {self.offsets!r}"
            ) from exc
        if n == 0:
            raise ValueError("offsets must hold at least one joint (n_joints >= 1), got ()")
        per_joint = f"{n} (x, y, z) triples, one per joint"
        offsets = _float_array("offsets", self.offsets, (n, 3), per_joint)
        axes = _unit_rows("axes", _float_array("axes", self.axes, (n, 3), per_joint), "axis")
        if self.rotations is None:
            rotations = np.tile(IDENTITY_QUAT, (n, 1))
        else:
            rotations = _float_array(
                "rotations", self.rotations, (n, 4), f"{n} (w, x, y, z) quaternions"
            )
            rotations = _unit_rows("rotations", rotations, "quaternion")
        if self.anchors is None:
            anchors = np.zeros((n, 3))
        else:
            anchors = _float_array("anchors", self.anchors, (n, 3), per_joint)
        if self.joint_limits is None:
            limits = np.tile(FULL_TURN_LIMITS, (n, 1))
        else:
            limits = _float_array(
                "joint_limits", self.joint_limits, (n, 2), f"{n} (low, high) pairs, one per joint"
            )
            bad = np.flatnonzero(limits[:, 0] >= limits[:, 1])
            if bad.size:
                raise ValueError(
                    f"joint_limits must satisfy low < high for every joint, joint {int(bad[0])} "
                    f"has {tuple(limits[bad[0]].tolist())}"
                )
        base_position = _float_array("base_position", self.base_position, (3,), "an (x, y, z)")
        base_rotation = _unit_rows(
            "base_rotation",
            _float_array("base_rotation", self.base_rotation, (4,), "a (w, x, y, z) quaternion"),
            "quaternion",
        )
        tool_offset = _float_array("tool_offset", self.tool_offset, (3,), "an (x, y, z)")
        tool_rotation = _unit_rows(
            "tool_rotation",
            _float_array("tool_rotation", self.tool_rotation, (4,), "a (w, x, y, z) quaternion"),
            "quaternion",
        )
        for name, arr in (
            ("offsets", offsets),
            ("axes", axes),
            ("rotations", rotations),
            ("anchors", anchors),
            ("joint_limits", limits),
            ("base_position", base_position),
            ("base_rotation", base_rotation),
            ("tool_offset", tool_offset),
            ("tool_rotation", tool_rotation),
        ):
            object.__setattr__(self, name, _as_tuples(arr))
        # Arrays cached for the forward kinematics (not fields: equality reads the tuples).
        # K @ u == cross(axis, u): the columns of K are cross(axis, e_j).
        skews = np.swapaxes(np.cross(axes[:, None, :], np.eye(3)), -1, -2)
        object.__setattr__(self, "_offsets", offsets)
        object.__setattr__(self, "_axes", axes)
        object.__setattr__(self, "_rotations", quat_to_matrix(rotations))
        object.__setattr__(self, "_anchors", anchors)
        object.__setattr__(self, "_skews", skews)
        object.__setattr__(self, "_skews2", skews @ skews)
        object.__setattr__(self, "_base_position", base_position)
        object.__setattr__(self, "_base_rotation", quat_to_matrix(base_rotation))
        object.__setattr__(self, "_tool_offset", tool_offset)
        object.__setattr__(self, "_tool_rotation", quat_to_matrix(tool_rotation))

    # --- construction -------------------------------------------------------------------------

    @classmethod
    def generated(
        cls,
        n_joints: int,
        link_lengths: Sequence[float] | None = None,
        axes: str | None = None,
        joint_limits: Sequence[Sequence[float]] | None = None,
        base_position: Sequence[float] = (0.0, 0.0, 0.0),
    ) -> Arm3DSpec:
        """A plausible arm: a yaw joint at the base, then pitch and roll joints.

        In the zero pose link 0 rises along +z from joint 0 (at the base) to joint 1; every
        later link ``i`` runs along +x of body ``i`` to joint ``i + 1``, the last one to the tool
        point. No body is rotated: the axes are the body frames' x, y or z.

        Args:
            n_joints: number of hinges, >= 2.
            link_lengths: ``n_joints`` lengths in metres (each >= 0; 0 puts two joints at one
                point, as in a spherical wrist). ``None``: a 0.3 m column, then 0.7 m shared
                equally by the other links.
            axes: one letter per joint from ``"x"`` (roll: along the links), ``"y"`` (pitch) and
                ``"z"`` (yaw). ``None``: ``"z"``, then ``"y"`` and ``"x"`` in turn (``"zyxy"``
                for 4 joints).
            joint_limits: ``(low, high)`` radians per joint; ``None``: by axis letter,
                :data:`GENERATED_LIMITS` (``(-pi, pi)`` for yaw and roll, ``(-0.6 pi, 0.6 pi)``
                for pitch).
            base_position: ``(x, y, z)`` of joint 0 in metres; the base is not rotated.

        Raises:
            ValueError: naming the argument, for ``n_joints < 2``, arguments of the wrong length,
                negative lengths or unknown axis letters (and, from :class:`Arm3DSpec`, bad
                limits or positions).
        """
        n = check_int("n_joints", n_joints, minimum=2)
        if link_lengths is None:
            link_lengths = (0.3,) + (0.7 / (n - 1),) * (n - 1)
        lengths = _float_array("link_lengths", link_lengths, (n,), f"{n} lengths, one per joint")
        if np.any(lengths < 0):
            raise ValueError(f"link_lengths must all be >= 0, got {lengths.tolist()}")
        if axes is None:
            axes = "z" + "".join("yx"[i % 2] for i in range(n - 1))
        if not isinstance(axes, str) or len(axes) != n or set(axes) - set(_UNIT_AXES):
            raise ValueError(
                f"axes must be a string of {n} letters from 'x', 'y', 'z' (one per joint), "
                f"got {axes!r}"
            )
        if joint_limits is None:
            joint_limits = tuple(GENERATED_LIMITS[a] for a in axes)
        offsets = [(0.0, 0.0, 0.0), (0.0, 0.0, float(lengths[0]))]
        offsets += [(float(length), 0.0, 0.0) for length in lengths[1:-1]]
        return cls(
            offsets=tuple(offsets),
            axes=tuple(_UNIT_AXES[a] for a in axes),
            joint_limits=tuple(tuple(p) for p in joint_limits),
            base_position=tuple(base_position),
            tool_offset=(float(lengths[-1]), 0.0, 0.0),
        )

    @classmethod
    def from_mujoco(
        cls,
        model: Any,
        joints: Sequence[str],
        tool_site: str | None = None,
        tool_body: str | None = None,
        tool_offset: Sequence[float] = (0.0, 0.0, 0.0),
    ) -> Arm3DSpec:
        """The arm of the hinges ``joints`` of a MuJoCo model, with its tool on a site or body.

        The chain runs from the first joint's body to the tool's body, each body a child of the
        one before; the bodies without joints on it are folded into the offsets of the next
        joint (or the tool), and a body may carry several of the hinges. The base frame is the
        world pose of the first joint's parent body, computed with ``mj_kinematics`` at
        ``qpos0``: every joint outside the chain (above it, or beside it) is held at ``qpos0``.
        A hinge's ``jnt_pos`` (a rotation about a point off its body's origin) becomes its
        anchor, and a hinge's ``ref`` (``qpos0``, the angle at which the model was written) is
        folded into its body's offset and rotation, so that the arm's joint angles are the
        model's ``qpos`` entries of the joints. An unlimited hinge gets ``(-pi, pi)``.

        Args:
            model: a ``mujoco.MjModel``.
            joints: names of the chain's hinge joints, from the base to the tool.
            tool_site: name of the site that is the tool frame.
            tool_body: name of the body whose frame is the tool frame (in place of
                ``tool_site``: give exactly one of the two).
            tool_offset: ``(x, y, z)`` of the tool point in the site's or body's frame, metres.

        Raises:
            ValueError: for a ``model`` that is not an ``MjModel``, no or repeated joint names,
                unknown names, joints that are not hinges, joints that are not on the chain of
                bodies from the first joint's body to the tool's body, joints on that chain
                that are missing from ``joints`` (they would move the tool), joints out of
                kinematic order, or not exactly one of ``tool_site`` and ``tool_body``.
        """
        import mujoco

        if not isinstance(model, mujoco.MjModel):
            raise ValueError(f"model must be a mujoco.MjModel, got {type(model).__name__}")
        if isinstance(joints, str) or not isinstance(joints, Sequence) or len(joints) == 0:
            raise ValueError(f"joints must be a non-empty sequence of joint names, got {joints!r}")
        if len(set(joints)) != len(joints):
            raise ValueError(f"joints must not repeat a name, got {list(joints)}")
        all_joints = [model.joint(i).name for i in range(model.njnt)]
        ids = []
        for i, name in enumerate(joints):
            jid = (
                mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
                if isinstance(name, str)
                else -1
            )
            if jid < 0:
                raise ValueError(
                    f"joints[{i}]: the model has no joint named {name!r} (its joints: {all_joints})"
                )
            if model.jnt_type[jid] != mujoco.mjtJoint.mjJNT_HINGE:
                kind = mujoco.mjtJoint(model.jnt_type[jid]).name.removeprefix("mjJNT_").lower()
                raise ValueError(f"joints[{i}]: joint {name!r} is a {kind} joint, not a hinge")
            ids.append(jid)

        if (tool_site is None) == (tool_body is None):
            raise ValueError(
                "give exactly one of tool_site and tool_body, got "
                f"tool_site={tool_site!r}, tool_body={tool_body!r}"
            )
        if tool_site is not None:
            sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, tool_site)
            if sid < 0:
                sites = [model.site(i).name for i in range(model.nsite)]
                raise ValueError(f"tool_site: the model has no site named {tool_site!r} ({sites})")
            tool_frame_body = int(model.site_bodyid[sid])
            tool_pos, tool_quat = model.site_pos[sid].copy(), model.site_quat[sid].copy()
        else:
            bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, tool_body)
            if bid < 0:
                bodies = [model.body(i).name for i in range(model.nbody)]
                raise ValueError(f"tool_body: the model has no body named {tool_body!r} ({bodies})")
            tool_frame_body = bid
            tool_pos, tool_quat = np.zeros(3), np.array(IDENTITY_QUAT)
        tool_offset = _float_array("tool_offset", tool_offset, (3,), "an (x, y, z)")

        def body_name(b: int) -> str:
            return model.body(b).name or f"body {b}"

        # The chain of bodies: from the topmost joint's body down to the tool's body.
        above_tool = [tool_frame_body]
        while above_tool[-1] != 0:
            above_tool.append(int(model.body_parentid[above_tool[-1]]))
        above_tool.reverse()
        for i, jid in enumerate(ids):
            if int(model.jnt_bodyid[jid]) not in above_tool:
                raise ValueError(
                    f"joints[{i}]: joint {joints[i]!r} is on body "
                    f"{body_name(int(model.jnt_bodyid[jid]))!r}, not on the chain of bodies "
                    f"{[body_name(b) for b in above_tool]} from the world to the tool: the "
                    "joints' bodies must form a chain, each a descendant of the previous one's"
                )
        first = min(above_tool.index(int(model.jnt_bodyid[jid])) for jid in ids)
        path = above_tool[first:]
        on_chain = [
            j
            for b in path
            for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b])
        ]
        missing = [all_joints[j] for j in on_chain if j not in ids]
        if missing:
            raise ValueError(
                f"joints must hold every joint on the chain of bodies from the first joint to "
                f"the tool (they move the tool), missing {missing}"
            )
        if on_chain != ids:
            raise ValueError(
                "joints must be in kinematic order from the base to the tool: "
                f"{[all_joints[j] for j in on_chain]}, got {list(joints)}"
            )

        # Compose the fixed transforms from one joint to the next: the bodies without joints
        # fold into the next joint's offset and rotation (or the tool's).
        offsets, rotations, axes, anchors, limits = [], [], [], [], []
        pos, quat = np.zeros(3), np.array(IDENTITY_QUAT)
        for b in path:
            pos = pos + quat_to_matrix(quat) @ model.body_pos[b]
            quat = _quat_mul(quat, model.body_quat[b])
            for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]):
                axis, anchor = model.jnt_axis[j].copy(), model.jnt_pos[j].copy()
                ref = float(model.qpos0[model.jnt_qposadr[j]])
                if ref != 0.0:
                    # MuJoCo turns the body by qpos - ref about the anchor: the turn by -ref
                    # is fixed, a rotation about the anchor before the joint's own.
                    turn = _axis_angle_quat(axis / np.linalg.norm(axis), -ref)
                    pos = pos + quat_to_matrix(quat) @ (anchor - quat_to_matrix(turn) @ anchor)
                    quat = _quat_mul(quat, turn)
                offsets.append(pos)
                rotations.append(quat)
                axes.append(axis)
                anchors.append(anchor)
                limits.append(
                    tuple(model.jnt_range[j]) if model.jnt_limited[j] else FULL_TURN_LIMITS
                )
                # A next joint of the same body turns the frame this one leaves.
                pos, quat = np.zeros(3), np.array(IDENTITY_QUAT)
        tool_quat = _quat_mul(quat, tool_quat)
        tool_point = pos + quat_to_matrix(quat) @ tool_pos + quat_to_matrix(tool_quat) @ tool_offset

        data = mujoco.MjData(model)
        data.qpos[:] = model.qpos0
        mujoco.mj_kinematics(model, data)
        parent = int(model.body_parentid[path[0]])
        return cls(
            offsets=tuple(offsets),
            axes=tuple(axes),
            rotations=tuple(rotations),
            anchors=tuple(anchors),
            joint_limits=tuple(limits),
            base_position=tuple(data.xpos[parent]),
            base_rotation=tuple(data.xquat[parent]),
            tool_offset=tuple(tool_point),
            tool_rotation=tuple(tool_quat),
        )

    # --- derived geometry -------------------------------------------------------------------

    @property
    def n_joints(self) -> int:
        return len(self.offsets)

    @property
    def limits_array(self) -> np.ndarray:
        """``(n_joints, 2)`` float64 array of ``(low, high)`` joint limits."""
        return np.array(self.joint_limits, dtype=np.float64)

    @property
    def first_joint_position(self) -> np.ndarray:
        """``(3,)``: the world position of joint 0's anchor, which no joint angle moves."""
        return self.forward_kinematics(self.pose_center).joints[0]

    @property
    def reach(self) -> float:
        """An upper bound of the tool point's distance from the first joint's anchor, whatever
        the pose: the lengths of the offsets and anchors from there to the tool point."""
        anchors = np.linalg.norm(self._anchors, axis=-1)
        return float(
            anchors[0]
            + np.linalg.norm(self._offsets[1:], axis=-1).sum()
            + 2.0 * anchors[1:].sum()
            + np.linalg.norm(self._tool_offset)
        )

    @property
    def mjcf_joint_names(self) -> tuple[str, ...]:
        """Names of the hinges in the model of :meth:`to_mjcf`: ``joint0``, ``joint1``, ..."""
        return tuple(f"joint{i}" for i in range(self.n_joints))

    def to_dict(self) -> dict[str, Any]:
        """JSON-able description, the inverse of :meth:`from_dict`."""
        return {
            "n_joints": self.n_joints,
            "offsets": [list(v) for v in self.offsets],
            "axes": [list(v) for v in self.axes],
            "rotations": [list(v) for v in self.rotations],
            "anchors": [list(v) for v in self.anchors],
            "joint_limits": [list(p) for p in self.joint_limits],
            "base_position": list(self.base_position),
            "base_rotation": list(self.base_rotation),
            "tool_offset": list(self.tool_offset),
            "tool_rotation": list(self.tool_rotation),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Arm3DSpec:
        """The arm of a :meth:`to_dict` description; ``n_joints`` is optional."""
        return cls(**{k: v for k, v in data.items() if k != "n_joints"})

    # --- kinematics ---------------------------------------------------------------------------

    def forward_kinematics(self, q: np.ndarray | Sequence[float]) -> Arm3DKinematics:
        """Joint anchors and axes, tool point and tool frame for poses ``q`` of shape
        ``B + (n_joints,)`` (radians)."""
        q = np.asarray(q, dtype=np.float64)
        n = self.n_joints
        if q.ndim == 0 or q.shape[-1] != n:
            raise ValueError(f"q must have shape (..., {n}) for a {n}-joint arm, got {q.shape}")
        batch = q.shape[:-1]
        sin, one_minus_cos = np.sin(q)[..., None, None], (1.0 - np.cos(q))[..., None, None]
        pos = np.broadcast_to(self._base_position, batch + (3,))
        rot = np.broadcast_to(self._base_rotation, batch + (3, 3))
        joints = np.empty(batch + (n, 3))
        axes = np.empty(batch + (n, 3))
        eye = np.eye(3)
        for k in range(n):
            pos = pos + rot @ self._offsets[k]
            rot = rot @ self._rotations[k]
            anchor = pos + rot @ self._anchors[k]
            joints[..., k, :] = anchor
            axes[..., k, :] = rot @ self._axes[k]
            # Rodrigues: the turn by q[k] about the unit axis.
            turn = (
                eye
                + sin[..., k, :, :] * self._skews[k]
                + one_minus_cos[..., k, :, :] * self._skews2[k]
            )
            rot = rot @ turn
            pos = anchor - rot @ self._anchors[k]
        return Arm3DKinematics(
            joints=joints,
            axes=axes,
            tool_position=pos + rot @ self._tool_offset,
            tool_rotation=rot @ self._tool_rotation,
        )

    def tool_position(self, q: np.ndarray | Sequence[float]) -> np.ndarray:
        """``B + (3,)``: the tool point for poses ``q`` of shape ``B + (n_joints,)``."""
        return self.forward_kinematics(q).tool_position

    # --- MuJoCo ---------------------------------------------------------------------------------

    def to_mjcf(
        self,
        model_name: str = "arm3d",
        link_radius: float = 0.02,
        kp: float | None = None,
        damping: float = 1.0,
    ) -> str:
        """A MuJoCo model (MJCF XML) of the arm, to simulate it.

        Body ``base`` holds the base frame; bodies ``body0 .. body{n-1}`` carry the hinges
        ``joint0 ..`` (:attr:`mjcf_joint_names`, limited to :attr:`joint_limits`) and a capsule
        ``link{i}`` from their origin to the next body's (or to the tool point; a sphere where
        that is a point); site ``tool`` (:data:`MJCF_TOOL_SITE`) is the tool frame. Nothing
        collides (``contype="0"``). ``Arm3DSpec.from_mujoco(model, arm.mjcf_joint_names,
        tool_site="tool")`` reads the same arm back.

        Args:
            model_name: the model's name.
            link_radius: radius of the capsules in metres (> 0).
            kp: gain (N m / rad) of a position servo per joint, whose control is the target
                angle within the joint's limits; ``None``: no actuators.
            damping: joint damping in N m s / rad (>= 0).
        """
        link_radius = check_number("link_radius", link_radius, low=0.0, strict=True)
        damping = check_number("damping", damping, low=0.0)
        if kp is not None:
            kp = check_number("kp", kp, low=0.0, strict=True)
        r = _f(link_radius)
        lines = [
            f'<mujoco model="{model_name}">',
            '\t<compiler angle="radian" inertiafromgeom="true"/>',
            '\t<option gravity="0 0 -9.81" timestep="0.002"/>',
            "\t<default>",
            f'\t\t<joint armature="0.01" damping="{_f(damping)}" limited="true"/>',
            '\t\t<geom contype="0" conaffinity="0" density="1000" rgba="0.2 0.5 0.8 1"/>',
            "\t</default>",
            "\t<worldbody>",
            f'\t\t<body name="base" pos="{_fs(self.base_position)}" '
            f'quat="{_fs(self.base_rotation)}">',
            f'\t\t\t<geom name="base" type="sphere" size="{_f(1.5 * link_radius)}" '
            'rgba="0.5 0.5 0.5 1"/>',
        ]
        indent = "\t\t\t"
        ends = [*self.offsets[1:], self.tool_offset]
        for i in range(self.n_joints):
            low, high = self.joint_limits[i]
            end = ends[i]
            if math.hypot(*end) > 1e-9:
                geom = f'type="capsule" fromto="0 0 0 {_fs(end)}" size="{r}"'
            else:
                geom = f'type="sphere" size="{r}"'
            lines += [
                f'{indent}<body name="body{i}" pos="{_fs(self.offsets[i])}" '
                f'quat="{_fs(self.rotations[i])}">',
                f'{indent}\t<joint name="joint{i}" type="hinge" axis="{_fs(self.axes[i])}" '
                f'pos="{_fs(self.anchors[i])}" range="{_f(low)} {_f(high)}"/>',
                f'{indent}\t<geom name="link{i}" {geom}/>',
            ]
            indent += "\t"
        lines.append(
            f'{indent}<site name="{MJCF_TOOL_SITE}" pos="{_fs(self.tool_offset)}" '
            f'quat="{_fs(self.tool_rotation)}" size="{_f(link_radius)}" rgba="0.9 0.2 0.2 1"/>'
        )
        for _ in range(self.n_joints + 1):
            indent = indent[:-1]
            lines.append(f"{indent}</body>")
        lines.append("\t</worldbody>")
        if kp is not None:
            lines.append("\t<actuator>")
            for i, (low, high) in enumerate(self.joint_limits):
                lines.append(
                    f'\t\t<position name="servo{i}" joint="joint{i}" kp="{_f(kp)}" '
                    f'ctrllimited="true" ctrlrange="{_f(low)} {_f(high)}"/>'
                )
            lines.append("\t</actuator>")
        lines.append("</mujoco>")
        return "\n".join(lines) + "\n"


# --- ready-made arms ---------------------------------------------------------------------------


def pusher_xml_path() -> Path:
    """Path of Gymnasium's ``Pusher-v5`` model, ``gymnasium/envs/mujoco/assets/pusher_v5.xml``
    (installed with gymnasium; read in place, never copied)."""
    path = Path(str(importlib.resources.files("gymnasium") / "envs/mujoco/assets/pusher_v5.xml"))
    if not path.is_file():
        raise FileNotFoundError(f"Gymnasium's Pusher-v5 model is not at {path}")
    return path


def pusher_arm(tool_offset: Sequence[float] = (0.0, 0.0, 0.0)) -> Arm3DSpec:
    """The 7-joint arm of Gymnasium's ``Pusher-v5`` (:data:`PUSHER_JOINTS`), in its world frame.

    The tool point is the origin of body ``tips_arm`` (what ``Pusher-v5`` observes as its
    fingertip, ``get_body_com("tips_arm")``, which is the body's origin), plus ``tool_offset``
    in that body's frame. That origin is the wrist itself: the last two joints (wrist flex and
    roll) turn the tool frame but do not move that point. ``tool_offset=(0.1, 0, 0)`` puts it
    between the two finger tips (tips_arm's centre of mass), which the wrist flex moves too;
    it lies on the wrist roll's axis, so the roll only turns the tool frame about it.
    """
    import mujoco

    model = mujoco.MjModel.from_xml_path(str(pusher_xml_path()))
    return Arm3DSpec.from_mujoco(
        model, PUSHER_JOINTS, tool_body=PUSHER_TOOL_BODY, tool_offset=tool_offset
    )


def shipped_arm(name: str) -> Arm3DSpec:
    """A ready-made arm, by name (:data:`SHIPPED_ARMS`):

    * ``"arm4"``: a generated 4-joint arm, a yaw base and three pitch joints (the planar arm
      of :class:`~coachgan_envs.arm.ArmSpec` on a turntable), 1.2 m of links;
    * ``"arm6"``: a generated 6-joint arm, a yaw base then pitch, roll, pitch, roll, pitch,
      with a short spherical-like wrist, 1.05 m of links;
    * ``"pusher"``: the 7-joint arm of Gymnasium's ``Pusher-v5`` (:func:`pusher_arm`).
    """
    if name == "arm4":
        return Arm3DSpec.generated(4, (0.3, 0.45, 0.35, 0.1), axes="zyyy")
    if name == "arm6":
        return Arm3DSpec.generated(
            6, (0.25, 0.35, 0.05, 0.3, 0.02, 0.08), base_position=(0, 0, 0.1)
        )
    if name == "pusher":
        return pusher_arm()
    raise ValueError(f"name must be one of {list(SHIPPED_ARMS)}, got {name!r}")
