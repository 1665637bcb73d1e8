"""CoachGANStudent on the SB3 API, with a small teacher trained on intercepting poses."""

import math

import gymnasium as gym
import numpy as np
import pytest
import torch
from helpers import StepCounter, held_contacts
from stable_baselines3 import PPO, TD3
from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecNormalize

import coachgan_envs  # noqa: F401
from coachgan_envs import ArmSpec, LaunchRanges
from coachgan_envs.tennis.solver import find_intercepting_poses
from coachgan_envs.wrappers import ISVRecorder
from coachgan_sb3.coachgan import (
    AnalyticFK,
    CoachGANStudent,
    ConditionalWGANGP,
    ISVChain,
    LearnedFK,
    ReboundPredictor,
    TeacherTrainingCallback,
    fit_teachers,
)
from coachgan_sb3.coachgan.tennis.evaluation import interception_score, play_held_poses
from coachgan_sb3.coachgan.tennis.isv_data import held_bat_rebounds
from coachgan_sb3.mbddpg import ModelBasedDDPG
from coachgan_sb3.nn import SATURATION_BOUND


@pytest.fixture(scope="module")
def teacher() -> ConditionalWGANGP:
    """A teacher of 4-joint bat positions that intercept (found by the IK search)."""
    rng = np.random.default_rng(0)
    arm = ArmSpec.default(4)
    launches = LaunchRanges().sample(rng, 600)
    poses, found = find_intercepting_poses(arm, launches, rng, points_per_path=3, restarts=2)
    torch.manual_seed(0)
    teacher = ConditionalWGANGP(5, 2, hidden=(64, 64), learning_rate=5e-4)
    teacher.fit(launches[found], arm.tool_position(poses[found]), n_steps=300)
    return teacher


def student_env(n_joints=5):
    return StepCounter(gym.make("Tennis2D-v0", n_joints=n_joints, control="pose"))


def test_student_learns_without_stepping_its_env(teacher):
    env = student_env()
    student = CoachGANStudent(
        "MlpPolicy", env, teacher=teacher, seed=0, policy_kwargs={"net_arch": [64, 64]}
    )
    held = LaunchRanges().sample(np.random.default_rng(1), 300)
    arm5 = ArmSpec.default(5)
    before = interception_score(arm5, student.sample_poses(held), held)
    student.learn(400)
    after = interception_score(arm5, student.sample_poses(held), held)
    assert env.steps == 0
    assert student.num_timesteps == 400
    assert after > before + 0.1
    c = torch.as_tensor(held, dtype=torch.float32)
    with torch.no_grad():
        loss, score = student.student_loss(c, torch.randn(300, 16))
    assert score.mean() > 0.5


@pytest.mark.parametrize("n_joints", [3, 6])
def test_any_joint_count_learns(teacher, n_joints):
    student = CoachGANStudent("MlpPolicy", student_env(n_joints), teacher=teacher, seed=0)
    c = torch.as_tensor(LaunchRanges().sample(np.random.default_rng(2), 256), dtype=torch.float32)
    z = torch.randn(256, 16)
    with torch.no_grad():
        before, _ = student.student_loss(c, z)
    student.learn(150)
    with torch.no_grad():
        after, _ = student.student_loss(c, z)
    assert after < before
    action, _ = student.predict(student.env.reset(), deterministic=True)
    assert action.shape == (1, n_joints) and np.all(np.abs(action) <= 1)


def test_predict_gives_pose_actions_the_env_accepts(teacher):
    env = gym.make("Tennis2D-v0", n_joints=5, control="pose")
    student = CoachGANStudent("MlpPolicy", env, teacher=teacher, seed=0)
    obs, _ = env.reset(seed=0)
    action, _ = student.predict(obs, deterministic=True)
    again, _ = student.predict(obs, deterministic=True)
    assert env.action_space.contains(action)
    np.testing.assert_array_equal(action, again)
    stochastic = {tuple(student.predict(obs)[0]) for _ in range(5)}
    assert len(stochastic) > 1  # sampled noise gives different poses
    env.step(action)


