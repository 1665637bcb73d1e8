"""ArmReach3D-v0: any 3D arm reaches FetchReach's goals in pose control, and hosts a CoachGAN
student."""

import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env as gym_check_env
from helpers import StepCounter
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from coachgan_envs import max_episode_steps
from coachgan_envs.arm3d import SHIPPED_ARMS, Arm3DSpec, shipped_arm
from coachgan_envs.reacher.reach3d import (
    DEFAULT_FIRST_JOINT_POSITION,
    FETCH_INITIAL_GRIPPER_XPOS,
    FETCH_SHOULDER_POSITION,
    FETCH_TARGET_RANGE,
    ArmReach3DEnv,
)
from coachgan_envs.wrappers import FixedInfoKeys
from coachgan_sb3.coachgan import AnalyticFK, AnalyticFK3D, CoachGANStudent, ConditionalWGANGP
from coachgan_sb3.coachgan.protocol import ArmEnv, arm_env_description
from coachgan_sb3.coachgan.transfer import score

torch.set_num_threads(1)

CENTRE = np.array(FETCH_INITIAL_GRIPPER_XPOS)


def make(arm="arm4", **kwargs):
    return gym.make("ArmReach3D-v0", arm=arm, **kwargs)


def ik_distances(arm: Arm3DSpec, goals: np.ndarray, restarts=4, iters=150, seed=0) -> np.ndarray:
    """The tool's distance from each goal after a damped least-squares IK on
    ``arm.tool_position`` from ``restarts`` random poses (the best restart), within the limits."""
    rng = np.random.default_rng(seed)
    targets = np.repeat(goals, restarts, axis=0)
    q = arm.sample_poses(rng, len(targets))
    limits = arm.limits_array
    for _ in range(iters):
        fk = arm.forward_kinematics(q)
        # A hinge moves the tool at axis x (tool - anchor): the columns of the Jacobian
        jac = np.swapaxes(np.cross(fk.axes, fk.tool_position[:, None, :] - fk.joints), 1, 2)
        error = targets - fk.tool_position
        step = np.linalg.solve(jac @ np.swapaxes(jac, 1, 2) + 1e-3 * np.eye(3), error[..., None])
        q = np.clip(q + (np.swapaxes(jac, 1, 2) @ step)[..., 0], limits[:, 0], limits[:, 1])
    distance = np.linalg.norm(targets - arm.tool_position(q), axis=1)
    return distance.reshape(len(goals), restarts).min(axis=1)


# --- registration, spaces, protocol --------------------------------------------------------------


@pytest.mark.parametrize("name", SHIPPED_ARMS)
def test_gym_make_builds_each_shipped_arm_in_fetchreachs_frame(name):
    env = make(name)
    base = env.unwrapped
    n = shipped_arm(name).n_joints
    assert max_episode_steps("ArmReach3D-v0") == 50 and env.spec.max_episode_steps == 50
    assert base.dt == pytest.approx(0.04)  # FetchReach-v4's: 50 steps of 0.04 s
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (n,), np.float32)
    assert env.observation_space.shape == (3 * n + 6,)
    assert base.condition_slice == (2 * n, 2 * n + 3) and base.control == "pose"
    np.testing.assert_array_equal(base.condition_space.low, CENTRE - 0.15)
    np.testing.assert_array_equal(base.condition_space.high, CENTRE + 0.15)
    # The arm is the shipped one translated so that its first joint sits at the default place
    np.testing.assert_allclose(base.arm.first_joint_position, DEFAULT_FIRST_JOINT_POSITION)
    assert base.arm.axes == shipped_arm(name).axes
    assert base.arm.base_rotation == shipped_arm(name).base_rotation
    assert isinstance(base, ArmEnv)
    assert arm_env_description(env).arm is base.arm
    obs, info = env.reset(seed=0)
    np.testing.assert_array_equal(obs[2 * n : 2 * n + 3], base.condition)
    np.testing.assert_array_equal(obs[3 * n + 3 :], info["tool_position"])
    np.testing.assert_allclose(obs[:n], np.cos(info["joint_angles"]))
    np.testing.assert_allclose(obs[n : 2 * n], np.sin(info["joint_angles"]))
    np.testing.assert_allclose(info["tool_position"], base.arm.tool_position(base.joint_angles))
    again = pickle.loads(pickle.dumps(base))
    assert again.arm == base.arm


