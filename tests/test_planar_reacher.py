"""PlanarReacher-v0 and PlanarReacherGoal-v0: the MuJoCo N-link reacher and its GoalEnv."""

import gc
import math
import os
import pickle
import sys
import warnings
import weakref

import gymnasium as gym
import mujoco
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from coachgan_envs import max_episode_steps
from coachgan_envs.reacher.goal import PlanarReacherGoalEnv
from coachgan_envs.reacher.mjcf import reacher_arm, reacher_mjcf
from coachgan_envs.reacher.planar import PlanarReacherEnv

torch.set_num_threads(1)


def make_v5():
    return gym.make("Reacher-v5").unwrapped


# --- correspondence with Reacher-v5 ------------------------------------------------------------


def test_two_link_model_is_reacher_xml():
    ours = mujoco.MjModel.from_xml_string(reacher_mjcf(reacher_arm(2)))
    theirs = make_v5().model
    assert (ours.nq, ours.nv, ours.nu, ours.nbody, ours.ngeom) == (
        theirs.nq,
        theirs.nv,
        theirs.nu,
        theirs.nbody,
        theirs.ngeom,
    )
    for field in (
        "body_mass",
        "body_inertia",
        "body_pos",
        "body_ipos",
        "geom_size",
        "geom_contype",
        "geom_conaffinity",
        "jnt_limited",
        "jnt_range",
        "qpos0",
        "dof_armature",
        "dof_damping",
        "actuator_gear",
        "actuator_ctrlrange",
    ):
        np.testing.assert_array_equal(getattr(ours, field), getattr(theirs, field), err_msg=field)
    assert ours.opt.timestep == theirs.opt.timestep == 0.01
    assert ours.opt.integrator == theirs.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4


def test_two_links_match_reacher_v5_step_for_step():
    ours, theirs = PlanarReacherEnv(), make_v5()
    assert ours.observation_space.shape == theirs.observation_space.shape == (10,)
    assert ours.dt == theirs.dt == 0.02
    rng = np.random.default_rng(0)
    for seed in range(3):
        # A seed gives both the same initial state (same draws in the same order)...
        obs_ours, _ = ours.reset(seed=seed)
        obs_theirs, _ = theirs.reset(seed=seed)
        np.testing.assert_array_equal(obs_ours, obs_theirs)
        for _ in range(50):
            action = rng.uniform(-1, 1, 2).astype(np.float32)
            obs_ours, r_ours, term, trunc, info_ours = ours.step(action)
            obs_theirs, r_theirs, _, _, info_theirs = theirs.step(action)
            # ...and the same physics: bit for bit equal observations.
            np.testing.assert_array_equal(obs_ours, obs_theirs)
            # Reacher-v5 squares the float32 action in float32: its control term is off by up
            # to float32 rounding (~1e-7); ours is computed in float64.
            assert r_ours == pytest.approx(r_theirs, abs=1e-6)
            for key in ("reward_dist", "reward_ctrl"):
                assert info_ours[key] == pytest.approx(info_theirs[key], abs=1e-6)
            assert not term and not trunc
    # From any state set in both: a fast-moving arm far from its reset distribution.
    qpos = np.array([2.0, -2.5, 0.05, 0.12])
    qvel = np.array([-8.0, 12.0, 0.0, 0.0])
    ours.set_state(qpos, qvel)
    theirs.set_state(qpos, qvel)
    for _ in range(30):
        action = rng.uniform(-1, 1, 2).astype(np.float32)
        np.testing.assert_array_equal(ours.step(action)[0], theirs.step(action)[0])


def test_two_link_initial_state_distribution_is_reacher_v5s():
    env = PlanarReacherEnv()
    starts = np.array([env.reset(seed=s)[0] for s in range(300)])
    q = np.arctan2(starts[:, 2:4], starts[:, :2])
    assert np.abs(q).max() <= 0.1 and np.abs(q).max() > 0.09
    assert np.abs(starts[:, 6:8]).max() <= 0.005
    radius = np.linalg.norm(starts[:, 4:6], axis=1)
    assert radius.max() < 0.2 and radius.max() > 0.18


