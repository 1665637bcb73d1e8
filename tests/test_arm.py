import math
import warnings

import numpy as np
import pytest

from coachgan_envs.arm import ArmSpec


def loop_fk(arm: ArmSpec, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Forward kinematics written the slow, obvious way."""
    x, y = arm.base
    angle = 0.0
    for length, qi in zip(arm.link_lengths, q, strict=True):
        angle += qi
        x, y = x + length * math.cos(angle), y + length * math.sin(angle)
    centre = (
        x + 0.5 * arm.tool_length * math.cos(angle),
        y + 0.5 * arm.tool_length * math.sin(angle),
    )
    return np.array([x, y]), np.array(centre)


@pytest.mark.parametrize("n_joints", [1, 3, 4, 5, 6])
def test_forward_kinematics_matches_a_plain_loop(n_joints):
    arm = ArmSpec.default(n_joints)
    rng = np.random.default_rng(n_joints)
    poses = arm.sample_poses(rng, 50)
    kin = arm.forward_kinematics(poses)
    assert kin.joints.shape == (50, n_joints + 1, 2)
    assert kin.tool_center.shape == (50, 2)
    for q, effector, centre in zip(poses, kin.effector, kin.tool_center, strict=True):
        want_effector, want_centre = loop_fk(arm, q)
        np.testing.assert_allclose(effector, want_effector, atol=1e-12)
        np.testing.assert_allclose(centre, want_centre, atol=1e-12)
    np.testing.assert_allclose(
        np.linalg.norm(kin.tool_tip - kin.effector, axis=-1), arm.tool_length, atol=1e-12
    )


def test_forward_kinematics_keeps_any_batch_shape():
    arm = ArmSpec.default(4)
    q = arm.sample_poses(np.random.default_rng(0), 12).reshape(3, 4, 4)
    kin = arm.forward_kinematics(q)
    assert kin.joints.shape == (3, 4, 5, 2)
    np.testing.assert_array_equal(
        kin.tool_center[1, 2], arm.forward_kinematics(q[1, 2]).tool_center
    )


def test_straight_up_pose_reaches_total_length():
    arm = ArmSpec(link_lengths=(0.5, 0.4, 0.3), tool_length=0.2, base=(1.0, 0.0))
    kin = arm.forward_kinematics([math.pi / 2, 0.0, 0.0])
    np.testing.assert_allclose(kin.tool_tip, [1.0, 1.4], atol=1e-12)
    np.testing.assert_allclose(kin.tool_center, [1.0, 1.3], atol=1e-12)
    assert arm.reach == pytest.approx(1.4)


def test_normalize_round_trip_and_limits():
    arm = ArmSpec.default(5)
    q = arm.sample_poses(np.random.default_rng(1), 20)
    a = arm.normalize(q)
    assert np.all(a >= -1) and np.all(a <= 1)
    np.testing.assert_allclose(arm.denormalize(a), q, atol=1e-12)
    np.testing.assert_allclose(arm.denormalize(np.zeros(5)), arm.limits_array.mean(axis=1))
    np.testing.assert_array_equal(arm.pose_center, arm.limits_array.mean(axis=1))
    np.testing.assert_allclose(arm.denormalize(np.ones(5)) - arm.pose_center, arm.pose_half_range)


def test_dict_round_trip():
    arm = ArmSpec(link_lengths=(0.6, 0.5), tool_length=0.25, joint_limits=((0, 3), (-1, 1)))
    again = ArmSpec.from_dict(arm.to_dict())
    assert again == arm


def test_dicts_saved_with_the_old_tool_keys_load_silently():
    # What to_dict wrote before the tool was named, as ISV datasets and model files hold it.
    old = {
        "n_joints": 2,
        "link_lengths": [0.6, 0.5],
        "bat_length": 0.25,
        "base": [2.5, 0.0],
        "joint_limits": [[0.0, 3.0], [-1.0, 1.0]],
        "link_radius": 0.02,
        "bat_radius": 0.03,
    }
    arm = ArmSpec(
        link_lengths=(0.6, 0.5),
        tool_length=0.25,
        joint_limits=((0, 3), (-1, 1)),
        tool_radius=0.03,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert ArmSpec.from_dict(old) == arm


def test_old_tool_names_are_deprecated_aliases():
    with pytest.warns(DeprecationWarning, match=r"ArmSpec\(bat_length=...\) is deprecated"):
        old = ArmSpec(link_lengths=(0.6, 0.5), bat_length=0.25, bat_radius=0.03)
    arm = ArmSpec(link_lengths=(0.6, 0.5), tool_length=0.25, tool_radius=0.03)
    assert old == arm
    q = np.array([0.3, -0.4])
    kin = arm.forward_kinematics(q)
    for alias, value, want in [
        ("ArmSpec.bat_length", lambda: arm.bat_length, arm.tool_length),
        ("ArmSpec.bat_radius", lambda: arm.bat_radius, arm.tool_radius),
        ("ArmSpec.bat_position", lambda: arm.bat_position(q), arm.tool_position(q)),
        ("ArmKinematics.bat_center", lambda: kin.bat_center, kin.tool_center),
        ("ArmKinematics.bat_tip", lambda: kin.bat_tip, kin.tool_tip),
    ]:
        with pytest.warns(DeprecationWarning, match=alias):
            np.testing.assert_array_equal(value(), want)
    np.testing.assert_array_equal(arm.tool_position(q), kin.tool_center)
    with pytest.raises(TypeError, match="tool_length or its deprecated name bat_length"):
        ArmSpec(link_lengths=(0.5,), tool_length=0.2, bat_length=0.2)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"link_lengths": ()}, "link_lengths"),
        ({"link_lengths": (0.5, 0.0)}, "link_lengths"),
        ({"link_lengths": (0.5, -1.0)}, "link_lengths"),
        ({"link_lengths": (0.5, float("nan"))}, "link_lengths"),
        ({"link_lengths": (0.5, float("inf"))}, "link_lengths"),
        ({"link_lengths": (0.5,), "tool_length": 0.0}, "tool_length"),
        ({"link_lengths": (0.5,), "tool_length": float("nan")}, "tool_length"),
        ({"link_lengths": (0.5,), "link_radius": -0.1}, "link_radius"),
        ({"link_lengths": (0.5,), "tool_radius": 0}, "tool_radius"),
        ({"link_lengths": (0.5,), "base": (0.0,)}, "base"),
        ({"link_lengths": (0.5,), "base": (0.0, float("inf"))}, "base"),
        ({"link_lengths": (0.5, 0.5), "joint_limits": ((0, 1),)}, "joint_limits"),
        ({"link_lengths": (0.5, 0.5), "joint_limits": ((0, 1), (1, 1))}, "joint_limits"),
        ({"link_lengths": (0.5, 0.5), "joint_limits": ((0, 1), (2, 1))}, "joint_limits"),
        ({"link_lengths": (0.5,), "joint_limits": ((0, float("nan")),)}, "joint_limits"),
    ],
)
def test_invalid_specs_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        ArmSpec(**kwargs)


@pytest.mark.parametrize("n_joints", [0, -2, 2.5, True])
def test_default_rejects_bad_joint_counts(n_joints):
    with pytest.raises(ValueError, match="n_joints"):
        ArmSpec.default(n_joints)


def test_fk_rejects_wrong_pose_shape():
    with pytest.raises(ValueError, match=r"q must have shape \(\.\.\., 4\)"):
        ArmSpec.default(4).forward_kinematics(np.zeros(3))