def test_save_load_round_trip_gives_identical_predictions(teacher, tmp_path):
    student = CoachGANStudent("MlpPolicy", student_env(), teacher=teacher, seed=0)
    student.learn(50)
    student.save(tmp_path / "student.zip")
    loaded = CoachGANStudent.load(tmp_path / "student.zip")
    obs = np.stack([student.env.reset()[0] for _ in range(20)])
    np.testing.assert_array_equal(
        loaded.predict(obs, deterministic=True)[0], student.predict(obs, deterministic=True)[0]
    )
    torch.manual_seed(3)
    a = student.predict(obs)[0]
    torch.manual_seed(3)
    b = loaded.predict(obs)[0]
    np.testing.assert_array_equal(a, b)
    # The teacher and ISV map came back too, so learning continues.
    c = torch.as_tensor(LaunchRanges().sample(np.random.default_rng(0), 8), dtype=torch.float32)
    assert torch.equal(loaded.teacher.score(c, c[:, :2]), teacher.score(c, c[:, :2]))
    loaded.set_env(student_env())
    loaded.learn(10, reset_num_timesteps=False)
    assert loaded.num_timesteps == 60


def test_a_student_of_a_teacher_ensemble_learns_and_loads_with_it(tmp_path):
    rng = np.random.default_rng(0)
    arm = ArmSpec.default(4)
    launches = LaunchRanges().sample(rng, 300)
    poses, found = find_intercepting_poses(arm, launches, rng, points_per_path=3, restarts=1)
    ensemble = fit_teachers(
        launches[found], arm.tool_position(poses[found]), n_steps=40, members=2, hidden=(32, 32)
    )
    student = CoachGANStudent("MlpPolicy", student_env(), teacher=ensemble, seed=0)
    before = student.verdict(launches[:64])
    student.learn(150)
    assert student.verdict(launches[:64]) > before
    student.save(tmp_path / "student.zip")
    loaded = CoachGANStudent.load(tmp_path / "student.zip")
    c = torch.as_tensor(launches[:8], dtype=torch.float32)
    assert torch.equal(loaded.teacher.score(c, c[:, :2]), ensemble.score(c, c[:, :2]))
    with pytest.raises(TypeError, match="ConditionalWGANGP or a TeacherEnsemble"):
        CoachGANStudent("MlpPolicy", student_env(), teacher=AnalyticFK(arm))


def test_sb3_callbacks_and_progress_bar(teacher, tmp_path):
    eval_env = gym.make("Tennis2D-v0", n_joints=5, control="pose")
    evaluation = EvalCallback(
        eval_env, eval_freq=40, n_eval_episodes=3, log_path=str(tmp_path), verbose=0
    )
    checkpoints = CheckpointCallback(save_freq=50, save_path=str(tmp_path), name_prefix="s")
    student = CoachGANStudent("MlpPolicy", student_env(), teacher=teacher, seed=0)
    student.learn(100, callback=[evaluation, checkpoints], progress_bar=True)
    assert len(evaluation.evaluations_results) == 2
    assert np.load(tmp_path / "evaluations.npz")["timesteps"].tolist() == [40, 80]
    assert sorted(p.name for p in tmp_path.glob("s_*.zip")) == ["s_100_steps.zip", "s_50_steps.zip"]


def test_the_three_losses(teacher):
    c = torch.as_tensor(LaunchRanges().sample(np.random.default_rng(0), 64), dtype=torch.float32)
    z = torch.randn(64, 16)
    results = {}
    for loss in ("normalized", "wgan", "distance"):
        student = CoachGANStudent("MlpPolicy", student_env(), teacher=teacher, loss=loss, seed=0)
        value, score = student.student_loss(c, z)
        results[loss] = (value.item(), score.mean().item())
        q = student.pose_to_joint_angles(student.policy.generate(c, z))
        isv = student.isv_map(c, q)
    # Same seed, same networks: the same scores, three different losses of them.
    assert results["normalized"][1] == pytest.approx(results["wgan"][1])
    assert results["wgan"][0] == pytest.approx(-results["wgan"][1])
    assert results["normalized"][0] == pytest.approx(((score - 1) ** 2).mean().item(), rel=1e-5)
    with torch.no_grad():
        target = teacher.generate(c, z)
    assert results["distance"][0] == pytest.approx(
        ((isv - target) ** 2).sum(dim=-1).mean().item(), rel=1e-5
    )