def test_registered_ids_and_episode_length():
    env = gym.make("PlanarReacher-v0")
    env.reset(seed=0)
    steps, truncated = 0, False
    while not truncated:
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        assert not terminated
        steps += 1
    assert steps == 50
    assert isinstance(env.unwrapped, PlanarReacherEnv)
    assert gym.spec("PlanarReacherGoal-v0").max_episode_steps == 50
    assert max_episode_steps(env) == max_episode_steps(PlanarReacherGoalEnv()) == 50


# --- the N-link arm ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("n_links", "link_lengths"), [(1, None), (3, None), (4, (0.3, 0.2, 0.2, 0.1)), (6, None)]
)
def test_observation_layout_and_fingertip_follow_the_arm_spec(n_links, link_lengths):
    env = PlanarReacherEnv(n_links=n_links, link_lengths=link_lengths)
    arm = env.unwrapped.arm
    assert arm.n_joints == n_links and arm.base == (0.0, 0.0)
    if link_lengths is None:
        assert sum(arm.link_lengths) == pytest.approx(0.2)
    obs, _ = env.reset(seed=1)
    assert obs.shape == (3 * n_links + 4,) and obs.dtype == np.float64
    rng = np.random.default_rng(n_links)
    q = rng.uniform(-2.5, 2.5, n_links)
    qdot = rng.uniform(-1, 1, n_links)
    target = np.array([0.05, -0.1])
    env.set_state(np.concatenate([q, target]), np.concatenate([qdot, [0.0, 0.0]]))
    # MuJoCo's chain and ArmSpec's forward kinematics agree (q[0] absolute, q[i] relative).
    np.testing.assert_allclose(env.fingertip, arm.forward_kinematics(q).tool_tip, atol=1e-12)
    obs = env._get_obs()
    n = n_links
    np.testing.assert_allclose(obs[:n], np.cos(q))
    np.testing.assert_allclose(obs[n : 2 * n], np.sin(q))
    np.testing.assert_allclose(obs[2 * n : 2 * n + 2], target)
    np.testing.assert_allclose(obs[2 * n + 2 : 3 * n + 2], qdot)
    np.testing.assert_allclose(obs[3 * n + 2 :], env.fingertip - target, atol=1e-12)
    _, reward, _, _, info = env.step(np.zeros(n, dtype=np.float32))
    assert info["reward_ctrl"] == 0.0
    assert reward == info["reward_dist"] == pytest.approx(-np.linalg.norm(env.fingertip - target))


@pytest.mark.parametrize("n_links", [2, 3, 6])
def test_pose_control_reaches_and_holds_the_pose(n_links):
    env = PlanarReacherEnv(n_links=n_links, control="pose")
    rng = np.random.default_rng(n_links)
    for k in range(4):
        env.reset(seed=k)
        action = rng.uniform(-1, 1, n_links).astype(np.float32)
        want = env.arm.forward_kinematics(env.arm.denormalize(action)).tool_tip
        for _ in range(30):  # 0.6 s
            env.step(action)
        assert np.linalg.norm(env.fingertip - want) < 0.01
        for _ in range(20):
            _, _, _, _, info = env.step(action)
        assert np.linalg.norm(env.fingertip - want) < 0.002
        np.testing.assert_allclose(env.joint_angles, env.arm.denormalize(action), atol=0.01)
        assert abs(info["reward_ctrl"]) < 1e-3  # holding a pose costs (almost) no torque


def test_pose_control_penalises_the_servo_torque():
    env = PlanarReacherEnv(control="pose")
    env.reset(seed=0, options={"joint_angles": [0.0, 0.0]})
    # A far target: both servos saturate at max_torque, each costing 1 (normalised torque).
    _, _, _, _, info = env.step(np.array([1.0, -1.0], dtype=np.float32))
    assert info["reward_ctrl"] == pytest.approx(-2.0)


