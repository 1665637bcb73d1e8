import json
import math

import mujoco
import numpy as np
import pytest
import torch

from coachgan_envs.arm3d import (
    MJCF_TOOL_SITE,
    PUSHER_JOINTS,
    PUSHER_TOOL_BODY,
    SHIPPED_ARMS,
    Arm3DSpec,
    pusher_arm,
    pusher_xml_path,
    quat_to_matrix,
    shipped_arm,
)
from coachgan_sb3.coachgan import AnalyticFK3D
from coachgan_sb3.serialization import load_module, save_module

N_POSES = 100
TOL = 1e-6  # metres, against MuJoCo (float64)


class Chain:
    """An arm and the MuJoCo model it came from, posed through the chain's qpos entries only."""

    def __init__(self, arm, model, joints, tool_site=None, tool_body=None, tool_point="xpos"):
        self.arm, self.model = arm, model
        self.data = mujoco.MjData(model)
        self.joint_ids = [model.joint(name).id for name in joints]
        self.qpos_adr = model.jnt_qposadr[self.joint_ids]
        self.tool_site, self.tool_body, self.tool_point = tool_site, tool_body, tool_point

    def pose(self, q):
        """MuJoCo's joint anchors, joint axes, tool point and tool frame at pose ``q``."""
        self.data.qpos[:] = self.model.qpos0
        self.data.qpos[self.qpos_adr] = q
        mujoco.mj_kinematics(self.model, self.data)
        if self.tool_site is not None:
            site = self.data.site(self.tool_site)
            tool, frame = site.xpos, site.xmat
        else:
            body = self.data.body(self.tool_body)
            tool, frame = getattr(body, self.tool_point), body.xmat
        return (
            self.data.xanchor[self.joint_ids].copy(),
            self.data.xaxis[self.joint_ids].copy(),
            tool.copy(),
            frame.reshape(3, 3).copy(),
        )

    def mujoco_fk(self, poses):
        return [np.stack(v) for v in zip(*(self.pose(q) for q in poses), strict=True)]


def generated_chain(arm):
    model = mujoco.MjModel.from_xml_string(arm.to_mjcf())
    return Chain(arm, model, arm.mjcf_joint_names, tool_site=MJCF_TOOL_SITE)


def pusher_model():
    return mujoco.MjModel.from_xml_path(str(pusher_xml_path()))


def shipped_chain(name):
    arm = shipped_arm(name)
    if name == "pusher":
        return Chain(arm, pusher_model(), PUSHER_JOINTS, tool_body=PUSHER_TOOL_BODY)
    return generated_chain(arm)


def random_arm(seed, n=5):
    """An arm with every feature set: rotated bodies, off-origin hinges, odd axes, a rotated base
    and tool."""
    rng = np.random.default_rng(seed)
    low = rng.uniform(-2.5, 0.0, n)
    return Arm3DSpec(
        offsets=rng.normal(0.0, 0.2, (n, 3)),
        axes=rng.normal(size=(n, 3)),
        rotations=rng.normal(size=(n, 4)),
        anchors=rng.normal(0.0, 0.05, (n, 3)),
        joint_limits=np.stack([low, low + rng.uniform(0.5, 3.0, n)], axis=1),
        base_position=rng.normal(size=3),
        base_rotation=rng.normal(size=4),
        tool_offset=rng.normal(0.0, 0.2, 3),
        tool_rotation=rng.normal(size=4),
    )


def max_error(a, b):
    return float(np.max(np.linalg.norm(np.asarray(a) - np.asarray(b), axis=-1)))


def assert_fk_matches_mujoco(arm, truth, poses):
    """``arm``'s numpy FK of ``poses`` against MuJoCo's ``truth`` (``Chain.mujoco_fk``): tool,
    joint anchors, axes and tool frame within ``TOL``; returns the FK."""
    anchors, axes, tool, frame = truth
    kin = arm.forward_kinematics(poses)
    assert max_error(kin.tool_position, tool) <= TOL
    assert max_error(kin.joints, anchors) <= TOL
    assert max_error(kin.axes, axes) <= TOL
    np.testing.assert_allclose(kin.tool_rotation, frame, atol=TOL)
    return kin


