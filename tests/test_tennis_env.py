import math
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import coachgan_envs  # noqa: F401  (registers the ids)
from coachgan_envs import Tennis2DEnv, max_episode_steps
from coachgan_envs.tennis.env import condition_from_observation
from coachgan_envs.tennis.solver import find_intercepting_poses


def run_episode(env: gym.Env, seed: int, actions_seed: int | None = None):
    """Observations, rewards and the last info of one episode with seeded random actions."""
    obs, info = env.reset(seed=seed)
    rng = np.random.default_rng(seed if actions_seed is None else actions_seed)
    observations, rewards = [obs], []
    while True:
        action = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        obs, reward, terminated, truncated, info = env.step(action)
        observations.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            return np.array(observations), np.array(rewards), info


def as_action(env: Tennis2DEnv, pose):
    """The float32 pose action for ``pose`` and the pose it really commands."""
    action = env.arm.normalize(pose).astype(np.float32)
    return action, env.arm.clip(env.arm.denormalize(action))


def held_pose_episode(env: Tennis2DEnv, condition, pose):
    """Fly one ball at an arm held still in ``pose`` (pose control); return the last info."""
    action, pose = as_action(env, pose)
    env.reset(seed=0, options={"condition": condition, "joint_angles": pose})
    for _ in range(max_episode_steps(env)):
        _, _, terminated, _, info = env.step(action)
        if terminated:
            break
    return info


def test_registered_ids_build_the_env():
    for env_id in ("Tennis2D-v0", "coachgan_envs:Tennis2D-v0"):
        env = gym.make(env_id, n_joints=5)
        assert isinstance(env.unwrapped, Tennis2DEnv)
        assert env.unwrapped.arm.n_joints == 5
        assert env.spec.max_episode_steps == 150
        assert max_episode_steps(env) == max_episode_steps(env.unwrapped) == 150
    assert max_episode_steps("Tennis2D-v0") == max_episode_steps(Tennis2DEnv()) == 150
    assert max_episode_steps(gym.make("Tennis2D-v0", max_episode_steps=20)) == 20


@pytest.mark.parametrize("n_joints", [3, 4, 5, 6])
@pytest.mark.parametrize("control", ["velocity", "pose"])
def test_gymnasium_and_sb3_checkers_pass(n_joints, control):
    env = gym.make("Tennis2D-v0", n_joints=n_joints, control=control)
    check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env, warn=True)
    assert env.observation_space.shape == (3 * n_joints + 9,)
    assert env.action_space.shape == (n_joints,)


def test_observation_layout():
    env = Tennis2DEnv(n_joints=4)
    obs, info = env.reset(seed=1)
    n = 4
    q, c = env.joint_angles, env.condition
    np.testing.assert_allclose(obs[:n], np.cos(q), atol=1e-6)
    np.testing.assert_allclose(obs[n : 2 * n], np.sin(q), atol=1e-6)
    np.testing.assert_array_equal(obs[2 * n : 3 * n], 0.0)
    np.testing.assert_allclose(obs[3 * n : 3 * n + 4], c[:4], rtol=1e-6)  # the ball starts there
    np.testing.assert_allclose(obs[3 * n + 4 :], c, rtol=1e-6)
    np.testing.assert_array_equal(condition_from_observation(obs), obs[-5:])
    np.testing.assert_allclose(condition_from_observation(obs[None]), c[None], rtol=1e-6)
    np.testing.assert_array_equal(info["condition"], c)
    assert obs.dtype == np.float32
    assert np.all(env.condition_space.low <= c) and np.all(c <= env.condition_space.high)

    action = np.full(n, 0.5, dtype=np.float32)
    obs, *_ = env.step(action)
    np.testing.assert_allclose(obs[2 * n : 3 * n], 0.5 * env.max_joint_speed, rtol=1e-6)
    np.testing.assert_allclose(obs[3 * n : 3 * n + 4], env.ball_state, rtol=1e-6)
    np.testing.assert_allclose(obs[3 * n + 4 :], c, rtol=1e-6)  # the condition stays
    start, stop = env.condition_slice
    np.testing.assert_array_equal(obs[start:stop], condition_from_observation(obs))


def test_same_seed_same_trajectory_bit_for_bit():
    fresh = [run_episode(Tennis2DEnv(), seed) for seed in range(20)]
    reused_env = Tennis2DEnv()
    # The reused env plays other episodes first, in another order.
    run_episode(reused_env, 1234)
    for seed in reversed(range(20)):
        obs, rewards, _ = run_episode(reused_env, seed)
        np.testing.assert_array_equal(obs, fresh[seed][0])
        np.testing.assert_array_equal(rewards, fresh[seed][1])