def test_actions_are_clipped_and_bad_actions_raise():
    env = PlanarReacherEnv(n_links=3)
    env.reset(seed=0)
    state = (env.data.qpos.copy(), env.data.qvel.copy())
    big = env.step(np.array([5.0, -3.0, 0.5]))
    env.set_state(*state)
    clipped = env.step(np.array([1.0, -1.0, 0.5]))
    np.testing.assert_array_equal(big[0], clipped[0])
    assert big[1] == clipped[1]
    for bad in ([np.nan, 0, 0], [0, np.inf, 0], [0, 0, -np.inf]):
        with pytest.raises(ValueError, match="finite"):
            env.step(np.array(bad))
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        env.step(np.zeros(2))


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"n_links": 0}, "n_links"),
        ({"n_links": 2.5}, "n_links"),
        ({"n_links": True}, "n_links"),
        ({"n_links": 3, "link_lengths": (0.1, 0.1)}, "link_lengths"),
        ({"link_lengths": (0.1, -0.1)}, "link_lengths"),
        ({"control": "velocity"}, "control"),
        ({"render_mode": "depth_array"}, "render_mode"),
        ({"reward_dist_weight": -1.0}, "reward_dist_weight"),
        ({"reward_control_weight": float("nan")}, "reward_control_weight"),
        ({"frame_skip": 0}, "frame_skip"),
        ({"fingertip_offset": 0.0}, "fingertip_offset"),
        ({"joint_limits": ((0.0, 1.0),)}, "joint_limits"),
        ({"target_radius": 0.5}, "target_radius"),
        ({"target_radius": 0.0}, "target_radius"),
        ({"max_torque": 0.0}, "max_torque"),
        ({"pose_kp": -1.0}, "pose_kp"),
        ({"pose_kv": float("inf")}, "pose_kv"),
        ({"reset_noise_scale": -0.1}, "reset_noise_scale"),
        ({"width": 0}, "width"),
    ],
)
def test_bad_arguments_raise_value_error_naming_them(kwargs, name):
    with pytest.raises(ValueError, match=name):
        PlanarReacherEnv(**kwargs)


def test_goal_arguments_and_reset_options_are_checked():
    with pytest.raises(ValueError, match="reward_type"):
        PlanarReacherGoalEnv(reward_type="shaped")
    with pytest.raises(ValueError, match="distance_threshold"):
        PlanarReacherGoalEnv(distance_threshold=0.0)
    env = PlanarReacherEnv(n_links=3)
    obs, _ = env.reset(seed=0, options={"joint_angles": [0.1, 0.2, 0.3], "target": [0.1, 0.0]})
    np.testing.assert_allclose(env.joint_angles, [0.1, 0.2, 0.3])
    np.testing.assert_allclose(obs[6:8], [0.1, 0.0])
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(options={"pose": [0, 0, 0]})
    with pytest.raises(ValueError, match="target"):
        env.reset(options={"target": [1.0, 0.0]})
    # "condition", the option every CoachGAN arm env takes, is the target
    obs, _ = env.reset(seed=0, options={"condition": [0.0, 0.1]})
    start, stop = env.condition_slice
    np.testing.assert_allclose(obs[start:stop], [0.0, 0.1])
    with pytest.raises(ValueError, match="'condition' or 'target', not both"):
        env.reset(options={"condition": [0.0, 0.1], "target": [0.1, 0.0]})


@pytest.mark.parametrize("env_id", ["PlanarReacher-v0", "PlanarReacherGoal-v0"])
@pytest.mark.parametrize("n_links", [1, 2, 3, 6])
@pytest.mark.parametrize("control", ["torque", "pose"])
def test_gymnasium_and_sb3_env_checkers_pass(env_id, n_links, control):
    env = gym.make(env_id, n_links=n_links, control=control)
    with warnings.catch_warnings():
        # Both checkers warn about the unbounded joint speeds (as for Reacher-v5).
        warnings.filterwarnings("ignore", message=".*infinity.*")
        # The made env's spec would re-make it in every render mode, "human" needing a display;
        # rendering is checked below.
        gym_check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped)


