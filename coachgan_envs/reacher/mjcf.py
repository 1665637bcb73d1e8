"""MJCF of the planar N-link reacher, generated from an :class:`ArmSpec`.

For two links of 0.1 m the generated model is Gymnasium's ``reacher.xml`` (Reacher-v5): the
same bodies, geoms (hence masses and inertias, computed from the geoms), joints, actuators and
options, in the same order, so the two simulate alike to the last bit. More links, or other
lengths, extend the chain and scale the arena with the arm's total link length.

The arm's tool is the fingertip offset: in ``reacher.xml`` the fingertip sits 1 cm beyond the
end of the last link, at the tool's tip.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from coachgan_envs.arm import ArmSpec
from coachgan_envs.checks import check_int, check_number

#: Links of Gymnasium's reacher: two of 0.1 m, 0.2 m in all.
REACHER_TOTAL_LENGTH = 0.2
#: reacher.xml: the fingertip body sits 1 cm beyond the end of the last link.
REACHER_FINGERTIP_OFFSET = 0.01
#: reacher.xml's joint1 range; joint0 is unlimited.
REACHER_JOINT_RANGE = (-3.0, 3.0)
#: Motor gear of reacher.xml: the torque in N m at action 1.
REACHER_GEAR = 200.0
#: Half side of reacher.xml's arena (axis of the wall capsules) for 0.2 m of links.
REACHER_ARENA = 0.3

CONTROLS = ("torque", "pose")


def reacher_arm(
    n_links: int = 2,
    link_lengths: Sequence[float] | None = None,
    fingertip_offset: float | None = None,
    joint_limits: Sequence[Sequence[float]] | None = None,
) -> ArmSpec:
    """The :class:`ArmSpec` of a planar reacher, with its base at the origin.

    Args:
        n_links: number of links (and hinge joints), >= 1.
        link_lengths: one length per link in metres; ``None`` gives ``n_links`` equal links of
            0.2 m in all, so any ``n_links`` covers Reacher-v5's workspace (two links of 0.1 m).
        fingertip_offset: distance in metres from the end of the last link to the fingertip
            (> 0), stored as the arm's ``tool_length``: the fingertip is
            ``arm.forward_kinematics(q).tool_tip``. ``None``: reacher.xml's 0.01 m, scaled by
            :func:`arena_scale`.
        joint_limits: ``(low, high)`` radians per joint; ``None`` gives ``(-pi, pi)`` for the
            first joint (a full turn: the MuJoCo joint is unlimited, like Reacher-v5's
            ``joint0``) and Reacher-v5's ``(-3, 3)`` for the others.

    Raises:
        ValueError: naming the argument, for a bad ``n_links`` or a ``link_lengths`` of the
            wrong length (and, from :class:`ArmSpec`, for bad lengths, offset or limits).
    """
    n = check_int("n_links", n_links)
    if link_lengths is None:
        link_lengths = (REACHER_TOTAL_LENGTH / n,) * n
    elif len(link_lengths) != n:
        raise ValueError(
            f"link_lengths must have one entry per link (n_links={n}), "
            f"got {len(link_lengths)}: {list(link_lengths)}"
        )
    if joint_limits is None:
        joint_limits = ((-math.pi, math.pi),) + (REACHER_JOINT_RANGE,) * (n - 1)
    # Checked lengths first: the scale below needs them.
    scale = sum(ArmSpec(link_lengths=tuple(link_lengths)).link_lengths) / REACHER_TOTAL_LENGTH
    if fingertip_offset is None:
        fingertip_offset = REACHER_FINGERTIP_OFFSET * scale
    fingertip_offset = check_number("fingertip_offset", fingertip_offset, low=0.0, strict=True)
    return ArmSpec(
        link_lengths=tuple(link_lengths),
        tool_length=fingertip_offset,
        base=(0.0, 0.0),
        joint_limits=tuple(tuple(p) for p in joint_limits),
        # reacher.xml's capsules and fingertip sphere, scaled with the arm.
        link_radius=0.01 * scale,
        tool_radius=0.01 * scale,
    )


def arena_scale(arm: ArmSpec) -> float:
    """Factor from Reacher-v5's arena to this arm's: its total link length over 0.2 m."""
    return sum(arm.link_lengths) / REACHER_TOTAL_LENGTH


def _f(x: float) -> str:
    # repr keeps every bit: the model must not depend on how a length was rounded.
    return repr(float(x))


def reacher_mjcf(
    arm: ArmSpec,
    control: str = "torque",
    max_torque: float = REACHER_GEAR,
    kp: float = 100.0,
    kv: float = 19.0,
    camera_height: float | None = None,
) -> str:
    """The MJCF model of a planar reacher for ``arm`` (base at the origin, z up).

    Bodies ``body0 .. body{n-1}`` carry capsules ``link{i}`` and hinges ``joint{i}``; body
    ``fingertip`` sits ``arm.tool_length`` beyond the last link; body ``target`` moves on slide
    joints ``target_x``, ``target_y`` (the last two entries of ``qpos``, as in Reacher-v5).
    Camera ``top`` looks straight down on the whole arena. As in reacher.xml every geom has
    ``contype="0"``, so nothing ever collides: the links pass through each other and the walls
    are only drawn, and the arm reaches every pose within its joint limits.

    Args:
        arm: the arm's geometry; joints whose limits span a full turn or more are unlimited.
        control: ``"torque"``: motors with gear ``max_torque`` and controls in ``[-1, 1]``
            (Reacher-v5's actuators). ``"pose"``: PD position servos whose control in
            ``[-1, 1]`` is the target angle, the joint limits mapped to ``[-1, 1]``, with torque
            ``kp (target - q) - kv qdot`` clamped to ``max_torque``.
        max_torque: the largest joint torque in N m.
        kp, kv: gains of the pose servos (N m / rad, N m s / rad).
        camera_height: height of the ``top`` camera; ``None`` frames the arena with a margin.
    """
    if control not in CONTROLS:
        raise ValueError(f"control must be one of {CONTROLS}, got {control!r}")
    s = arena_scale(arm)
    wall = REACHER_ARENA * s
    if camera_height is None:
        # Field of view 45 degrees; the walls' outer edge plus 10% fills the image.
        camera_height = 1.1 * (wall + 0.02 * s) / math.tan(math.radians(22.5))

    lines = [
        '<mujoco model="planar_reacher">',
        '\t<compiler angle="radian" inertiafromgeom="true"/>',
        "\t<default>",
        '\t\t<joint armature="1" damping="1" limited="true"/>',
        '\t\t<geom contype="0" friction="1 0.1 0.1" rgba="0.7 0.7 0 1"/>',
        "\t</default>",
        '\t<option gravity="0 0 -9.81" integrator="RK4" timestep="0.01"/>',
        "\t<worldbody>",
        f'\t\t<camera name="top" pos="0 0 {_f(camera_height)}" xyaxes="1 0 0 0 1 0" fovy="45"/>',
        f'\t\t<geom conaffinity="0" contype="0" name="ground" pos="0 0 0" '
        f'rgba="0.9 0.9 0.9 1" size="{_f(s)} {_f(s)} 10" type="plane"/>',
    ]
    r = _f(0.02 * s)
    w, m = _f(wall), _f(-wall)
    for name, a, b in (
        ("sideS", (m, m), (w, m)),
        ("sideE", (w, m), (w, w)),
        ("sideN", (m, w), (w, w)),
        ("sideW", (m, m), (m, w)),
    ):
        lines.append(
            f'\t\t<geom conaffinity="0" fromto="{a[0]} {a[1]} .01 {b[0]} {b[1]} .01" '
            f'name="{name}" rgba="0.9 0.4 0.6 1" size="{r}" type="capsule"/>'
        )
    lines.append(
        '\t\t<geom conaffinity="0" contype="0" fromto="0 0 0 0 0 0.02" name="root" '
        f'rgba="0.9 0.4 0.6 1" size="{_f(0.011 * s)}" type="cylinder"/>'
    )

    indent = "\t\t"
    parent_length = None
    for i, (length, (low, high)) in enumerate(zip(arm.link_lengths, arm.joint_limits, strict=True)):
        pos = "0 0 .01" if parent_length is None else f"{_f(parent_length)} 0 0"
        if high - low >= 2 * math.pi:
            joint_range = 'limited="false"'
        else:
            joint_range = f'limited="true" range="{_f(low)} {_f(high)}"'
        lines += [
            f'{indent}<body name="body{i}" pos="{pos}">',
            f'{indent}\t<joint axis="0 0 1" {joint_range} name="joint{i}" pos="0 0 0" '
            'type="hinge"/>',
            f'{indent}\t<geom fromto="0 0 0 {_f(length)} 0 0" name="link{i}" '
            f'rgba="0.0 0.4 0.6 1" size="{_f(arm.link_radius)}" type="capsule"/>',
        ]
        indent += "\t"
        parent_length = length
    lines += [
        f'{indent}<body name="fingertip" pos="{_f(parent_length + arm.tool_length)} 0 0">',
        f'{indent}\t<geom name="fingertip" pos="0 0 0" rgba="0.0 0.8 0.6 1" '
        f'size="{_f(arm.tool_radius)}" type="sphere"/>',
        f"{indent}</body>",
    ]
    for _ in range(arm.n_joints):
        indent = indent[:-1]
        lines.append(f"{indent}</body>")

    t = _f(0.27 * s)  # the target's slide range, inside the walls
    # reacher.xml's body offset and matching joint refs: qpos is the target's world position,
    # computed with the same rounding as there.
    x, y = _f(0.1 * s), _f(-0.1 * s)
    lines += [
        f'\t\t<body name="target" pos="{x} {y} .01">',
        f'\t\t\t<joint armature="0" axis="1 0 0" damping="0" limited="true" name="target_x" '
        f'pos="0 0 0" range="-{t} {t}" ref="{x}" stiffness="0" type="slide"/>',
        f'\t\t\t<joint armature="0" axis="0 1 0" damping="0" limited="true" name="target_y" '
        f'pos="0 0 0" range="-{t} {t}" ref="{y}" stiffness="0" type="slide"/>',
        '\t\t\t<geom conaffinity="0" contype="0" name="target" pos="0 0 0" '
        f'rgba="0.9 0.2 0.2 1" size="{_f(0.009 * s)}" type="sphere"/>',
        "\t\t</body>",
        "\t</worldbody>",
        "\t<actuator>",
    ]
    mids, halves = arm.pose_center.tolist(), arm.pose_half_range.tolist()
    for i, (mid, half) in enumerate(zip(mids, halves, strict=True)):
        if control == "torque":
            lines.append(
                f'\t\t<motor ctrllimited="true" ctrlrange="-1.0 1.0" gear="{_f(max_torque)}" '
                f'joint="joint{i}"/>'
            )
        else:
            # force = kp * (mid + half * ctrl - q) - kv * qdot: the control is the normalized
            # target pose (ArmSpec.denormalize in MuJoCo's affine form), so step() passes the
            # action through without arithmetic.
            lines.append(
                f'\t\t<general ctrllimited="true" ctrlrange="-1.0 1.0" joint="joint{i}" '
                f'gaintype="fixed" gainprm="{_f(kp * half)}" biastype="affine" '
                f'biasprm="{_f(kp * mid)} {_f(-kp)} {_f(-kv)}" forcelimited="true" '
                f'forcerange="{_f(-max_torque)} {_f(max_torque)}"/>'
            )
    lines += ["\t</actuator>", "</mujoco>", ""]
    return "\n".join(lines)