def test_the_saturation_penalty_prices_outputs_in_tanhs_flat_tail(teacher):
    """The penalty is the squared excess of the pre-tanh outputs over SATURATION_BOUND, and
    learning with it brings a generator out of the tail it was pushed into."""
    c = torch.as_tensor(LaunchRanges().sample(np.random.default_rng(0), 64), dtype=torch.float32)
    z = torch.randn(64, 16)

    def saturated(penalty):
        student = CoachGANStudent(
            "MlpPolicy", student_env(), teacher=teacher, saturation_penalty=penalty, seed=0
        )
        with torch.no_grad():  # every joint's output 4 above what the weights give
            student.policy.generator[-1].bias += 4.0
        return student

    u = saturated(0.0).policy.preactivation(c, z).detach()
    excess = torch.relu(u.abs() - SATURATION_BOUND)
    assert (excess > 0).float().mean() > 0.9
    plain, priced = saturated(0.0).student_loss(c, z)[0], saturated(2.0).student_loss(c, z)[0]
    expected = 2.0 * (excess**2).sum(dim=-1).mean()
    assert (priced - plain).item() == pytest.approx(expected.item(), rel=1e-5)

    def tail_after_learning(penalty):
        student = saturated(penalty).learn(200)
        u = student.policy.preactivation(c, z).detach()
        return (u.abs() > SATURATION_BOUND).float().mean().item()

    assert tail_after_learning(1.0) < 0.1 < 0.5 < tail_after_learning(0.0)


def test_distance_warmup_descends_the_distance_loss_first(teacher):
    """``distance_warmup=k``: the first k steps are those of a ``loss="distance"`` student of
    the same seed, the next ones are the student's own loss."""

    def trained(steps, **kwargs):
        student = CoachGANStudent("MlpPolicy", student_env(), teacher=teacher, seed=3, **kwargs)
        return student.learn(steps).policy.state_dict()

    def same(a, b):
        return all(torch.equal(a[k], b[k]) for k in a)

    warm = trained(30, distance_warmup=30)
    assert same(warm, trained(30, loss="distance"))
    assert not same(warm, trained(30))
    assert not same(trained(40, distance_warmup=30), trained(40, loss="distance"))


def test_verdict_is_the_teachers_score_of_the_students_isv(teacher):
    held = LaunchRanges().sample(np.random.default_rng(2), 200)
    student = CoachGANStudent("MlpPolicy", student_env(), teacher=teacher, seed=0)
    before = student.verdict(held)
    c, q = torch.as_tensor(held, dtype=torch.float32), student.sample_poses(held)
    with torch.no_grad():
        isv = student.isv_map(c, torch.as_tensor(q, dtype=torch.float32))
        assert before == pytest.approx(teacher.score(c, isv).mean().item(), rel=1e-6)
    assert student.learn(300).verdict(held) > before + 0.3


def test_learned_isv_map_is_accepted_and_saved(teacher, tmp_path):
    fk = LearnedFK(ArmSpec.default(5), hidden=(32,))
    fk.fit(n_poses=2000, n_steps=200)
    student = CoachGANStudent("MlpPolicy", student_env(), teacher=teacher, isv_map=fk, seed=0)
    student.learn(20)
    student.save(tmp_path / "s.zip")
    loaded = CoachGANStudent.load(tmp_path / "s.zip")
    assert isinstance(loaded.isv_map, LearnedFK)
    q = torch.zeros(3, 5)
    assert torch.equal(loaded.isv_map(None, q), fk(None, q))


