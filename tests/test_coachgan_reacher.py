"""CoachGAN on the planar reachers: the pieces that let a student learn from a reaching teacher."""

import json
import zipfile

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces
from helpers import StepCounter, rewrite_zip_member

import coachgan_envs  # noqa: F401  (registers the ids)
from coachgan_envs.datasets import GOAL_SCHEMA, GoalISVDataset, ISVDataset, ISVDatasetError
from coachgan_envs.reacher.mjcf import reacher_arm
from coachgan_envs.reacher.planar import PlanarReacherEnv
from coachgan_envs.wrappers import GoalISVRecorder
from coachgan_sb3 import AnalyticFK, CoachGANPolicy, CoachGANStudent, ConditionalWGANGP
from coachgan_sb3.coachgan.reacher.evaluation import reach_with_held_poses, reach_with_policy
from coachgan_sb3.serialization import build_module, module_spec


def disc_goals(n: int, seed: int, radius: float = 0.2) -> np.ndarray:
    rng = np.random.default_rng(seed)
    r, a = radius * np.sqrt(rng.uniform(0, 1, n)), rng.uniform(-np.pi, np.pi, n)
    return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)


# --- AnalyticFK's points -------------------------------------------------------------------------


@pytest.mark.parametrize("n_links", [2, 3, 4])
def test_analytic_fk_points_match_the_arm_spec(n_links):
    arm = reacher_arm(n_links)
    q = arm.sample_poses(np.random.default_rng(n_links), 64)
    kin = arm.forward_kinematics(q)
    for point, want in (
        ("tool_center", kin.tool_center),
        ("tool_tip", kin.tool_tip),
        ("effector", kin.effector),
    ):
        fk = AnalyticFK(arm, point=point)
        np.testing.assert_allclose(fk(None, torch.as_tensor(q)).numpy(), want, atol=1e-12)
        got = fk(None, torch.as_tensor(q, dtype=torch.float32)).numpy()
        assert np.abs(got - want).max() < 1e-5  # what a student trains on
        rebuilt = build_module(module_spec(fk))
        assert rebuilt.point == point and rebuilt.get_config() == fk.get_config()
    # The fingertip of the MuJoCo model is the tool tip.
    env = PlanarReacherEnv(n_links=n_links)
    fk = AnalyticFK(arm, point="tool_tip")
    for pose in q[:5]:
        env.set_state(np.concatenate([pose, [0.1, 0.0]]), np.zeros(n_links + 2))
        assert np.abs(fk(None, torch.as_tensor(pose[None])).numpy()[0] - env.fingertip).max() < 1e-5
    # The default, and configs saved before ``point`` existed, give the tool centre.
    assert AnalyticFK(arm).point == "tool_center"
    assert AnalyticFK.from_config({"arm": arm.to_dict()}).point == "tool_center"
    with pytest.raises(ValueError, match="point"):
        AnalyticFK(arm, point="elbow")


# --- the condition's place in the observation ----------------------------------------------------


def test_policy_reads_the_condition_where_the_env_says():
    box = spaces.Box(-np.inf, np.inf, (10,))
    action = spaces.Box(-1, 1, (3,))
    kwargs = {"lr_schedule": lambda _: 1e-3, "condition_low": [-1, -1], "condition_high": [1, 1]}
    obs = torch.arange(20.0).reshape(2, 10)
    default = CoachGANPolicy(box, action, **kwargs)
    assert default.condition_slice == (8, 10)
    assert torch.equal(default.extract_condition(obs), obs[:, 8:])
    placed = CoachGANPolicy(box, action, condition_slice=(4, 6), **kwargs)
    assert torch.equal(placed.extract_condition(obs), obs[:, 4:6])
    assert placed._get_constructor_parameters()["condition_slice"] == [4, 6]
    # Only the condition entries move the output.
    inside = torch.zeros(10)
    inside[4:6] = 1.0
    a = placed(obs, deterministic=True)
    assert torch.equal(placed(obs + (1 - inside), deterministic=True), a)
    assert not torch.equal(placed(obs + inside, deterministic=True), a)
    for bad in ((4, 7), (9, 11), (-2, 0), (6, 4)):
        with pytest.raises(ValueError, match="condition_slice"):
            CoachGANPolicy(box, action, condition_slice=bad, **kwargs)
    with pytest.raises(ValueError, match="flat Box"):
        CoachGANPolicy(spaces.Dict({"x": box}), action, **kwargs)