def test_same_seed_same_trajectory_with_contacts():
    """Episodes where the ball hits the arm are reproducible too (contact solving order)."""
    env = Tennis2DEnv(control="pose")
    rng = np.random.default_rng(0)
    conditions = env.launch_ranges.sample(rng, 20)
    poses, found = find_intercepting_poses(env.arm, conditions, rng)
    assert found.sum() >= 15
    first = [
        held_pose_episode(env, c, q) for c, q in zip(conditions[found], poses[found], strict=True)
    ]
    again = [
        held_pose_episode(Tennis2DEnv(control="pose"), c, q)
        for c, q in zip(conditions[found], poses[found], strict=True)
    ]
    for a, b in zip(first, again, strict=True):
        assert a["bat_contact"]
        np.testing.assert_array_equal(a["rebound_velocity"], b["rebound_velocity"])
        assert a.get("wall_impact_height") == b.get("wall_impact_height")


def test_different_seeds_differ():
    a, _, _ = run_episode(Tennis2DEnv(), 0)
    b, _, _ = run_episode(Tennis2DEnv(), 1)
    assert not np.array_equal(a[0], b[0])


@pytest.mark.parametrize(
    "action",
    [
        [np.nan, 0.0, 0.0, 0.0],
        [0.0, np.inf, 0.0, 0.0],
        [0.0, 0.0, -np.inf, 0.0],
    ],
)
def test_non_finite_actions_raise(action):
    env = Tennis2DEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array(action, dtype=np.float32))


@pytest.mark.parametrize("shape", [(3,), (5,), (1, 4), ()])
def test_wrong_shaped_actions_raise(shape):
    env = Tennis2DEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must have shape \(4,\)"):
        env.step(np.zeros(shape, dtype=np.float32))


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"n_joints": 0}, "n_joints"),
        ({"n_joints": 2.5}, "n_joints"),
        ({"n_joints": 3, "link_lengths": [0.5, 0.5]}, "link_lengths"),
        ({"link_lengths": [0.5, 0.5, -0.1, 0.5]}, "link_lengths"),
        ({"bat_length": 0.0}, "bat_length"),
        ({"control": "torque"}, "control"),
        ({"render_mode": "ascii"}, "render_mode"),
        ({"link_lengths": 5.0}, "link_lengths"),
        ({"launch_x": (0.5, 0.2)}, "launch_x"),
        ({"launch_x": (-5.0, -4.0)}, r"launch_x must lie in \(0.035, 2.5\)"),
        ({"launch_x": (3.0, 3.5)}, r"launch_x must lie in \(0.035, 2.5\)"),
        ({"launch_y": (-1.0, 1.0)}, "launch_y must lie in"),
        ({"launch_y": (1.0, 50.0)}, "launch_y let the ball fly at"),
        ({"launch_vx": (-1.0, 2.0)}, "launch_vx"),
        ({"launch_vx": (2.0, 30.0)}, "launch_vx, launch_vy and launch_y"),
        ({"launch_vy": (-20.0, 1.0)}, "launch_vx, launch_vy and launch_y"),
        ({"target_height": (-1.0, 1.0)}, "target_height must lie in"),
        ({"launch_y": (0.5,)}, "launch_y"),
        ({"target_height": (float("nan"), 1.0)}, "target_height"),
        ({"alpha": -1.0}, "alpha"),
        ({"gamma": float("inf")}, "gamma"),
        ({"max_joint_speed": 0.0}, "max_joint_speed"),
        ({"physics_substeps": 0}, "substeps"),
    ],
)
def test_bad_arguments_raise(kwargs, name):
    with pytest.raises(ValueError, match=name):
        Tennis2DEnv(**kwargs)


@pytest.mark.parametrize(
    ("condition", "message"),
    [
        ([0.3, 1.0, 3.0], "5 finite numbers"),
        ([0.3, 1.0, 3.0, math.nan, 1.0], "5 finite numbers"),
        ([-1.0, 1.0, 3.0, 1.0, 1.0], r"\[0\] \(launch_x\) must lie in \(0.035, 2.5\)"),
        ([3.0, 1.0, 3.0, 1.0, 1.0], r"\[0\] \(launch_x\) must lie in"),
        ([0.3, 0.01, 3.0, 1.0, 1.0], r"\[1\] \(launch_y\) must lie in"),
        ([0.3, 1.0, -3.0, 1.0, 1.0], r"\[2\] \(launch_vx\) must lie in \(0, inf\)"),
        ([0.3, 1.0, 0.0, 1.0, 1.0], r"\[2\] \(launch_vx\) must lie in"),
        ([0.3, 1.0, 3.0, 1.0, -0.5], r"\[4\] \(target_height\) must lie in"),
        ([0.3, 1.0, 1e6, 1.0, 1.0], r"\[2\] \(launch_vx\).*fly at 1000000.00 m/s"),
        ([0.3, 1.0, 3.0, -14.0, 1.0], r"physics step carries"),
    ],
)
def test_bad_reset_conditions_raise(condition, message):
    env = Tennis2DEnv()
    with pytest.raises(ValueError, match=message):
        env.reset(options={"condition": condition})