def test_gymnasium_checker_renders_rgb_array():
    with PlanarReacherEnv(n_links=3, render_mode="rgb_array") as env, warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*(infinity|spec).*")
        gym_check_env(env)


@pytest.mark.parametrize("env_id", ["PlanarReacher-v0", "PlanarReacherGoal-v0"])
def test_seeding_is_repeatable(env_id):
    def rollout(seed):
        env = gym.make(env_id, n_links=3)
        obs, _ = env.reset(seed=seed)
        out = [gym.spaces.flatten(env.observation_space, obs)]
        for t in range(60):  # across the 50-step truncation
            obs, reward, _, truncated, _ = env.step(np.full(3, math.sin(t), dtype=np.float32))
            out.append(np.append(gym.spaces.flatten(env.observation_space, obs), reward))
            if truncated:
                obs, _ = env.reset()
                out.append(gym.spaces.flatten(env.observation_space, obs))
        return out

    a, b, c = rollout(3), rollout(3), rollout(4)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not np.array_equal(a[0], c[0])


def test_pickle_rebuilds_the_env_from_its_arguments():
    env = PlanarReacherGoalEnv(n_links=4, control="pose", reward_type="dense")
    again = pickle.loads(pickle.dumps(env))
    assert again.arm == env.arm and again.control == "pose" and again.reward_type == "dense"


# --- rendering -----------------------------------------------------------------------------------


def _pixel(env, img, xy):
    """Row, column of world point ``xy`` (on the arm's plane) in a ``top`` camera image."""
    height = env.model.cam_pos[env.model.camera("top").id, 2] - 0.01
    half = height * math.tan(math.radians(22.5))
    h, w = img.shape[:2]
    return int(round(h / 2 - xy[1] / half * h / 2)), int(round(w / 2 + xy[0] / half * w / 2))


@pytest.mark.parametrize(("n_links", "link_lengths"), [(2, None), (5, (0.2, 0.2, 0.1, 0.1, 0.1))])
def test_rgb_array_render_is_a_top_down_picture_of_the_arm(n_links, link_lengths):
    env = PlanarReacherEnv(
        n_links=n_links, link_lengths=link_lengths, render_mode="rgb_array", width=240, height=240
    )
    env.reset(seed=0, options={"joint_angles": np.full(n_links, 0.5)})
    with env:
        img = env.render()
    assert img.shape == (240, 240, 3) and img.dtype == np.uint8
    assert img.std() > 10  # not a blank image
    rgb = img.astype(int)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    target = rgb[_pixel(env, img, env.target)]
    tip = rgb[_pixel(env, img, env.fingertip)]
    middle = env.arm.forward_kinematics(env.joint_angles).joints[:2].mean(axis=0)
    link = rgb[_pixel(env, img, middle)]  # the middle of the first link
    assert target[0] > target[1] + 30 and target[0] > target[2] + 30, target  # red
    assert tip[1] > tip[0] + 40, tip  # green
    assert link[2] > link[0] + 30, link  # blue
    # The whole arm (any N, any lengths) and the walls are in the picture.
    assert ((b > r + 30) & (b > g)).sum() > 50
    fk = env.arm.forward_kinematics(env.joint_angles)
    for p in fk.joints:
        row, col = _pixel(env, img, p)
        assert 0 <= row < 240 and 0 <= col < 240
    wall = 0.3 * sum(env.arm.link_lengths) / 0.2  # the arena scales with the arm
    for y in np.linspace(-wall, wall, 7):
        for xy in ((-wall, y), (wall, y), (y, -wall), (y, wall)):
            row, col = _pixel(env, img, xy)
            assert 0 < min(row, col) and max(row, col) < 239  # inside, with a margin
            assert r[row, col] > g[row, col] + 20, rgb[row, col]  # the pink walls
    assert env._renderer is None  # closed