def test_an_arm3dspec_and_a_placement_of_ones_own():
    arm = Arm3DSpec.generated(3, (0.2, 0.4, 0.4))
    env = ArmReach3DEnv(arm=arm, first_joint_position=(0.9, 0.75, 0.3))
    np.testing.assert_allclose(env.arm.first_joint_position, (0.9, 0.75, 0.3))
    assert env.arm.offsets == arm.offsets and env.n_joints == 3
    env.reset(seed=0)
    env.step(np.zeros(3, np.float32))


@pytest.mark.parametrize("name", SHIPPED_ARMS)
def test_gymnasium_and_sb3_env_checkers_pass(name):
    env = make(name)
    with warnings.catch_warnings():
        # Both checkers warn about the unbounded speeds and positions (as for Reacher-v5).
        warnings.filterwarnings("ignore", message=".*infinity.*")
        gym_check_env(env.unwrapped, skip_render_check=True)  # rendering: see below
        sb3_check_env(env.unwrapped)


def test_same_seed_same_episode():
    def rollout(seed):
        env = make("arm6")
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for t in range(60):  # across the 50-step truncation
            obs, reward, _, truncated, info = env.step(np.full(6, np.sin(t), dtype=np.float32))
            out.append(np.concatenate([obs, [reward, info["distance"]]]))
            if truncated:
                obs, _ = env.reset()
                out.append(obs)
        return out

    a, b, c = rollout(3), rollout(3), rollout(4)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not np.array_equal(a[0], c[0])


# --- physics -------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", SHIPPED_ARMS)
def test_a_held_pose_action_ends_the_episode_on_the_poses_tool_position(name):
    env = make(name)
    arm = env.unwrapped.arm
    rng = np.random.default_rng(1)
    for k in range(8):
        env.reset(seed=k)
        # Random starts, random targets: moves across most of the joints' ranges
        start = arm.sample_poses(rng, 1)[0]
        env.reset(options={"joint_angles": start})
        action = rng.uniform(-1, 1, arm.n_joints).astype(np.float32)
        expected = arm.tool_position(arm.denormalize(action.astype(np.float64)))
        truncated = False
        while not truncated:
            _, _, terminated, truncated, info = env.step(action)
            assert not terminated
        assert np.linalg.norm(info["tool_position"] - expected) < 1e-3
        # The reported tool is the forward kinematics of the reported joint angles
        np.testing.assert_allclose(
            info["tool_position"], arm.tool_position(info["joint_angles"]), atol=1e-6
        )


# --- goals ---------------------------------------------------------------------------------------


def test_goals_are_drawn_in_fetchreachs_goal_box():
    env = make()
    goals = []
    for i in range(400):
        obs, info = env.reset(seed=5 if i == 0 else None)
        goals.append(info["condition"])
    goals = np.array(goals)
    assert np.all(goals >= CENTRE - FETCH_TARGET_RANGE) and np.all(goals <= CENTRE + 0.15)
    # Uniform over the whole box, not a corner of it
    assert np.all(goals.min(axis=0) < CENTRE - 0.13) and np.all(goals.max(axis=0) > CENTRE + 0.13)
    np.testing.assert_allclose(goals.mean(axis=0), CENTRE, atol=0.02)


def test_the_fetchreach_constants_are_fetchreach_v4s():
    robotics = pytest.importorskip("gymnasium_robotics")
    gym.register_envs(robotics)
    try:
        fetch = gym.make("FetchReach-v4")
    except Exception as exc:  # e.g. a MuJoCo its Fetch envs do not support
        pytest.skip(f"FetchReach-v4 cannot be made here: {exc}")
    obs, _ = fetch.reset(seed=0)
    base = fetch.unwrapped
    np.testing.assert_allclose(base.initial_gripper_xpos, FETCH_INITIAL_GRIPPER_XPOS, atol=1e-9)
    assert base.target_range == FETCH_TARGET_RANGE and base.target_offset == 0.0
    assert base.distance_threshold == make().unwrapped.distance_threshold == 0.05
    shoulder = base.data.xanchor[base.model.joint("robot0:shoulder_pan_joint").id]
    np.testing.assert_allclose(shoulder, FETCH_SHOULDER_POSITION, atol=1e-9)
    for _ in range(20):
        goal = fetch.reset()[0]["desired_goal"]
        assert np.all(np.abs(goal - CENTRE) <= FETCH_TARGET_RANGE)
    fetch.close()