def test_launch_rule_is_one_for_ranges_and_reset_conditions():
    """The fastest launch the default ranges allow is accepted both ways, and a range or a
    condition just past the speed limit is refused both ways."""
    env = Tennis2DEnv()
    court, arm = env.court, env.arm
    limit = court.max_ball_speed(arm)
    y = 1.0
    vx = math.sqrt(limit**2 - 2.0 * court.gravity * (y - court.ball_radius)) - 1e-6
    Tennis2DEnv(launch_x=(0.3, 0.3), launch_y=(y, y), launch_vx=(vx, vx), launch_vy=(0.0, 0.0))
    env.reset(options={"condition": [0.3, y, vx, 0.0, 1.0]})
    with pytest.raises(ValueError, match="physics step carries"):
        Tennis2DEnv(launch_y=(y, y), launch_vx=(vx + 1e-3, vx + 1e-3), launch_vy=(0.0, 0.0))
    with pytest.raises(ValueError, match="physics step carries"):
        env.reset(options={"condition": [0.3, y, vx + 1e-3, 0.0, 1.0]})


def test_bad_reset_options_raise():
    env = Tennis2DEnv()
    with pytest.raises(ValueError, match="joint limits"):
        env.reset(options={"joint_angles": [10.0, 0.0, 0.0, 0.0]})
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(options={"speed": 3})


def test_step_and_render_before_reset_raise_reset_needed():
    env = Tennis2DEnv(render_mode="rgb_array")
    with pytest.raises(gym.error.ResetNeeded, match="before calling reset"):
        env.step(env.action_space.sample())
    with pytest.raises(gym.error.ResetNeeded, match="before calling reset"):
        env.render()
    env.close()


@pytest.mark.parametrize("control", ["velocity", "pose"])
@pytest.mark.parametrize("n_joints", [3, 5, 7])
def test_ball_never_leaves_the_court_at_any_arm_speed(n_joints, control):
    """Random play with arms fast enough to hit the ball at hundreds of m/s: the ball centre
    never passes the wall, the floor or the out line, and every terminated episode says which
    boundary ended it, with the ball put where it struck (one radius from the line)."""
    env = Tennis2DEnv(n_joints=n_joints, control=control, max_joint_speed=100.0)
    court, r = env.court, env.court.ball_radius
    rng = np.random.default_rng(n_joints)
    ends, fastest = set(), 0.0
    for episode in range(60):
        env.reset(seed=episode)
        for _ in range(max_episode_steps(env)):
            action = rng.uniform(-1, 1, n_joints).astype(np.float32)
            obs, _, terminated, _, info = env.step(action)
            x, y, vx, vy = env.ball_state
            fastest = max(fastest, math.hypot(vx, vy))
            assert 0.0 <= x <= court.width and y >= 0.0, (episode, x, y)
            np.testing.assert_array_equal(obs[3 * n_joints : 3 * n_joints + 2], np.float32([x, y]))
            if terminated:
                boundary = info["terminated_by"]
                distance = {"floor": y, "wall": x, "out": court.width - x}[boundary]
                assert distance == pytest.approx(r, abs=1e-9)
                if boundary == "wall" and info["bat_contact"]:
                    assert info["wall_impact_height"] == y
                ends.add(boundary)
                break
            assert info["terminated_by"] == ""
    assert ends == {"floor", "wall", "out"}
    assert fastest > 50.0  # balls faster than the old physics could hold were played


def test_velocity_control_moves_joints_and_stops_at_limits():
    env = Tennis2DEnv(n_joints=3, reset_noise_scale=0.0)
    env.reset(seed=0)
    q0 = env.joint_angles
    env.step(np.array([1.0, -0.5, 0.0], dtype=np.float32))
    np.testing.assert_allclose(env.joint_angles - q0, [0.16, -0.08, 0.0], atol=1e-12)
    for _ in range(40):
        env.step(np.array([1.0, 1.0, 1.0], dtype=np.float32))
        if env.joint_angles[0] >= env.arm.joint_limits[0][1]:
            break
    assert env.joint_angles[0] == env.arm.joint_limits[0][1]