def test_render_after_close_opens_a_new_renderer_and_an_unclosed_env_is_collected():
    with PlanarReacherEnv(render_mode="rgb_array", width=64, height=64) as env:
        env.reset(seed=0)
        first = env.render()
        env.close()
        assert env._renderer is None
        np.testing.assert_array_equal(env.render(), first)
    assert env._renderer is None
    # Nothing but the env holds its renderer (the exit hook's registry is weak): dropped
    # unclosed, the env is collected, and its renderer with it.
    env = PlanarReacherEnv(render_mode="rgb_array", width=64, height=64)
    env.reset(seed=0)
    env.render()
    renderer = weakref.ref(env._renderer)
    env = weakref.ref(env)
    gc.collect()
    assert env() is None and renderer() is None


@pytest.mark.skipif(
    not sys.platform.startswith("linux") or bool(os.environ.get("DISPLAY")), reason="has display"
)
def test_human_render_without_display_raises_instead_of_aborting():
    env = PlanarReacherEnv(render_mode="human")
    with pytest.raises(RuntimeError, match="display"):
        env.reset(seed=0)


# --- goal-conditioned variant --------------------------------------------------------------------


@pytest.mark.parametrize("reward_type", ["sparse", "dense"])
def test_goal_env_rewards_match_compute_reward_in_a_batch(reward_type):
    env = gym.make("PlanarReacherGoal-v0", n_links=3, control="pose", reward_type=reward_type)
    goal_env = env.unwrapped
    pose = np.array([0.5, 0.8, -0.6])
    obs, info = env.reset(
        seed=0, options={"target": goal_env.arm.forward_kinematics(pose).tool_tip}
    )
    assert set(obs) == {"observation", "achieved_goal", "desired_goal"}
    assert obs["observation"].shape == (9,)
    assert goal_env.distance_threshold == pytest.approx(0.02)
    achieved, desired, rewards, successes = [], [], [], []
    for t in range(50):  # from afar onto the target: the first steps fail, the last succeed
        offset = max(0.0, 1.0 - t / 25) * np.array([0.4, -0.3, 0.3])
        obs, reward, terminated, _, info = env.step(
            (goal_env.arm.normalize(pose) + offset).astype(np.float32)
        )
        assert not terminated
        assert reward == goal_env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
        np.testing.assert_allclose(obs["achieved_goal"], goal_env.fingertip)
        np.testing.assert_allclose(obs["desired_goal"], goal_env.target)
        achieved.append(obs["achieved_goal"])
        desired.append(obs["desired_goal"])
        rewards.append(reward)
        successes.append(info["is_success"])
    achieved, desired = np.array(achieved), np.array(desired)
    d = np.linalg.norm(achieved - desired, axis=1)
    batch = goal_env.compute_reward(achieved, desired, [{}] * 50)
    assert batch.shape == (50,)
    np.testing.assert_array_equal(batch, rewards)
    np.testing.assert_array_equal(successes, (d <= 0.02).astype(float))
    assert 5 < sum(successes) < 45
    # Relabelled with achieved goals of later steps (what HER does), every reward is recomputed.
    relabelled = goal_env.compute_reward(achieved[:-5], achieved[5:], None)
    want = np.linalg.norm(achieved[:-5] - achieved[5:], axis=1)
    if reward_type == "sparse":
        np.testing.assert_array_equal(relabelled, np.where(want > 0.02, -1.0, 0.0))
    else:
        np.testing.assert_allclose(relabelled, -want)
    # Batches of any shape.
    assert goal_env.compute_reward(
        achieved.reshape(5, 10, 2), desired.reshape(5, 10, 2), None
    ).shape == (5, 10)


def test_goal_env_success_when_the_fingertip_is_on_the_target():
    env = PlanarReacherGoalEnv(control="pose")
    q = np.array([0.4, 0.9])
    target = env.arm.forward_kinematics(q).tool_tip
    env.reset(seed=0, options={"target": target})
    action = env.arm.normalize(q).astype(np.float32)
    for _ in range(50):
        obs, reward, _, _, info = env.step(action)
    assert info["is_success"] == 1.0 and reward == 0.0 and info["distance"] < 0.002