@pytest.fixture(scope="module", params=SHIPPED_ARMS)
def chain(request):
    return shipped_chain(request.param)


@pytest.fixture(scope="module")
def poses_and_truth(chain):
    poses = chain.arm.sample_poses(np.random.default_rng(7), N_POSES)
    return poses, chain.mujoco_fk(poses)


# --- shipped arms against MuJoCo -----------------------------------------------------------------


def test_shipped_arms_are_what_they_say():
    arms = {name: shipped_arm(name) for name in SHIPPED_ARMS}
    assert [arms[name].n_joints for name in SHIPPED_ARMS] == [4, 6, 7]
    assert arms["arm4"].axes[0] == arms["arm6"].axes[0] == (0.0, 0.0, 1.0)  # a yaw base
    assert arms["arm4"].axes != arms["arm6"].axes[:4]
    assert arms["arm4"].reach != pytest.approx(arms["arm6"].reach)
    # Pusher-v5's limits are read from its XML.
    np.testing.assert_allclose(arms["pusher"].joint_limits[0], (-2.2854, 1.714602))
    np.testing.assert_allclose(arms["pusher"].joint_limits[3], (-2.3213, 0.0))
    np.testing.assert_allclose(arms["pusher"].base_position, (0.0, 0.0, 0.0))


def test_numpy_fk_matches_mujoco(chain, poses_and_truth):
    poses, truth = poses_and_truth
    kin = assert_fk_matches_mujoco(chain.arm, truth, poses)
    assert kin.joints.shape == (N_POSES, chain.arm.n_joints, 3)
    assert kin.tool_position.shape == (N_POSES, 3)
    assert kin.tool_rotation.shape == (N_POSES, 3, 3)
    np.testing.assert_array_equal(chain.arm.tool_position(poses), kin.tool_position)
    # The poses move the tool: the check is not of a point that stays put.
    assert np.ptp(truth[2], axis=0).max() > 0.1


def test_torch_fk_matches_mujoco_in_float64(chain, poses_and_truth):
    poses, (anchors, _, tool, frame) = poses_and_truth
    fk = AnalyticFK3D(chain.arm)
    q = torch.as_tensor(poses, dtype=torch.float64)
    joints, tool_t, frame_t = fk.kinematics(q)
    out = fk(None, q)
    assert out.dtype == torch.float64 and out.shape == (N_POSES, 3)
    assert max_error(out.numpy(), tool) <= TOL
    assert max_error(joints.numpy(), anchors) <= TOL
    np.testing.assert_allclose(frame_t.numpy(), frame, atol=TOL)
    np.testing.assert_allclose(out.numpy(), chain.arm.tool_position(poses), atol=1e-12)


def test_torch_fk_works_in_float32_and_any_batch_shape(chain):
    arm = chain.arm
    poses = arm.sample_poses(np.random.default_rng(1), 24)
    fk = AnalyticFK3D(arm)
    out = fk(torch.zeros(24, 2), torch.as_tensor(poses, dtype=torch.float32))
    assert out.dtype == torch.float32
    np.testing.assert_allclose(out.numpy(), arm.tool_position(poses), atol=1e-5)
    q = torch.as_tensor(poses.reshape(2, 3, 4, arm.n_joints))
    np.testing.assert_allclose(
        fk(None, q).numpy(), arm.tool_position(poses).reshape(2, 3, 4, 3), atol=1e-12
    )
    np.testing.assert_allclose(fk(None, q[0, 0, 0]).numpy(), arm.tool_position(poses[0]))


def test_torch_fk_gradients_match_finite_differences(chain):
    arm = chain.arm
    fk = AnalyticFK3D(arm)
    q = torch.as_tensor(arm.sample_poses(np.random.default_rng(2), 4), dtype=torch.float64)
    q.requires_grad_(True)
    assert torch.autograd.gradcheck(lambda x: fk(None, x), (q,), eps=1e-6, atol=1e-7)
    # float32, as a student trains: finite gradients.
    q32 = q.detach().float().requires_grad_(True)
    fk(None, q32).square().sum().backward()
    assert q32.grad is not None and torch.isfinite(q32.grad).all()