def test_pose_control_reaches_and_holds_the_target():
    env = Tennis2DEnv(n_joints=4, control="pose")
    env.reset(seed=0)
    target = np.array([0.5, -0.3, 0.8, -1.0], dtype=np.float32)
    for _ in range(30):
        env.step(target)
    np.testing.assert_allclose(env.joint_angles, env.arm.denormalize(target), atol=1e-12)
    obs, *_ = env.step(target)
    np.testing.assert_array_equal(obs[8:12], 0.0)  # held still


def test_out_of_range_actions_are_clipped():
    a, b = Tennis2DEnv(), Tennis2DEnv()
    a.reset(seed=3)
    b.reset(seed=3)
    obs_a, *_ = a.step(np.full(4, 7.0, dtype=np.float32))
    obs_b, *_ = b.step(np.full(4, 1.0, dtype=np.float32))
    np.testing.assert_array_equal(obs_a, obs_b)


def test_interception_reward_and_isv_info():
    """A held pose that returns the ball to the wall: contact, rebound, wall reward of eq. 6."""
    env = Tennis2DEnv(control="pose")
    rng = np.random.default_rng(7)
    conditions = env.launch_ranges.sample(rng, 60)
    poses, found = find_intercepting_poses(env.arm, conditions, rng)
    successes = 0
    for condition, pose in zip(conditions[found], poses[found], strict=True):
        action, pose = as_action(env, pose)
        env.reset(seed=0, options={"condition": condition, "joint_angles": pose})
        total, before = 0.0, None
        for _ in range(max_episode_steps(env)):
            obs, reward, terminated, truncated, info = env.step(action)
            total += reward
            terms = info["reward_height"] + info["reward_contact"] + info["reward_wall"]
            assert reward == pytest.approx(terms)
            assert info["reward_contact"] == 0.0  # contact_bonus is off by default
            if before is None and info["bat_contact"]:
                before = info
            if terminated:
                break
        assert info["bat_contact"] and info["intercepted"]
        assert before["contact_step"] == info["contact_step"] >= 0
        np.testing.assert_allclose(info["bat_position"], env.arm.tool_position(pose), atol=1e-12)
        np.testing.assert_array_equal(info["contact_joint_angles"], pose)
        # The bat changed the ball's flight: its velocity is no longer the free-flight one.
        t_contact = (info["contact_step"] + 1) * env.court.dt
        free = condition[2:4] + np.array([0.0, -env.court.gravity]) * t_contact
        assert np.linalg.norm(info["rebound_velocity"] - free) > 0.5
        if info["is_success"]:
            successes += 1
            d = abs(info["wall_impact_height"] - condition[4])
            assert info["reward_wall"] == pytest.approx(env.beta + env.gamma * math.exp(-d))
            assert 0 < info["wall_impact_height"]
        else:
            assert info["reward_wall"] == 0.0 and "wall_impact_height" not in info
    assert successes > 0


def test_contact_bonus_is_paid_once_on_the_interception_step():
    env = Tennis2DEnv(control="pose", contact_bonus=0.5)
    rng = np.random.default_rng(5)
    conditions = env.launch_ranges.sample(rng, 5)
    poses, found = find_intercepting_poses(env.arm, conditions, rng)
    action, pose = as_action(env, poses[found][0])
    env.reset(seed=0, options={"condition": conditions[found][0], "joint_angles": pose})
    bonuses = []
    for _ in range(max_episode_steps(env)):
        _, _, terminated, _, info = env.step(action)
        bonuses.append(info["reward_contact"])
        if terminated:
            break
    assert info["intercepted"]
    assert bonuses.count(0.5) == 1 and bonuses.index(0.5) == info["contact_step"]
    assert sum(bonuses) == 0.5


def test_a_missed_ball_ends_on_the_floor_without_contact():
    env = Tennis2DEnv(control="pose")
    # The arm folded down to the right, a low ball: it lands before reaching the arm.
    pose = np.array([0.05, 0.0, 0.0, 0.0])
    info = held_pose_episode(env, [0.3, 0.4, 2.0, -0.5, 1.0], pose)
    assert not info["bat_contact"] and not info["intercepted"] and not info["is_success"]
    assert info["contact_step"] == -1
    assert "bat_position" not in info and "wall_impact_height" not in info
    assert env.ball_state[1] < 0.1


def test_playing_tennis_imports_neither_torch_nor_mujoco():
    code = (
        "import sys, coachgan_envs, coachgan_envs.wrappers, coachgan_envs.datasets; "
        "import gymnasium as gym; gym.make('Tennis2D-v0').reset(seed=0); "
        "print('torch' in sys.modules, 'mujoco' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False False"