def test_her_trains_td3_on_the_goal_env():
    from stable_baselines3 import TD3, HerReplayBuffer

    env = gym.make("PlanarReacherGoal-v0", n_links=3)
    model = TD3(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future"},
        learning_starts=100,
        batch_size=64,
        policy_kwargs={"net_arch": [32, 32]},
        seed=0,
        device="cpu",
    )
    model.learn(total_timesteps=300)
    buffer = model.replay_buffer
    assert buffer.size() == 300  # one buffer row per step of the single env
    samples = buffer.sample(256)
    desired = samples.observations["desired_goal"].numpy()
    achieved_next = samples.next_observations["achieved_goal"].numpy()
    # HER's stored and relabelled rewards are the env's reward of the (new) goals...
    want = env.unwrapped.compute_reward(achieved_next, desired, None)
    np.testing.assert_allclose(samples.rewards.numpy().ravel(), want)
    # ...and most goals are relabelled: they are no longer the episode's target.
    original = buffer.next_observations["desired_goal"][: buffer.size(), 0]
    is_original = (np.abs(desired[:, None, :] - original[None]).max(axis=-1) < 1e-6).any(axis=1)
    assert 0.5 < 1 - is_original.mean() < 1.0
    action = model.predict(env.reset(seed=1)[0], deterministic=True)[0]
    assert action.shape == (3,) and np.all(np.abs(action) <= 1)


# --- success and the ISV of reaching -------------------------------------------------------------


@pytest.mark.parametrize("env_class", [PlanarReacherEnv, PlanarReacherGoalEnv])
def test_info_reports_the_first_step_within_the_goal_radius(env_class):
    env = env_class(n_links=3, control="pose")
    q = np.array([0.6, -0.9, 1.2])
    target = env.arm.forward_kinematics(q).tool_tip
    env.reset(seed=0, options={"target": target})
    action = env.arm.normalize(q).astype(np.float32)
    infos = [env.step(action)[-1] for _ in range(50)]
    first = next(t for t, info in enumerate(infos) if info["is_success"])
    assert 1 <= first < 40  # the servos bring the fingertip in within the episode
    for t, info in enumerate(infos):
        assert info["is_success"] == float(info["distance"] <= 0.02)
        assert info["goal_reached"] == (t >= first)
        assert info["goal_step"] == (first + 1 if t >= first else -1)
        assert ("fingertip_at_goal" in info) == (t >= first)
    at_goal = infos[first]
    np.testing.assert_array_equal(infos[-1]["fingertip_at_goal"], at_goal["fingertip_at_goal"])
    np.testing.assert_array_equal(infos[-1]["goal_joint_angles"], at_goal["goal_joint_angles"])
    assert np.linalg.norm(at_goal["fingertip_at_goal"] - target) == pytest.approx(
        at_goal["distance"]
    )
    assert infos[-1]["distance"] < 0.002  # held there: the last steps sit on the target
    # A reset starts the count again; a far target is never reached.
    env.reset(options={"target": -target, "joint_angles": q})
    for _ in range(50):
        info = env.step(action)[-1]
    assert not info["goal_reached"] and info["goal_step"] == -1
    assert "fingertip_at_goal" not in info


def test_condition_space_and_slice_locate_the_target():
    env = PlanarReacherEnv(n_links=4, control="pose", target_radius=0.15)
    assert env.condition_space == gym.spaces.Box(-0.15, 0.15, (2,), np.float64)
    start, stop = env.condition_slice
    for seed in range(20):
        obs, _ = env.reset(seed=seed)
        np.testing.assert_array_equal(obs[start:stop], env.target)
        assert env.condition_space.contains(obs[start:stop])
    assert PlanarReacherGoalEnv().condition_slice is None  # no flat observation
    assert PlanarReacherEnv(distance_threshold=0.05).distance_threshold == 0.05
    assert PlanarReacherEnv(link_lengths=(0.2, 0.2)).distance_threshold == pytest.approx(0.04)
    with pytest.raises(ValueError, match="distance_threshold"):
        PlanarReacherEnv(distance_threshold=-1.0)
