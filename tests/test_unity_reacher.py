"""UnityReacher-v0: the Unity ML-Agents Reacher rebuilt in MuJoCo, and its Unity-style scoring."""

from __future__ import annotations

import math
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from gymnasium.utils.passive_env_checker import env_render_passive_checker
from stable_baselines3.common.env_checker import check_env as sb3_check_env
from stable_baselines3.common.env_util import make_vec_env

import coachgan_envs  # noqa: F401  (registers UnityReacher-v0)
from coachgan_envs.reacher.unity import (
    GOAL_ORBIT_RADIUS,
    HAND,
    LINK_ANGULAR_VELOCITY,
    LINK_POSITION,
    LINK_QUATERNION,
    LINK_VELOCITY,
    MAX_GOAL_SPEED,
    MIN_JOINT_ARMATURE,
    MIN_JOINT_DAMPING,
    OBS_FOREARM,
    OBS_GOAL,
    OBS_GOAL_SPEED,
    OBS_HAND,
    OBS_UPPER_ARM,
    SOLVED_SCORE,
    SOLVED_WINDOW,
    TORQUE_SCALE,
    UnityReacherEnv,
    UnityScoreTracker,
    unity_score,
)

# `mujoco` is imported inside the tests that need it: loaded before coachgan_envs.reacher, it would
# keep its default GL backend (GLFW), which cannot render without a display.

# The goal sits on the hanging arm's hand, offset by `d` straight up: tests of the reward.
GOAL_ON_HAND = {"goal_orbit_radius_range": (0.0, 0.0), "goal_height_range": (-HAND, -HAND)}


def track_goal(env: UnityReacherEnv, jac: np.ndarray) -> np.ndarray:
    """Scripted expert: Jacobian-transpose PD on the hand towards the moving goal, plus gravity,
    Coriolis and joint-damping compensation."""
    import mujoco

    m, d = env.model, env.data
    site = m.site("hand").id
    mujoco.mj_jacSite(m, d, jac, None, site)
    goal = env.goal_position
    goal_vel = env.goal_speed * np.array([-goal[1], goal[0], 0.0])
    force = 10.0 * (goal - d.site_xpos[site]) + 4.0 * (goal_vel - jac @ d.qvel)
    tau = jac.T @ force + d.qfrc_bias + env.joint_damping * d.qvel
    return np.clip(tau / TORQUE_SCALE, -1.0, 1.0)


def episode_score(env: gym.Env, policy, seed: int) -> float:
    env.reset(seed=seed)
    env.action_space.seed(seed)
    total, done = 0.0, False
    while not done:
        _, reward, terminated, truncated, _ = env.step(policy())
        total += reward
        done = terminated or truncated
    return total


# --- the env ----------------------------------------------------------------------------------


def test_registered_spaces_and_rest_observation():
    env = gym.make("UnityReacher-v0")
    assert env.spec.max_episode_steps == 1000
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (4,), np.float32)
    assert env.observation_space.shape == (33,) and env.observation_space.dtype == np.float32
    u = env.unwrapped
    assert u.dt == pytest.approx(0.08) and u.metadata["render_fps"] == pytest.approx(12.5)

    obs, info = env.reset(seed=3)
    assert obs.dtype == np.float32 and obs.shape == (33,)
    upper, fore = obs[OBS_UPPER_ARM], obs[OBS_FOREARM]
    # Unity's reset: hanging straight down at rest, link centres 4 and 10 below the pivot.
    np.testing.assert_allclose(upper[LINK_POSITION], [0, 0, -4], atol=1e-6)
    np.testing.assert_allclose(fore[LINK_POSITION], [0, 0, -10], atol=1e-6)
    np.testing.assert_allclose(upper[LINK_QUATERNION], [1, 0, 0, 0], atol=1e-6)
    np.testing.assert_allclose(fore[LINK_QUATERNION], [1, 0, 0, 0], atol=1e-6)
    for link in (upper, fore):
        assert np.all(link[LINK_ANGULAR_VELOCITY] == 0) and np.all(link[LINK_VELOCITY] == 0)
    np.testing.assert_allclose(obs[OBS_HAND], [0, 0, -13], atol=1e-6)
    goal = obs[OBS_GOAL]
    assert math.hypot(goal[0], goal[1]) == pytest.approx(GOAL_ORBIT_RADIUS, rel=1e-6)
    assert goal[2] == 0.0
    assert obs[OBS_GOAL_SPEED] == pytest.approx(u.goal_speed) and abs(u.goal_speed) <= 0.873
    assert info["in_goal"] is False
    assert info["distance"] == pytest.approx(np.linalg.norm(goal - obs[OBS_HAND]), rel=1e-5)