def test_fk_module_save_load_round_trip(chain, tmp_path):
    fk = AnalyticFK3D(chain.arm)
    path = save_module(fk, tmp_path / "fk3d.pt")
    loaded = load_module(path)
    assert isinstance(loaded, AnalyticFK3D)
    assert loaded.arm == chain.arm
    q = torch.as_tensor(chain.arm.sample_poses(np.random.default_rng(3), 16))
    assert torch.equal(loaded(None, q), fk(None, q))
    assert torch.equal(loaded(None, q.float()), fk(None, q.float()))


def test_from_mujoco_of_to_mjcf_gives_the_same_arm(chain):
    arm = chain.arm
    model = mujoco.MjModel.from_xml_string(arm.to_mjcf())
    back = Arm3DSpec.from_mujoco(model, arm.mjcf_joint_names, tool_site=MJCF_TOOL_SITE)
    for field, value in arm.to_dict().items():
        np.testing.assert_allclose(back.to_dict()[field], value, atol=1e-12, err_msg=field)
    poses = arm.sample_poses(np.random.default_rng(4), N_POSES)
    kin, kin_back = arm.forward_kinematics(poses), back.forward_kinematics(poses)
    assert max_error(kin_back.tool_position, kin.tool_position) <= 1e-12
    assert max_error(kin_back.joints, kin.joints) <= 1e-12


def test_to_mjcf_simulates_with_servos(chain):
    arm = chain.arm
    model = mujoco.MjModel.from_xml_string(arm.to_mjcf(kp=50.0))
    assert model.nu == model.njnt == arm.n_joints
    data = mujoco.MjData(model)
    target = arm.pose_center + 0.3 * arm.pose_half_range
    data.ctrl[:] = target
    for _ in range(200):
        mujoco.mj_step(model, data)
    assert np.all(np.isfinite(data.qpos))
    assert np.abs(data.qpos - target).max() < np.abs(target).max()  # moving toward the target


# --- arms with every feature -------------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rotated_off_centre_arm_matches_mujoco(seed):
    arm = random_arm(seed)
    chain = generated_chain(arm)
    poses = arm.sample_poses(np.random.default_rng(seed), N_POSES)
    truth = chain.mujoco_fk(poses)
    kin = assert_fk_matches_mujoco(arm, truth, poses)
    out = AnalyticFK3D(arm)(None, torch.as_tensor(poses))
    assert max_error(out.numpy(), truth[2]) <= TOL
    # Read back from its model: the same arm.
    back = Arm3DSpec.from_mujoco(chain.model, arm.mjcf_joint_names, tool_site=MJCF_TOOL_SITE)
    assert max_error(back.tool_position(poses), kin.tool_position) <= 1e-12