def small_teacher(condition_dim=5, sample_dim=2, **kwargs) -> ConditionalWGANGP:
    return ConditionalWGANGP(condition_dim, sample_dim, hidden=(8,), **kwargs)


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"loss": "l1"}, ValueError, "loss"),
        ({"learning_rate": -1.0}, ValueError, "learning_rate must be > 0"),
        ({"learning_rate": math.inf}, ValueError, "learning_rate must be finite"),
        ({"learning_rate": lambda progress: 0.0}, ValueError, r"learning_rate\(1.0\) must be > 0"),
        ({"batch_size": 0}, ValueError, "batch_size must be an integer >= 1"),
        ({"n_conditions": 2.5}, ValueError, "n_conditions must be an integer >= 1"),
        ({"stats_window_size": 0}, ValueError, "stats_window_size must be an integer >= 1"),
        ({"seed": 1.5}, ValueError, "seed must be an integer"),
        ({"isv_map": "magic"}, ValueError, "isv_map"),
        ({"teacher": "not a teacher"}, TypeError, "teacher"),
        ({"policy_kwargs": {"net_arch": [64, 0]}}, ValueError, r"net_arch\[1\] must be an int"),
        ({"policy_kwargs": {"latent_dim": 0}}, ValueError, "latent_dim must be an integer >= 1"),
        (
            {"teacher": small_teacher(condition_dim=4)},
            ValueError,
            r"teacher's condition_dim \(4\) must equal the env's condition size \(5",
        ),
        (
            {"teacher": small_teacher(sample_dim=3)},
            ValueError,
            r"isv_map gives ISV of size 2, the teacher judges ISV of size 3",
        ),
        (
            {"isv_map": AnalyticFK(ArmSpec.default(4))},
            ValueError,
            r"isv_map's AnalyticFK is built for another arm than the env's: n_joints 4 against 5",
        ),
        (
            {"isv_map": AnalyticFK(ArmSpec(link_lengths=(0.25,) * 5))},
            ValueError,
            r"AnalyticFK is built for another arm than the env's: link_lengths \[0.25, ",
        ),
        (
            {"isv_map": LearnedFK(ArmSpec.default(4), hidden=(8,))},
            ValueError,
            "isv_map's LearnedFK is built for another arm than the env's: n_joints 4 against 5",
        ),
        (
            {"isv_map": ISVChain(LearnedFK(ArmSpec.default(6), hidden=(8,)), ReboundPredictor())},
            ValueError,
            "isv_map's LearnedFK is built for another arm",
        ),
        (
            {"loss": "distance", "teacher": small_teacher(latent_dim=8)},
            ValueError,
            r"latent_dim \(16\) must equal the teacher's \(8\)",
        ),
        (
            {"distance_warmup": 10, "teacher": small_teacher(latent_dim=8)},
            ValueError,
            r"distance_warmup > 0.*latent_dim \(16\) must equal the teacher's \(8\)",
        ),
        ({"distance_warmup": -1}, ValueError, "distance_warmup must be an integer >= 0"),
        ({"saturation_penalty": -1.0}, ValueError, "saturation_penalty must be >= 0"),
        ({"saturation_penalty": math.inf}, ValueError, "saturation_penalty must be finite"),
    ],
)
def test_bad_arguments_raise(kwargs, error, match):
    with pytest.raises(error, match=match):
        CoachGANStudent("MlpPolicy", student_env(), **kwargs)


def test_matching_teacher_and_isv_maps_are_accepted():
    arm = ArmSpec.default(5)
    rebound = ISVChain(AnalyticFK(arm), ReboundPredictor(hidden=(8,)))
    for isv_map in (
        "analytic",
        AnalyticFK(arm, point="tool_tip"),
        LearnedFK(arm, hidden=(8,)),
        rebound,
    ):
        student = CoachGANStudent(
            "MlpPolicy", student_env(), teacher=small_teacher(), isv_map=isv_map
        )
        c = torch.as_tensor(LaunchRanges().sample(np.random.default_rng(0), 4), dtype=torch.float32)
        loss, score = student.student_loss(c, torch.randn(4, 16))
        assert score.shape == (4,) and torch.isfinite(loss)