def test_gymnasium_and_sb3_check_env():
    env = gym.make("UnityReacher-v0")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        # "human" would open a window: the render modes are checked in test_render_rgb_array.
        gym_check_env(env.unwrapped, skip_render_check=True)
    # The only complaint allowed is the unbounded Box, which every MuJoCo env has.
    assert all("infinity" in str(w.message) for w in caught), [str(w.message) for w in caught]
    sb3_check_env(UnityReacherEnv(), warn=True)


def test_seeding_is_repeatable():
    def rollout(seed: int) -> np.ndarray:
        env = gym.make("UnityReacher-v0", reset_noise_scale=0.1)
        actions = np.random.default_rng(7).uniform(-1, 1, (40, 4))
        obs = [env.reset(seed=seed)[0]] + [env.step(a)[0] for a in actions]
        return np.array(obs)

    a, b, c = rollout(11), rollout(11), rollout(12)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a[0], c[0])  # another seed, another goal and start
    assert np.abs(a[-1] - a[0]).max() > 1.0  # the arm moved


def test_observation_matches_the_simulation_state():
    """After a step the observation is the state the step ends in (not mj_step's stale
    kinematics): recomputed from qpos/qvel in a fresh MjData it must agree."""
    import mujoco

    env = UnityReacherEnv()
    env.reset(seed=0)
    for a in np.random.default_rng(1).uniform(-1, 1, (15, 4)):
        obs = env.step(a)[0]
    m = env.model
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = env.qpos, env.qvel
    mujoco.mj_forward(m, d)
    vel = np.zeros(6)
    for name, sl in (("upper_arm", OBS_UPPER_ARM), ("forearm", OBS_FOREARM)):
        body = m.body(name).id
        link = obs[sl]
        np.testing.assert_allclose(link[LINK_POSITION], d.xpos[body], atol=1e-4)
        np.testing.assert_allclose(link[LINK_QUATERNION], d.xquat[body], atol=1e-5)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_XBODY, body, vel, 0)
        np.testing.assert_allclose(link[LINK_ANGULAR_VELOCITY], vel[:3], atol=1e-4)
        np.testing.assert_allclose(link[LINK_VELOCITY], vel[3:], atol=1e-4)
    np.testing.assert_allclose(obs[OBS_HAND], d.site_xpos[m.site("hand").id], atol=1e-4)
    assert np.abs(env.qvel).max() > 0.1


@pytest.mark.parametrize(
    ("offset", "hand_radius", "expected"),
    [(3.4, 1.0, 0.1), (3.6, 1.0, 0.0), (0.0, 1.0, 0.1), (2.4, 0.0, 0.1), (2.6, 0.0, 0.0)],
)
def test_reward_when_the_hand_touches_the_goal(offset, hand_radius, expected):
    """Unity's trigger: rewarded while the hand's sphere (radius 1) overlaps the goal's (2.5)."""
    env = UnityReacherEnv(hand_radius=hand_radius, **GOAL_ON_HAND)
    env.reset(seed=0, options={"goal_speed": 0.0, "goal_height": -HAND + offset})
    for _ in range(5):  # the hanging arm stays put without torque
        _, reward, terminated, truncated, info = env.step(np.zeros(4))
        assert reward == expected and info["in_goal"] is (expected > 0)
        assert info["distance"] == pytest.approx(offset, abs=1e-9)
        assert not terminated and not truncated


def test_reward_follows_the_arm_placed_by_set_arm_state():
    env = UnityReacherEnv()
    env.reset(seed=0, options={"goal_speed": 0.0})
    obs = env.set_arm_state([0.3, -0.5, 0.2, 0.4])
    np.testing.assert_allclose(obs[OBS_HAND], env.hand_position, atol=1e-6)
    hand = env.hand_position
    # Put the goal on the hand; the first step lets gravity move the arm only a little.
    env.reset(
        seed=0,
        options={
            "qpos": [0.3, -0.5, 0.2, 0.4],
            "goal_speed": 0.0,
            "goal_angle": math.atan2(hand[1], hand[0]),
            "goal_orbit_radius": math.hypot(hand[0], hand[1]),
            "goal_height": hand[2],
        },
    )
    np.testing.assert_allclose(env.goal_position, hand, atol=1e-9)
    assert env.step(np.zeros(4))[1] == 0.1
    assert env.set_arm_state(np.zeros(4))[OBS_HAND][2] == pytest.approx(-HAND)
    assert env.step(np.zeros(4))[1] == 0.0  # hanging down, far from the goal