@pytest.mark.parametrize("name", SHIPPED_ARMS)
def test_each_shipped_arm_reaches_almost_every_goal_from_its_place(name):
    arm = make(name).unwrapped.arm
    goals = np.random.default_rng(2).uniform(CENTRE - 0.15, CENTRE + 0.15, size=(200, 3))
    distances = ik_distances(arm, goals)
    assert np.mean(distances < 1e-3) >= 0.95
    assert np.all(np.linalg.norm(goals - arm.first_joint_position, axis=1) < arm.reach)


# --- reward, info --------------------------------------------------------------------------------


@pytest.mark.parametrize("reward_type", ["dense", "sparse"])
def test_reaching_a_goal_reports_success_and_the_isv(reward_type):
    env = FixedInfoKeys(make("arm6", reward_type=reward_type))
    base = env.unwrapped
    pose = base.arm.denormalize(np.array([0.3, 0.2, -0.1, 0.4, 0.1, -0.2]))
    goal = base.arm.tool_position(pose) + [0.0, 0.0, 0.03]  # within the 5 cm radius
    _, info = env.reset(seed=0, options={"condition": goal})
    assert info["goal_step"] == -1 and not info["goal_reached"]
    assert np.isnan(info["tool_at_goal"]).all()  # the placeholder
    action = base.arm.normalize(pose).astype(np.float32)
    step = 0
    while True:
        _, reward, _, truncated, info = env.step(action)
        step += 1
        if reward_type == "dense":
            assert reward == -info["distance"]
        else:
            assert reward == (0.0 if info["is_success"] else -1.0)
        if info["goal_step"] < 0:
            assert info["is_success"] == 0.0 and np.isnan(info["goal_joint_angles"]).all()
        if truncated:
            break
    assert step == 50 and info["is_success"] == 1.0 and info["goal_reached"]
    assert info["distance"] == pytest.approx(0.03, abs=1e-4)
    first = info["goal_step"]
    assert 1 < first < 50
    np.testing.assert_allclose(
        info["tool_at_goal"], base.arm.tool_position(info["goal_joint_angles"])
    )
    assert np.linalg.norm(info["tool_at_goal"] - goal) <= 0.05
    np.testing.assert_allclose(info["joint_angles"], pose, atol=1e-5)  # held to the end
    assert set(base.info_placeholders()) == {"tool_at_goal", "goal_joint_angles"}


# --- rendering -----------------------------------------------------------------------------------


def test_rgb_array_render_draws_the_arm_and_the_goal():
    with ArmReach3DEnv(arm="arm4", render_mode="rgb_array", width=240, height=180) as env:
        env.reset(seed=0)
        first = env.render()
        for _ in range(5):
            env.step(np.array([0.5, 0.3, -0.4, 0.2], np.float32))
        frame = env.render()
    assert frame.shape == (180, 240, 3) and frame.dtype == np.uint8
    assert frame.std() > 20  # not blank
    blue = (frame[..., 2].astype(int) - frame[..., 0] > 60).sum()  # the links' colour
    green = (frame[..., 1].astype(int) - frame[..., 0] > 100).sum()  # the goal
    assert blue > 100 and green > 5
    assert not np.array_equal(first, frame)  # the arm moved
    assert env._renderer is None  # closed


# --- argument checks -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"arm": "arm5"}, "arm"),
        ({"arm": 4}, "arm"),
        ({"first_joint_position": (1.0, 0.7)}, "first_joint_position"),
        ({"first_joint_position": (1.0, 0.7, np.nan)}, "first_joint_position"),
        ({"first_joint_position": (-2.0, 0.7, 0.5)}, "first_joint_position"),  # out of reach
        ({"distance_threshold": 0.0}, "distance_threshold"),
        ({"reward_type": "shaped"}, "reward_type"),
        ({"render_mode": "depth_array"}, "render_mode"),
        ({"frame_skip": 0}, "frame_skip"),
        ({"pose_kp": -1.0}, "pose_kp"),
        ({"pose_kv": -1.0}, "pose_kv"),
        ({"reset_noise_scale": -0.1}, "reset_noise_scale"),
        ({"width": 0}, "width"),
    ],
)
def test_bad_arguments_raise_value_error_naming_them(kwargs, name):
    with pytest.raises(ValueError, match=name):
        ArmReach3DEnv(**kwargs)