@pytest.mark.parametrize(
    ("make_env", "match"),
    [
        (lambda: gym.make("Tennis2D-v0", control="velocity"), "control='pose'"),
        (
            lambda: gym.make("Pendulum-v1"),
            r"needs an arm env \(coachgan_sb3.coachgan.protocol\).*arm \(an ArmSpec\), control "
            r"\('pose'\), condition_space \(a Box\) and condition_slice.*has no arm, control, "
            r"condition_space, condition_slice",
        ),
        (lambda: gym.make("CartPole-v1"), "needs an arm env"),
        (
            lambda: VecNormalize(make_vec_env("Tennis2D-v0", env_kwargs={"control": "pose"})),
            r"VecNormalize.*raw conditions.*never steps.*without VecNormalize",
        ),
        (
            lambda: make_vec_env("Tennis2D-v0", n_envs=2, env_kwargs={"control": "pose"}),
            "one env, got a VecEnv of 2",
        ),
    ],
)
def test_envs_the_student_cannot_use_are_refused(make_env, match):
    with pytest.raises(ValueError, match=match):
        CoachGANStudent("MlpPolicy", make_env())


def test_env_is_needed_to_build_a_student():
    with pytest.raises(ValueError, match="needs an env"):
        CoachGANStudent("MlpPolicy", None)


def test_learning_without_teacher_raises():
    student = CoachGANStudent("MlpPolicy", student_env())
    with pytest.raises(ValueError, match="teacher"):
        student.learn(10)


def test_learning_from_a_never_fitted_teacher_raises():
    teacher = small_teacher()
    # Accepted at construction: it may be fitted before the student learns
    student = CoachGANStudent("MlpPolicy", student_env(), teacher=teacher)
    with pytest.raises(ValueError, match=r"teacher has never been fitted.*teacher.fit"):
        student.learn(10)
    assert student.num_timesteps == 0


def test_load_and_set_env_refuse_an_env_of_another_arm(teacher, tmp_path):
    student = CoachGANStudent("MlpPolicy", student_env(), teacher=teacher, seed=0)
    student.save(tmp_path / "student.zip")
    other = gym.make("Tennis2D-v0", n_joints=5, link_lengths=[0.25] * 5, control="pose")
    match = r"env's arm differs from the student's: link_lengths \[0.25, .*\] against \[0.3, "
    with pytest.raises(ValueError, match=match):
        CoachGANStudent.load(tmp_path / "student.zip", env=other)
    with pytest.raises(ValueError, match=match):
        student.set_env(other)
    assert student.env.get_attr("arm")[0].link_lengths == (0.3,) * 5  # left as it was
    # An env of the same arm is taken, and its resets give the conditions
    loaded = CoachGANStudent.load(tmp_path / "student.zip", env=student_env())
    loaded.learn(5)
    assert loaded.num_timesteps == 5 and loaded._conditions.shape == (4096, 5)


def test_learning_after_loading_without_env_says_how_to_give_one(tmp_path, teacher):
    CoachGANStudent("MlpPolicy", student_env(), teacher=teacher).save(tmp_path / "student.zip")
    loaded = CoachGANStudent.load(tmp_path / "student.zip")
    with pytest.raises(ValueError, match=r"pass env= to CoachGANStudent.load, or call set_env"):
        loaded.learn(10)


def test_loading_another_algorithms_file_is_refused(tmp_path):
    for algo, name in ((ModelBasedDDPG, "ModelBasedDDPG"), (TD3, "TD3")):
        algo("MlpPolicy", "Pendulum-v1", policy_kwargs={"net_arch": [8]}).save(tmp_path / name)
        with pytest.raises(
            ValueError,
            match=rf"{name} holds a model whose policy is .* not a CoachGANStudent: load it with "
            rf".*\b{name}.load",
        ):
            CoachGANStudent.load(tmp_path / name)