def test_goal_moves_at_the_sampled_speed():
    env = UnityReacherEnv()
    speeds = []
    for seed in range(8):
        obs, _ = env.reset(seed=seed)
        speed = float(obs[OBS_GOAL_SPEED])
        speeds.append(speed)
        angles = [math.atan2(obs[27], obs[26])]
        for _ in range(10):
            obs = env.step(env.action_space.sample())[0]
            angles.append(math.atan2(obs[27], obs[26]))
            assert math.hypot(obs[26], obs[27]) == pytest.approx(GOAL_ORBIT_RADIUS, rel=1e-6)
            assert obs[28] == 0.0
        np.testing.assert_allclose(np.diff(np.unwrap(angles)), speed * 0.08, atol=1e-6)
    assert all(abs(s) <= MAX_GOAL_SPEED for s in speeds)
    assert min(speeds) < 0 < max(speeds) and len(set(speeds)) == len(speeds)


def test_goal_ranges_and_reset_options():
    env = UnityReacherEnv(
        goal_speed_range=(0.2, 0.3),
        goal_orbit_radius_range=(5.0, 6.0),
        goal_height_range=(-3.0, -2.0),
        reset_noise_scale=0.05,
    )
    for seed in range(5):
        obs, _ = env.reset(seed=seed)
        g = obs[OBS_GOAL]
        assert 5.0 <= math.hypot(g[0], g[1]) <= 6.0 and -3.0 <= g[2] <= -2.0
        assert 0.2 <= obs[OBS_GOAL_SPEED] <= 0.3
        assert 0 < np.abs(env.qpos).max() <= 0.05 and 0 < np.abs(env.qvel).max() <= 0.05
    opts = {"goal_angle": 1.0, "goal_speed": -0.5, "goal_orbit_radius": 7.0, "goal_height": 1.5}
    obs, _ = env.reset(seed=0, options={**opts, "qpos": [0.1, 0.2, 0.3, 0.4]})
    np.testing.assert_allclose(obs[OBS_GOAL], [7 * math.cos(1), 7 * math.sin(1), 1.5], atol=1e-6)
    assert obs[OBS_GOAL_SPEED] == pytest.approx(-0.5)
    np.testing.assert_array_equal(env.qpos, [0.1, 0.2, 0.3, 0.4])  # no noise on explicit qpos
    assert 0 < np.abs(env.qvel).max() <= 0.05  # the part not given keeps its noisy rest value
    # Unity's vertical wobble: height + deviation * cos(freq * angle).
    wobbly = UnityReacherEnv(goal_deviation=2.0, goal_deviation_freq=3.0)
    obs, _ = wobbly.reset(seed=0, options={"goal_angle": 0.5})
    assert obs[28] == pytest.approx(2.0 * math.cos(1.5), abs=1e-6)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"goal_speed_range": (1.0, -1.0)}, "goal_speed_range"),
        ({"goal_speed_range": (0.0, float("nan"))}, "goal_speed_range"),
        ({"goal_speed_range": 0.5}, "goal_speed_range"),
        ({"goal_orbit_radius_range": (-1.0, 8.0)}, "goal_orbit_radius_range"),
        ({"goal_height_range": "high"}, "goal_height_range"),
        ({"goal_radius": 0.0}, "goal_radius"),
        ({"hand_radius": -0.1}, "hand_radius"),
        ({"reward_in_goal": float("inf")}, "reward_in_goal"),
        ({"gravity": -9.81}, "gravity"),
        ({"joint_damping": "x"}, "joint_damping"),
        ({"joint_armature": -1.0}, "joint_armature"),
        ({"frame_skip": 0}, "frame_skip"),
        ({"frame_skip": 2.5}, "frame_skip"),
        ({"reset_noise_scale": -1.0}, "reset_noise_scale"),
        ({"render_mode": "ansi"}, "render_mode"),
        ({"width": 0}, "width"),
        ({"goal_deviation": None}, "goal_deviation"),
    ],
)
def test_bad_arguments_raise(kwargs, name):
    with pytest.raises(ValueError, match=name):
        UnityReacherEnv(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        # Measured unstable (module docstring, "numerics"): refused, naming the bound.
        (
            {"joint_damping": 0.0, "joint_armature": 0.0},
            r"joint_damping must be >= 15\.0, got 0\.0",
        ),
        ({"joint_damping": 10.0}, r"joint_damping must be >= 15\.0, got 10\.0"),
        ({"joint_damping": 14.99}, r"joint_damping must be >= 15\.0"),
        ({"joint_armature": 0.0}, r"joint_armature must be >= 1\.0, got 0\.0"),
        ({"joint_armature": 0.5}, r"joint_armature must be >= 1\.0, got 0\.5"),
    ],
)
def test_joint_damping_and_armature_below_the_stable_range_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        UnityReacherEnv(**kwargs)
    bounds = {"joint_damping": MIN_JOINT_DAMPING, "joint_armature": MIN_JOINT_ARMATURE}
    env = UnityReacherEnv(**bounds)  # the bounds themselves are allowed
    assert (env.joint_damping, env.joint_armature) == (15.0, 1.0)