# --- a student taught to reach -------------------------------------------------------------------


@pytest.fixture(scope="module")
def teacher() -> ConditionalWGANGP:
    """A teacher of fingertips at the goal (within 3 mm of it), as a reaching expert leaves them."""
    goals = disc_goals(2000, seed=0)
    fingertips = goals + np.random.default_rng(1).normal(0, 0.003, goals.shape)
    torch.manual_seed(0)
    teacher = ConditionalWGANGP(2, 2, hidden=(64, 64), learning_rate=1e-3, batch_size=128)
    teacher.fit(goals, fingertips, n_steps=150, generator=torch.Generator().manual_seed(0))
    return teacher


def reacher_student(teacher, n_links=3):
    env = StepCounter(gym.make("PlanarReacher-v0", n_links=n_links, control="pose"))
    arm = env.unwrapped.arm
    student = CoachGANStudent(
        "MlpPolicy",
        env,
        teacher=teacher,
        isv_map=AnalyticFK(arm, point="tool_tip"),
        seed=0,
        policy_kwargs={"net_arch": [64, 64]},
        n_conditions=1024,
    )
    return student, env


def test_reacher_student_learns_to_reach_without_stepping_its_env(teacher):
    student, env = reacher_student(teacher)
    assert student.condition_slice == [6, 8]
    goals = disc_goals(200, seed=2)
    arm = env.unwrapped.arm

    def fingertip_errors():
        q = student.sample_poses(goals, seed=0)
        return np.linalg.norm(arm.forward_kinematics(q).tool_tip - goals, axis=1)

    before = fingertip_errors()
    student.learn(600)
    after = fingertip_errors()
    assert env.steps == 0
    # The conditions it learned on are the targets of its env's resets.
    conditions = student._conditions.numpy()
    assert conditions.shape == (1024, 2)
    assert np.linalg.norm(conditions, axis=1).max() < 0.2
    assert conditions[:, 0].std() > 0.05 and conditions[:, 1].std() > 0.05
    assert np.median(after) < 0.25 * np.median(before)
    assert np.median(after) < 0.03
    # predict reads the target from the observation.
    obs, _ = gym.make("PlanarReacher-v0", n_links=3, control="pose").reset(seed=3)
    target = torch.as_tensor(obs[None, 6:8], dtype=torch.float32)
    with torch.no_grad():
        want = student.policy.generate(target, torch.zeros(1, student.policy.latent_dim))
    np.testing.assert_allclose(student.predict(obs, deterministic=True)[0], want[0], atol=1e-6)


def test_reacher_student_save_load_keeps_the_condition_slice(teacher, tmp_path):
    student, _ = reacher_student(teacher, n_links=4)
    student.learn(20)
    student.save(tmp_path / "student.zip")
    loaded = CoachGANStudent.load(tmp_path / "student.zip")
    assert loaded.condition_slice == [8, 10] and loaded.policy.condition_slice == (8, 10)
    assert loaded.isv_map.point == "tool_tip"
    obs = np.stack([gym.make("PlanarReacher-v0", n_links=4).reset(seed=s)[0] for s in range(9)])
    np.testing.assert_array_equal(
        loaded.predict(obs, deterministic=True)[0], student.predict(obs, deterministic=True)[0]
    )


def test_students_saved_before_condition_slice_still_load(tmp_path):
    """A Tennis2D student saved without ``condition_slice`` loads, reads its last entries, and
    takes the env (whose condition_slice says the same)."""
    env = gym.make("Tennis2D-v0", n_joints=5, control="pose")
    student = CoachGANStudent("MlpPolicy", env, seed=0)
    assert student.condition_slice == [19, 24] and student.policy.condition_slice == (19, 24)
    path = tmp_path / "student.zip"
    student.save(path)

    def without_condition_slice(content: bytes) -> bytes:
        data = json.loads(content)
        del data["condition_slice"]
        return json.dumps(data).encode()

    old = rewrite_zip_member(path, tmp_path / "old.zip", "data", without_condition_slice)
    with zipfile.ZipFile(old) as archive:
        assert "condition_slice" not in json.loads(archive.read("data"))
    loaded = CoachGANStudent.load(old)
    assert loaded.policy.condition_slice == (19, 24)
    assert CoachGANStudent.load(old, env=env).env is not None
    obs = np.stack([env.reset(seed=s)[0] for s in range(5)])
    np.testing.assert_array_equal(
        loaded.predict(obs, deterministic=True)[0], student.predict(obs, deterministic=True)[0]
    )