def test_teacher_training_callback_trains_during_ppo():
    env = ISVRecorder(gym.make("Tennis2D-v0", control="pose"))
    teacher = ConditionalWGANGP(5, 2, hidden=(32, 32))
    callback = TeacherTrainingCallback(
        teacher, train_freq=600, gradient_steps=5, min_rows=3, keep="intercepted"
    )
    model = PPO("MlpPolicy", env, n_steps=300, batch_size=100, seed=0)
    model.learn(1200, callback=callback)
    assert callback.n_trainings >= 2  # during learning and once more at its end
    assert len(callback.dataset) == env.dataset().intercepted_only().__len__()
    assert bool(teacher.fitted) and teacher.history["step"][-1] == 5 * callback.n_trainings


def test_teacher_training_callback_needs_isv_recorders():
    model = PPO("MlpPolicy", gym.make("Tennis2D-v0", control="pose"), n_steps=64, batch_size=64)
    callback = TeacherTrainingCallback(small_teacher(), train_freq=32)
    with pytest.raises(ValueError, match=r"coachgan_envs.wrappers.ISVRecorder"):
        model.learn(64, callback=callback)
    assert model.num_timesteps == 0
    with pytest.raises(ValueError, match="recent must be an integer >= 1"):
        TeacherTrainingCallback(small_teacher(), recent=0)


def test_teacher_training_callback_takes_the_isv_to_teach():
    """The teacher learns what ``isv`` picks from the gathered rows: here rebound velocities."""
    seen = []

    def rebounds(dataset):
        seen.append(len(dataset))
        return dataset.condition, dataset.rebound_velocity

    env = ISVRecorder(gym.make("Tennis2D-v0", control="pose"))
    teacher = small_teacher()
    callback = TeacherTrainingCallback(
        teacher, train_freq=10_000, gradient_steps=3, min_rows=1, keep="intercepted", isv=rebounds
    )
    PPO("MlpPolicy", env, n_steps=300, batch_size=100, seed=0).learn(600, callback=callback)
    assert seen == [len(callback.dataset)] and bool(teacher.fitted)
    assert teacher.history["step"][-1] == 3
    with pytest.raises(ValueError, match="isv must be a function"):
        TeacherTrainingCallback(small_teacher(), isv="rebound_velocity")


def test_held_bat_rebounds_replay_contacts():
    """A contact made with a held arm replays to the very same rebound."""
    recorded = held_contacts(12, seed=4)
    replayed = held_bat_rebounds(recorded)
    assert len(replayed) == len(recorded) >= 8
    np.testing.assert_array_equal(replayed.rebound_velocity, recorded.rebound_velocity)
    np.testing.assert_array_equal(replayed.condition, recorded.condition)


def test_playing_held_poses_agrees_with_the_interception_score():
    env = gym.make("Tennis2D-v0", control="pose").unwrapped
    rng = np.random.default_rng(8)
    conditions = env.launch_ranges.sample(rng, 40)
    poses, found = find_intercepting_poses(env.arm, conditions, rng)
    poses = np.where(found[:, None], poses, env.arm.sample_poses(rng, 40))
    played = play_held_poses(env, poses, conditions)
    again = play_held_poses(env, poses, conditions)
    assert played == again  # seeded: the same episodes
    action = env.arm.normalize(poses).astype(np.float32)
    held = env.arm.clip(env.arm.denormalize(action))
    assert played["interception"] == interception_score(env.arm, held, conditions)
    assert 0 < played["returned"] <= played["interception"]
    assert played["wall_error"] >= 0


def test_learning_leaves_the_teacher_untouched_and_trainable(teacher):
    before = {k: v.clone() for k, v in teacher.state_dict().items()}
    trainable = [p.requires_grad for p in teacher.parameters()]
    student = CoachGANStudent("MlpPolicy", student_env(), teacher=teacher, seed=0)
    student.learn(30)
    assert all(torch.equal(before[k], v) for k, v in teacher.state_dict().items())
    assert [p.requires_grad for p in teacher.parameters()] == trainable
    # The networks the teacher trains stay trainable; its averaged critic never is.
    assert all(
        p.requires_grad for p in (*teacher.critic.parameters(), *teacher.generator.parameters())
    )
    assert not any(p.requires_grad for p in teacher.averaged_critic.parameters())