#: A model with what from_mujoco folds away: a moving parent (held at qpos0), bodies without
#: joints inside the chain, two hinges on one body, an off-origin hinge, hinges with a ``ref``,
#: an unlimited hinge, angles in degrees and the tool on a rotated site of a body below the last
#: joint's.
TRICKY_XML = """
<mujoco>
  <compiler angle="degree" autolimits="true"/>
  <worldbody>
    <body name="cart" pos="0.1 0.2 0.3" euler="0 0 30">
      <joint name="rail" type="slide" axis="1 0 0" ref="0.4"/>
      <joint name="tilt" type="hinge" axis="0 1 0"/>
      <geom type="box" size=".1 .1 .1"/>
      <body name="spacer" pos="0 0 0.1" euler="10 0 0">
        <geom type="sphere" size=".05"/>
        <body name="shoulder" pos="0 0 0.05" quat="0.9 0.1 0.2 0.3">
          <joint name="yaw" axis="0 0 1"/>
          <joint name="pitch" axis="0 1 0" pos="0.02 0 0.03" range="-90 60" ref="20"/>
          <geom type="capsule" fromto="0 0 0 0.3 0 0" size=".03"/>
          <body name="fixed" pos="0.3 0 0" euler="0 20 0">
            <body name="elbow" pos="0.05 0 0">
              <joint name="elbow" axis="1 1 0" pos="0 0.01 0" range="-120 0" ref="-45"/>
              <geom type="capsule" fromto="0 0 0 0.25 0 0" size=".02"/>
              <body name="hand" pos="0.25 0 0" euler="5 6 7">
                <geom type="sphere" size=".02"/>
                <site name="tip" pos="0.05 0.01 0" euler="0 0 90"/>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="side">
        <joint name="side_hinge" axis="1 0 0"/>
        <geom type="sphere" size=".02"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""
TRICKY_JOINTS = ("yaw", "pitch", "elbow")


def tricky_model():
    return mujoco.MjModel.from_xml_string(TRICKY_XML)


def test_from_mujoco_folds_fixed_bodies_refs_and_moving_parents():
    model = tricky_model()
    arm = Arm3DSpec.from_mujoco(model, TRICKY_JOINTS, tool_site="tip")
    assert arm.n_joints == 3
    np.testing.assert_allclose(arm.joint_limits[0], (-math.pi, math.pi))
    np.testing.assert_allclose(arm.joint_limits[1], np.radians([-90, 60]))
    np.testing.assert_allclose(arm.joint_limits[2], np.radians([-120, 0]))
    chain = Chain(arm, model, TRICKY_JOINTS, tool_site="tip")
    poses = arm.sample_poses(np.random.default_rng(5), N_POSES)
    assert_fk_matches_mujoco(arm, chain.mujoco_fk(poses), poses)
    # The base is the pose at qpos0 of the first joint's parent body, spacer: at qpos0 the
    # rail and the tilt hinge (ref 0.4 and 0) do not move the cart.
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    np.testing.assert_allclose(arm.base_position, data.body("spacer").xpos, atol=1e-12)
    np.testing.assert_allclose(arm.base_rotation, data.body("spacer").xquat, atol=1e-12)
    np.testing.assert_allclose(arm.base_position, (0.1, 0.2, 0.4), atol=1e-12)


def test_pusher_tool_between_the_fingers_matches_mujoco():
    """The tool point 0.1 m beyond the wrist, at tips_arm's centre of mass (between the two
    finger tips), where the wrist flex moves it too."""
    arm = pusher_arm(tool_offset=(0.1, 0.0, 0.0))
    chain = Chain(
        arm, pusher_model(), PUSHER_JOINTS, tool_body=PUSHER_TOOL_BODY, tool_point="xipos"
    )
    poses = arm.sample_poses(np.random.default_rng(6), N_POSES)
    _, _, tool, _ = chain.mujoco_fk(poses)
    assert max_error(arm.tool_position(poses), tool) <= TOL
    assert max_error(AnalyticFK3D(arm)(None, torch.as_tensor(poses)).numpy(), tool) <= TOL
    # The wrist flex moves this point but not the body origin (Pusher-v5's fingertip).
    q = arm.pose_center
    q2 = q.copy()
    q2[PUSHER_JOINTS.index("r_wrist_flex_joint")] += 0.5
    assert np.linalg.norm(arm.tool_position(q2) - arm.tool_position(q)) > 0.01
    origin = pusher_arm()
    np.testing.assert_allclose(origin.tool_position(q2), origin.tool_position(q), atol=1e-12)


# --- the pose protocol and other methods --------------------------------------------------------


def test_pose_protocol_mirrors_arm_spec():
    arm = shipped_arm("arm6")
    rng = np.random.default_rng(0)
    poses = arm.sample_poses(rng, 200)
    lim = arm.limits_array
    assert poses.shape == (200, 6) and lim.shape == (6, 2)
    assert np.all((poses >= lim[:, 0]) & (poses <= lim[:, 1]))
    a = arm.normalize(poses)
    assert np.all(np.abs(a) <= 1.0)
    np.testing.assert_allclose(arm.denormalize(a), poses, atol=1e-12)
    np.testing.assert_allclose(arm.denormalize(np.zeros(6)), arm.pose_center)
    np.testing.assert_allclose(arm.denormalize(np.ones(6)), lim[:, 1])
    np.testing.assert_allclose(arm.pose_half_range, 0.5 * (lim[:, 1] - lim[:, 0]))
    np.testing.assert_array_equal(arm.clip(lim[:, 1] + 1.0), lim[:, 1])
    np.testing.assert_array_equal(arm.clip(lim[:, 0] - 1.0), lim[:, 0])


@pytest.mark.parametrize("name", [*SHIPPED_ARMS, "random"])
def test_reach_bounds_the_tool_distance(name):
    arm = random_arm(9) if name == "random" else shipped_arm(name)
    poses = arm.sample_poses(np.random.default_rng(0), 2000)
    distance = np.linalg.norm(arm.tool_position(poses) - arm.first_joint_position, axis=-1)
    assert distance.max() <= arm.reach + 1e-12
    assert distance.max() > 0.5 * arm.reach


def test_dict_round_trip_is_json_and_equal():
    for arm in (random_arm(3), shipped_arm("pusher")):
        data = json.loads(json.dumps(arm.to_dict()))
        assert data["n_joints"] == arm.n_joints
        assert Arm3DSpec.from_dict(data) == arm


def test_constructor_normalises_axes_and_quaternions():
    arm = Arm3DSpec(
        offsets=[(0, 0, 0), (0, 0, 1)],
        axes=[(0, 0, 2), (3, 4, 0)],
        rotations=[(2, 0, 0, 0), (1, 1, 0, 0)],
    )
    assert arm.axes == ((0.0, 0.0, 1.0), (0.6, 0.8, 0.0))
    np.testing.assert_allclose(arm.rotations[1], (math.sqrt(0.5), math.sqrt(0.5), 0, 0))
    assert arm.anchors == ((0.0, 0.0, 0.0),) * 2
    assert arm.joint_limits == ((-math.pi, math.pi),) * 2
    np.testing.assert_allclose(quat_to_matrix(arm.rotations[0]), np.eye(3))


def test_generated_arm_layout():
    arm = Arm3DSpec.generated(4, link_lengths=(0.3, 0.4, 0.2, 0.1))
    assert arm.axes == ((0, 0, 1), (0, 1, 0), (1, 0, 0), (0, 1, 0))  # "zyxy"
    kin = arm.forward_kinematics(np.zeros(4))
    np.testing.assert_allclose(kin.joints, [[0, 0, 0], [0, 0, 0.3], [0.4, 0, 0.3], [0.6, 0, 0.3]])
    np.testing.assert_allclose(kin.tool_position, [0.7, 0, 0.3], atol=1e-15)
    # A quarter turn of the yaw swings the arm to +y.
    np.testing.assert_allclose(
        arm.tool_position([math.pi / 2, 0, 0, 0]), [0.0, 0.7, 0.3], atol=1e-12
    )
    assert arm.reach == pytest.approx(1.0)  # from joint 0, the column included


# --- bad inputs --------------------------------------------------------------------------------

GOOD = {"offsets": [(0, 0, 0), (0, 0, 1)], "axes": [(0, 0, 1), (0, 1, 0)]}


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"offsets": [], "axes": []}, "offsets must hold at least one joint"),
        ({"offsets": 3.0}, "offsets must be"),
        ({"offsets": [(0, 0), (0, 1)]}, r"offsets must be .*shape \(2, 3\)"),
        ({"offsets": [(0, 0, 0), (0, 0, float("nan"))]}, "offsets must be finite"),
        ({"axes": [(0, 0, 1)]}, r"axes must be .*shape \(2, 3\)"),
        ({"axes": [(0, 0, 1), (0, 0, 0)]}, r"axes\[1\] must be a non-zero axis"),
        ({"rotations": [(1, 0, 0, 0), (0, 0, 0, 0)]}, r"rotations\[1\] must be a non-zero"),
        ({"rotations": [(1, 0, 0), (1, 0, 0)]}, "rotations must be"),
        ({"anchors": [(0, 0, 0)]}, "anchors must be"),
        ({"joint_limits": [(0, 1)]}, r"joint_limits must be .*shape \(2, 2\)"),
        ({"joint_limits": [(0, 1), (1, 1)]}, "joint_limits must satisfy low < high.*joint 1"),
        ({"joint_limits": [(0, 1), (0, float("inf"))]}, "joint_limits must be finite"),
        ({"base_position": (0, 0)}, "base_position must be"),
        ({"base_rotation": (0, 0, 0, 0)}, "base_rotation must be a non-zero quaternion"),
        ({"tool_offset": ("a", 0, 0)}, "tool_offset must be"),
        ({"tool_rotation": (1, 0, 0, float("nan"))}, "tool_rotation must be finite"),
    ],
)
def test_bad_arm_fields_raise_naming_the_field(changes, match):
    with pytest.raises(ValueError, match=match):
        Arm3DSpec(**{**GOOD, **changes})


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n_joints": 1}, "n_joints must be an integer >= 2"),
        ({"n_joints": 3.0}, "n_joints must be an integer"),
        ({"n_joints": 3, "link_lengths": (0.1, 0.2)}, "link_lengths must be 3 lengths"),
        ({"n_joints": 3, "link_lengths": (0.1, -0.2, 0.1)}, "link_lengths must all be >= 0"),
        ({"n_joints": 3, "axes": "zyw"}, "axes must be a string of 3 letters"),
        ({"n_joints": 3, "axes": "zy"}, "axes must be a string of 3 letters"),
        ({"n_joints": 2, "joint_limits": [(0, 1), (2, 1)]}, "joint_limits must satisfy"),
    ],
)
def test_bad_generated_arguments_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Arm3DSpec.generated(**kwargs)


@pytest.mark.parametrize(
    ("joints", "tool", "match"),
    [
        (TRICKY_JOINTS, {"tool_site": "nope"}, "tool_site: the model has no site named 'nope'"),
        (TRICKY_JOINTS, {"tool_body": "nope"}, "tool_body: the model has no body named 'nope'"),
        (TRICKY_JOINTS, {}, "give exactly one of tool_site and tool_body"),
        (TRICKY_JOINTS, {"tool_site": "tip", "tool_body": "hand"}, "give exactly one of"),
        (("yaw", "wrist", "elbow"), {"tool_site": "tip"}, r"joints\[1\]: the model has no joint"),
        (("rail", "tilt", *TRICKY_JOINTS), {"tool_site": "tip"}, "'rail' is a slide joint"),
        ((), {"tool_site": "tip"}, "joints must be a non-empty sequence"),
        ("yaw", {"tool_site": "tip"}, "joints must be a non-empty sequence"),
        (("yaw", "yaw"), {"tool_site": "tip"}, "joints must not repeat a name"),
        (("yaw", "elbow"), {"tool_site": "tip"}, r"missing \['pitch'\]"),
        (("yaw", "pitch"), {"tool_site": "tip"}, r"missing \['elbow'\]"),
        (("pitch", "yaw", "elbow"), {"tool_site": "tip"}, "must be in kinematic order"),
        (("elbow", "pitch", "yaw"), {"tool_site": "tip"}, "must be in kinematic order"),
        (("side_hinge", *TRICKY_JOINTS), {"tool_site": "tip"}, "not on the chain of bodies"),
        (TRICKY_JOINTS, {"tool_body": "side"}, "not on the chain of bodies"),
        (("tilt", *TRICKY_JOINTS), {"tool_body": "cart"}, r"joints\[1\].*not on the chain"),
    ],
)
def test_bad_from_mujoco_arguments_raise(joints, tool, match):
    with pytest.raises(ValueError, match=match):
        Arm3DSpec.from_mujoco(tricky_model(), joints, **tool)


def test_other_bad_inputs_raise():
    arm = shipped_arm("arm4")
    with pytest.raises(ValueError, match="model must be a mujoco.MjModel"):
        Arm3DSpec.from_mujoco(arm.to_mjcf(), arm.mjcf_joint_names, tool_site="tool")
    with pytest.raises(ValueError, match=r"tool_offset must be"):
        pusher_arm(tool_offset=(0.1, 0.0))
    with pytest.raises(ValueError, match=r"q must have shape \(\.\.\., 4\)"):
        arm.forward_kinematics(np.zeros(3))
    with pytest.raises(ValueError, match=r"q must have shape \(\.\.\., 4\)"):
        arm.tool_position(0.0)
    with pytest.raises(ValueError, match=r"q must have shape \(\.\.\., 4\)"):
        AnalyticFK3D(arm)(None, torch.zeros(2, 5))
    with pytest.raises(ValueError, match="arm must be an Arm3DSpec"):
        AnalyticFK3D(None)
    with pytest.raises(ValueError, match="name must be one of"):
        shipped_arm("arm5")
    with pytest.raises(ValueError, match="link_radius must be > 0"):
        arm.to_mjcf(link_radius=0.0)
    with pytest.raises(ValueError, match="kp must be > 0"):
        arm.to_mjcf(kp=-1.0)