def test_students_saved_with_the_old_tool_names_still_load(tmp_path):
    """A student whose file names the arm's tool ``bat_length``/``bat_radius`` (and its ISV map's
    point ``bat_tip``) loads, with and without its env."""
    env = gym.make("PlanarReacher-v0", n_links=3, control="pose")
    fk = AnalyticFK(env.unwrapped.arm, point="tool_tip")
    student = CoachGANStudent("MlpPolicy", env, isv_map=fk, seed=0)
    path = tmp_path / "student.zip"
    student.save(path)

    def old_names(content: bytes) -> bytes:
        text = content.decode()
        for new, former in [("tool_length", "bat_length"), ("tool_radius", "bat_radius")]:
            text = text.replace(f'"{new}"', f'"{former}"')
        text = text.replace('"tool_tip"', '"bat_tip"')
        assert "tool_" not in text
        return text.encode()

    old = rewrite_zip_member(path, tmp_path / "old.zip", "data", old_names)
    for loaded in (CoachGANStudent.load(old), CoachGANStudent.load(old, env=env)):
        assert loaded.arm == env.unwrapped.arm and loaded.isv_map.point == "tool_tip"
    obs = np.stack([env.reset(seed=s)[0] for s in range(5)])
    np.testing.assert_array_equal(
        loaded.predict(obs, deterministic=True)[0], student.predict(obs, deterministic=True)[0]
    )


# --- recording the ISV of reaching ---------------------------------------------------------------


def recorded_episodes(n_episodes=12, env_id="PlanarReacher-v0"):
    """Episodes of a 3-link pose arm told to hold poses at, near and far from the target."""
    env = GoalISVRecorder(gym.make(env_id, n_links=3, control="pose"))
    arm = env.unwrapped.arm
    rng = np.random.default_rng(0)
    last_infos = []
    for k in range(n_episodes):
        env.reset(seed=k)
        q = arm.sample_poses(rng, 1)[0]
        offset = [0.0, 0.01, 0.1][k % 3]  # reached and held, reached, never reached
        env.unwrapped.set_state(
            np.concatenate(
                [env.unwrapped.joint_angles, arm.forward_kinematics(q).tool_tip + offset]
            ),
            np.zeros(env.unwrapped.model.nv),
        )
        action = arm.normalize(q).astype(np.float32)
        truncated = False
        while not truncated:
            *_, truncated, info = env.step(action)
        last_infos.append(info)
    env.reset()
    env.step(action)  # an unfinished episode is not recorded
    return env, last_infos


def test_goal_recorder_rows_match_the_episode_infos(tmp_path):
    env, infos = recorded_episodes()
    ds = env.dataset()
    assert len(ds) == env.n_episodes == 12 and ds.n_joints == 3
    assert ds.distance_threshold == pytest.approx(0.02) and ds.metadata["control"] == "pose"
    assert ds.metadata["env_id"] == "PlanarReacher-v0" and ds.arm == env.unwrapped.arm.to_dict()
    assert 0 < ds.goal_reached.sum() < 12
    for i, info in enumerate(infos):
        assert ds.goal_reached[i] == info["goal_reached"]
        assert ds.goal_step[i] == info["goal_step"]
        assert ds.final_distance[i] == pytest.approx(info["distance"], abs=1e-12)
        if info["goal_reached"]:
            np.testing.assert_array_equal(ds.fingertip_at_goal[i], info["fingertip_at_goal"])
            np.testing.assert_array_equal(ds.goal_joint_angles[i], info["goal_joint_angles"])
        else:
            assert np.isnan(ds.fingertip_at_goal[i]).all()
    summary = ds.summary()
    assert summary["n_reached"] == ds.reached_only().__len__() == ds.goal_reached.sum()
    assert summary["final_success_rate"] == len(ds.ended_at_goal()) / 12
    assert 1 <= summary["mean_goal_step"] <= 50
    # Saved atomically, without pickles, and read back bit for bit.
    path = env.save(tmp_path / "goal_isv")
    assert path.name == "goal_isv.npz" and [p.name for p in tmp_path.iterdir()] == [path.name]
    with np.load(path, allow_pickle=False) as npz:
        assert json.loads(npz["__meta__"].item())["schema"] == GOAL_SCHEMA
    loaded = GoalISVDataset.load(path)
    assert loaded.equals(ds)
    for name in GoalISVDataset.fields:
        a, b = getattr(loaded, name), getattr(ds, name)
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes()
    with pytest.raises(ISVDatasetError, match="schema 'coachgan.goal_isv'"):
        ISVDataset.load(path)
    assert GoalISVDataset.load(ds[:0].save(tmp_path / "empty.npz")).equals(ds[:0])