def test_bad_actions_and_options_raise():
    env = UnityReacherEnv()
    env.reset(seed=0)
    for bad in ([0.0, np.nan, 0.0, 0.0], [np.inf, 0, 0, 0], [-np.inf, 0, 0, 0]):
        with pytest.raises(ValueError, match="finite"):
            env.step(np.array(bad, dtype=np.float32))
    with pytest.raises(ValueError, match=r"shape \(4,\)"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(options={"goal_size": 5})
    with pytest.raises(ValueError, match="goal_speed"):
        env.reset(options={"goal_speed": float("nan")})
    with pytest.raises(ValueError, match="goal_orbit_radius"):
        env.reset(options={"goal_orbit_radius": -1.0})
    with pytest.raises(ValueError, match="qpos"):
        env.reset(options={"qpos": [0.0, 0.0]})
    with pytest.raises(ValueError, match="qvel"):
        env.set_arm_state(np.zeros(4), [np.nan] * 4)
    # Out-of-range actions are clipped like Unity's Mathf.Clamp: 5 acts as 1.
    a = UnityReacherEnv()
    b = UnityReacherEnv()
    a.reset(seed=0)
    b.reset(seed=0)
    np.testing.assert_array_equal(a.step([5, -5, 5, 0.5])[0], b.step([1, -1, 1, 0.5])[0])


def test_render_rgb_array():
    with UnityReacherEnv(render_mode="rgb_array", width=160, height=120) as env:
        env.reset(seed=0)
        env_render_passive_checker(env)
        frame = env.render()
        assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
        assert frame.std() > 10  # not a blank image
        rgb = frame.astype(int)
        green = (rgb[..., 1] > rgb[..., 0] + 60) & (rgb[..., 1] > rgb[..., 2] + 60)
        assert green.sum() > 50  # the goal sphere
        env.step(np.ones(4))
        assert not np.array_equal(env.render(), frame)  # the goal moved
    assert env._renderer is None
    env.close()  # twice is fine
    with pytest.warns(UserWarning, match="render_mode"):
        assert UnityReacherEnv().render() is None  # no render mode: a warning, no image


def test_human_render_without_display_raises_instead_of_aborting(monkeypatch):
    if not sys.platform.startswith("linux"):
        pytest.skip("the display check is for Linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    env = UnityReacherEnv(render_mode="human")
    with pytest.raises(RuntimeError, match="display"):
        env.reset(seed=0)
    env.close()


def test_envs_module_does_not_import_torch():
    code = (
        "import sys, gymnasium as gym, coachgan_envs\n"
        "env = gym.make('UnityReacher-v0')\n"
        "env.reset(seed=0); env.step(env.action_space.sample())\n"
        "assert 'torch' not in sys.modules, 'torch imported'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)


def held_saturated_actions(rng: np.random.Generator, steps: int) -> np.ndarray:
    """A learning policy's kind of actions: each torque saturated at +-1 and held for 5 to 60 steps,
    with Gaussian exploration noise of std 0.1 on top."""
    actions = np.empty((steps, 4))
    t = 0
    while t < steps:
        hold = int(rng.integers(5, 60))
        actions[t : t + hold] = rng.choice([-1.0, 1.0], 4)
        t += hold
    return np.clip(actions + 0.1 * rng.standard_normal((steps, 4)), -1.0, 1.0)


def test_held_saturated_torques_stay_stable():
    """Regression: held, saturated torques spin the arm up and swing its links past the hinges'
    gimbal pole (a link along its joint's first axis). With the ``implicitfast`` integrator and
    no armature, MuJoCo warned "Nan, Inf or huge value in QACC" there and reset the arm mid-episode
    in 3 of these 6 episodes (at steps 174, 553, 292); the ``implicit`` integrator without the
    armature threw a joint to 481 rad/s in another, silently. Now the speeds stay below 17."""
    import mujoco

    env = UnityReacherEnv()
    bad_qacc = mujoco.mjtWarning.mjWARN_BADQACC
    rng = np.random.default_rng(0)
    peak = 0.0
    for seed in range(6):
        obs, _ = env.reset(seed=seed)
        for t, action in enumerate(held_saturated_actions(rng, 1000)):
            obs = env.step(action)[0]
            speed = np.abs(env.data.qvel).max()
            assert env.data.warning[bad_qacc].number == 0, f"unstable: seed {seed}, step {t}"
            assert np.all(np.isfinite(obs)) and speed < 100.0, (seed, t, speed)
            peak = max(peak, speed)
    assert peak > 10.0  # the arm did spin up (full torque against the damping: 7.5 rad/s)


@pytest.mark.slow
@pytest.mark.parametrize("gravity", [4.0, 9.81, 20.0])
def test_the_least_damping_and_armature_allowed_stay_stable(gravity):
    """The measurement behind MIN_JOINT_DAMPING and MIN_JOINT_ARMATURE (module docstring,
    "numerics"): 100 episodes of held saturated torques at those bounds, at the docs' least,
    default and greatest gravity, with no BADQACC reset and no joint above 100 rad/s. (At damping
    10 14 of these episodes threw a joint above 100 rad/s, up to 2900.)"""
    import mujoco

    env = UnityReacherEnv(
        joint_damping=MIN_JOINT_DAMPING, joint_armature=MIN_JOINT_ARMATURE, gravity=gravity
    )
    bad_qacc = mujoco.mjtWarning.mjWARN_BADQACC
    rng = np.random.default_rng(0)
    peak = 0.0
    for seed in range(100):
        env.reset(seed=seed)
        for t, action in enumerate(held_saturated_actions(rng, 1000)):
            env.step(action)
            assert env.data.warning[bad_qacc].number == 0, f"unstable: seed {seed}, step {t}"
            peak = max(peak, np.abs(env.data.qvel).max())
        assert peak < 100.0, (seed, peak)
    assert peak > 10.0


# --- solvable, not trivial --------------------------------------------------------------------


def test_random_policy_scores_near_zero_and_scripted_controller_solves():
    env = gym.make("UnityReacher-v0")
    random_score = episode_score(env, env.action_space.sample, seed=0)
    assert random_score <= 5.0  # 20 random episodes average 0.4 (max 2.0)
    jac = np.zeros((3, 4))
    scripted = [episode_score(env, lambda: track_goal(env.unwrapped, jac), s) for s in (1, 2)]
    # Inside the goal most of the time: far above the solved score of 30 (the maximum is 100).
    assert min(scripted) >= 60.0, scripted


# --- 20 arms and Unity's scoring --------------------------------------------------------------


def test_sb3_make_vec_env_20_arms_scored_like_unity():
    n, steps = 20, 25
    envs = make_vec_env(
        "UnityReacher-v0",
        n_envs=n,
        seed=0,
        env_kwargs={"max_episode_steps": steps, **GOAL_ON_HAND},
    )
    tracker = UnityScoreTracker(n)
    envs.reset()
    rng = np.random.default_rng(0)
    monitor_returns = []
    for t in range(2 * steps):
        obs, rewards, dones, infos = envs.step(rng.uniform(-1, 1, (n, 4)).astype(np.float32))
        assert obs.shape == (n, 33)
        completed = tracker.update(rewards, dones)
        assert bool(completed) == ((t + 1) % steps == 0)
        if dones.any():
            assert dones.all()
            monitor_returns.append([info["episode"]["r"] for info in infos])
    envs.close()
    monitor_returns = np.array(monitor_returns)
    assert monitor_returns.shape == (2, n) and monitor_returns.std() > 0  # arms differ
    np.testing.assert_allclose(np.array(tracker.arm_scores), monitor_returns, atol=1e-5)
    np.testing.assert_allclose(tracker.episode_scores, monitor_returns.mean(axis=1), atol=1e-5)
    assert tracker.moving_average == pytest.approx(monitor_returns.mean(), abs=1e-5)
    assert not tracker.solved and tracker.solved_episode is None


def test_gymnasium_make_vec_20_arms_scored_like_unity():
    n, steps = 20, 15
    envs = gym.make_vec("UnityReacher-v0", num_envs=n, max_episode_steps=steps, **GOAL_ON_HAND)
    tracker = UnityScoreTracker(n, window=2, solved_score=0.0)
    envs.reset(seed=0)
    envs.action_space.seed(0)
    rewards_log = []
    # Next-step autoreset: step `steps` of each episode ends it, the next one is the reset.
    for _ in range(2 * steps + 1):
        obs, rewards, term, trunc, _ = envs.step(envs.action_space.sample())
        assert obs.shape == (n, 33)
        tracker.update(rewards, term | trunc)
        rewards_log.append(rewards)
    envs.close()
    r = np.array(rewards_log)
    expected = np.stack([r[:steps].sum(0), r[steps + 1 :].sum(0)])
    assert r[steps].sum() == 0 and expected.std() > 0
    np.testing.assert_allclose(np.array(tracker.arm_scores), expected)
    np.testing.assert_allclose(tracker.episode_scores, expected.mean(axis=1))
    assert tracker.solved and tracker.solved_episode == 2


def test_unity_score_synthetic():
    assert (SOLVED_SCORE, SOLVED_WINDOW) == (30.0, 100)
    # 20 arms that average 30 exactly: solved when the 100th episode completes the window.
    flat = np.full((100, 20), 30.0) + np.tile([-5.0, 5.0], 10)
    assert unity_score(flat).solved_episode == 100
    assert not unity_score(flat[:99]).solved  # a shorter run never counts
    assert not unity_score(flat - 0.01).solved
    # Episode means 0.5 k (k = 1..200): the window ending at i averages 0.5 (i - 49.5) >= 30
    # first at i = 110.
    k = np.arange(1, 201) * 0.5
    result = unity_score(np.stack([k - 1.0, k, k + 1.0], axis=1))
    np.testing.assert_allclose(result.episode_scores, k)
    assert result.moving_average[109] == pytest.approx(30.25)
    assert result.moving_average[108] == pytest.approx(29.75)
    assert result.solved and result.solved_episode == 110
    # A short window, one arm.
    small = unity_score([10, 20, 30, 40, 50], window=3, solved_score=30)
    np.testing.assert_allclose(small.moving_average, [10, 15, 20, 30, 40])
    assert small.solved_episode == 4
    assert unity_score(np.zeros((0, 20))).solved is False
    with pytest.raises(ValueError, match="arm_scores"):
        unity_score(np.zeros((2, 3, 4)))
    with pytest.raises(ValueError, match="window"):
        unity_score([1.0], window=0)


def test_score_tracker_synthetic_out_of_step_arms():
    tracker = UnityScoreTracker(3, window=2, solved_score=2.0)
    # Arm 0 ends episodes every 2 steps, arms 1 and 2 every 3: group episode k pairs the arms'
    # k-th episodes.
    rewards = np.array([[1.0, 0.5, 0.0], [1.0, 0.5, 0.0], [2.0, 0.5, 3.0], [2.0, 1.0, 3.0]])
    dones = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 1], [1, 0, 0]], dtype=bool)
    completed = [tracker.update(r, d) for r, d in zip(rewards, dones, strict=True)]
    assert completed == [[], [], [pytest.approx((2.0 + 1.5 + 3.0) / 3)], []]
    np.testing.assert_allclose(tracker.arm_scores, [[2.0, 1.5, 3.0]])
    assert not tracker.solved  # one episode: the window of 2 is not full
    tracker.update([0.0, 1.0, 1.0], [False, False, True])  # arm 1 still running
    tracker.update([0.0, 1.0, 0.0], [False, True, False])
    np.testing.assert_allclose(tracker.arm_scores, [[2.0, 1.5, 3.0], [4.0, 3.0, 4.0]])
    assert tracker.moving_average == pytest.approx((6.5 / 3 + 11.0 / 3) / 2)
    assert tracker.solved and tracker.solved_episode == 2
    np.testing.assert_allclose(tracker.result().episode_scores, [6.5 / 3, 11.0 / 3])
    with pytest.raises(ValueError, match="rewards"):
        tracker.update([1.0, 2.0], [False] * 3)
    with pytest.raises(ValueError, match="dones"):
        tracker.update([1.0] * 3, [False] * 4)
    with pytest.raises(ValueError, match="rewards"):
        tracker.update([np.nan] * 3, [False] * 3)
    with pytest.raises(ValueError, match="n_arms"):
        UnityScoreTracker(0)
    assert math.isnan(UnityScoreTracker(2).moving_average)