@pytest.mark.parametrize(
    ("options", "name"),
    [
        ({"target": [1.3, 0.7, 0.5]}, "unknown reset options"),
        ({"condition": [1.3, 0.7]}, "condition"),
        ({"joint_angles": [0.0, 0.0, 0.0, 5.0]}, "joint_angles"),
        ({"joint_velocities": [0.0]}, "joint_velocities"),
    ],
)
def test_bad_reset_options_and_actions_raise(options, name):
    env = ArmReach3DEnv()
    with pytest.raises(ValueError, match=name):
        env.reset(options=options)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be finite"):
        env.step(np.full(4, np.nan))


# --- a CoachGAN student --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def teacher() -> ConditionalWGANGP:
    """A teacher of reaching: fitted on (goal, goal) pairs, the ISV being the tool position."""
    goals = np.random.default_rng(0).uniform(CENTRE - 0.15, CENTRE + 0.15, size=(1000, 3))
    torch.manual_seed(0)
    teacher = ConditionalWGANGP(3, 3, hidden=(64, 64), batch_size=128)
    teacher.fit(goals, goals, n_steps=300)
    return teacher


def test_a_student_learns_to_reach_without_stepping_the_env_and_scores_in_it(teacher):
    env = StepCounter(make("arm6"))
    arm = env.unwrapped.arm
    student = CoachGANStudent(
        "MlpPolicy",
        env,
        teacher=teacher,
        isv_map="analytic",
        seed=0,
        n_conditions=512,
        batch_size=128,
        policy_kwargs={"net_arch": [64, 64]},
    )
    assert isinstance(student.isv_map, AnalyticFK3D) and student.isv_map.arm == arm
    held = np.random.default_rng(1).uniform(CENTRE - 0.15, CENTRE + 0.15, size=(200, 3))

    def miss(s):
        return np.linalg.norm(arm.tool_position(s.sample_poses(held)) - held, axis=1).mean()

    before, before_miss = student.verdict(held), miss(student)
    student.learn(200)
    assert env.steps == 0 and student.num_timesteps == 200
    assert student.verdict(held) > before + 0.5
    assert miss(student) < 0.5 * before_miss

    # score plays each condition's pose in the env: the share the pose's tool lands within 5 cm
    conditions = held[:20]
    fraction = score(student, env, conditions)
    assert env.steps == 20 * 50
    poses = arm.denormalize(arm.normalize(student.sample_poses(conditions)).astype(np.float32))
    within = np.linalg.norm(arm.tool_position(poses) - conditions, axis=1) <= 0.05
    assert 0.0 <= fraction <= 1.0 and fraction == within.mean()
    assert fraction > 0.2, fraction


def test_a_3d_student_saves_loads_and_keeps_to_its_arm(teacher, tmp_path):
    student = CoachGANStudent("MlpPolicy", make("arm4"), teacher=teacher, seed=0)
    student.learn(5)
    student.save(tmp_path / "student.zip")
    loaded = CoachGANStudent.load(tmp_path / "student.zip", env=make("arm4"))
    assert loaded.arm == student.arm and isinstance(loaded.isv_map, AnalyticFK3D)
    goals = CENTRE + np.zeros((4, 3))
    np.testing.assert_array_equal(loaded.sample_poses(goals), student.sample_poses(goals))
    with pytest.raises(ValueError, match="the env's arm differs from the student's"):
        loaded.set_env(make("arm6"))
    planar = AnalyticFK(gym.make("PlanarReacher-v0", control="pose").unwrapped.arm)
    with pytest.raises(ValueError, match="built for another arm"):
        CoachGANStudent("MlpPolicy", make("arm4"), teacher=teacher, isv_map=planar)