def test_goal_recorder_works_on_the_goal_env_and_refuses_others():
    env, infos = recorded_episodes(3, env_id="PlanarReacherGoal-v0")
    assert env.dataset().goal_reached.tolist() == [info["goal_reached"] for info in infos]
    with pytest.raises(TypeError, match="PlanarReacher"):
        GoalISVRecorder(gym.make("Tennis2D-v0"))


def test_goal_dataset_rejects_inconsistent_rows():
    env, _ = recorded_episodes(6)
    ds = env.dataset()
    fields = {name: np.array(getattr(ds, name)) for name in GoalISVDataset.fields}
    for change, match in (
        ({"goal_step": np.full(6, -1)}, "goal_step must be >= 1 where goal_reached"),
        ({"fingertip_at_goal": np.full((6, 2), np.nan)}, "must be finite where goal_reached"),
        ({"final_fingertip": np.full((6, 2), np.inf)}, "final_fingertip must be finite"),
        ({"condition": np.zeros((6, 3))}, r"shape \(n, 2\)"),
        ({"final_joint_angles": np.zeros((6, 2))}, "final_joint_angles must have shape"),
    ):
        with pytest.raises(ISVDatasetError, match=match):
            GoalISVDataset(**{**fields, **change}, metadata=ds.metadata)
    for metadata in ({"arm": ds.arm}, {**ds.metadata, "distance_threshold": 0.0}):
        with pytest.raises(ISVDatasetError, match="distance_threshold"):
            GoalISVDataset(**fields, metadata=metadata)


def test_reach_helpers_score_held_poses_and_policies():
    env = gym.make("PlanarReacher-v0", n_links=3, control="pose")
    arm = env.unwrapped.arm
    q = arm.sample_poses(np.random.default_rng(5), 10)
    goals = arm.forward_kinematics(q).tool_tip
    goals[5:] += 0.05  # the last five held poses miss their goal
    held = reach_with_held_poses(env, q, goals)
    assert held.final_success.tolist() == [True] * 5 + [False] * 5
    assert held.goal_reached[:5].all() and len(held) == 10

    class HeldPose:
        """Commands pose 0 to every env of the batch."""

        def predict(self, obs, deterministic=False):
            return np.tile(arm.normalize(q[0]), (len(obs), 1)).astype(np.float32), None

    # Side by side in copies of the env, the rows still come in the order of the goals.
    played = reach_with_policy(HeldPose(), env, goals[[1, 0, 2, 0, 3]], n_envs=2)
    assert played.final_success.tolist() == [False, True, False, True, False]
    np.testing.assert_array_equal(played.condition, goals[[1, 0, 2, 0, 3]])
    with pytest.raises(ValueError, match="pose-control"):
        reach_with_held_poses(gym.make("PlanarReacher-v0"), q, goals)


# --- the expert recipe -----------------------------------------------------------------------


def test_reacher_expert_recipe_trains_a_normalised_sac_her_model():
    from stable_baselines3 import SAC, HerReplayBuffer
    from stable_baselines3.common.vec_env import VecNormalize

    from coachgan_sb3.coachgan.experts import NormalizedPolicy
    from coachgan_sb3.coachgan.reacher.expert import train_expert

    tiny = {
        "buffer_size": 1000,  # the default million transitions take seconds to allocate
        "learning_starts": 100,
        "batch_size": 16,
        "policy_kwargs": {"net_arch": [16]},
    }
    model = train_expert(150, seed=1, n_links=3, **tiny)
    assert isinstance(model, SAC) and model.num_timesteps == 150
    assert isinstance(model.replay_buffer, HerReplayBuffer) and model.gamma == 0.95
    assert isinstance(model.get_env(), VecNormalize)
    env = gym.make("PlanarReacherGoal-v0", n_links=3)
    goals = disc_goals(4, seed=2, radius=env.unwrapped.target_radius)
    played = reach_with_policy(NormalizedPolicy(model), env, goals)
    assert len(played) == 4 and played.arm["n_joints"] == 3
