"""The arm-env protocol and the transfer API, on the registered arm envs and on an env written
here from scratch (as a user would write their own)."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

import coachgan_envs  # noqa: F401  (registers the ids)
from coachgan_envs import ArmSpec
from coachgan_sb3.coachgan import AnalyticFK, CoachGANStudent
from coachgan_sb3.coachgan.protocol import ArmEnv, arm_env_description
from coachgan_sb3.coachgan.transfer import (
    VALIDATION_SEED_OFFSET,
    ISVSamples,
    fit_teacher,
    record_isv,
    score,
    teach_student,
)

LOW, HIGH = np.array([0.3, 0.3]), np.array([0.6, 0.6])


class PointAtTarget(gym.Env):
    """A 2-link arm at the origin must put its tool tip within 5 cm of the target."""

    control = "pose"
    condition_slice = (0, 2)
    condition_space = spaces.Box(LOW, HIGH, dtype=np.float64)
    observation_space = spaces.Box(0.0, 1.0, (2,), np.float32)

    def __init__(self, link_lengths=(0.5, 0.4)):
        self.arm = ArmSpec(link_lengths, tool_length=0.1, base=(0.0, 0.0))
        self.action_space = spaces.Box(-1.0, 1.0, (self.arm.n_joints,), np.float32)
        self.condition = LOW.copy()

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        target = (options or {}).get("condition")
        if target is None:
            target = self.np_random.uniform(LOW, HIGH)
        self.condition = np.array(target, dtype=np.float64)
        return self.condition.astype(np.float32), {}

    def step(self, action):
        tip = self.arm.forward_kinematics(self.arm.denormalize(np.clip(action, -1, 1))).tool_tip
        distance = float(np.linalg.norm(tip - self.condition))
        info = {"tool_tip": tip, "distance": distance, "is_success": distance < 0.05}
        return self.condition.astype(np.float32), -distance, True, False, info


class InverseKinematics:
    """An expert for the 2-link PointAtTarget: the closed-form elbow-down solution, with some
    noise on the first joint when not deterministic (so some episodes fail)."""

    def __init__(self, arm: ArmSpec, noise: float = 0.0, seed: int = 0):
        self.arm, self.noise = arm, noise
        self.rng = np.random.default_rng(seed)

    def predict(self, obs, deterministic=False):
        a, b = self.arm.link_lengths[0], self.arm.link_lengths[1] + self.arm.tool_length
        x, y = float(obs[0]), float(obs[1])
        elbow = -np.arccos(np.clip((x * x + y * y - a * a - b * b) / (2 * a * b), -1, 1))
        shoulder = np.arctan2(y, x) - np.arctan2(b * np.sin(elbow), a + b * np.cos(elbow))
        if not deterministic:
            shoulder += self.rng.normal(0.0, self.noise)
        q = self.arm.clip(np.array([shoulder, elbow]))
        return self.arm.normalize(q).astype(np.float32), None


# --- the protocol --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("env_id", "kwargs", "condition_slice"),
    [
        ("Tennis2D-v0", {"n_joints": 5}, (19, 24)),
        ("PlanarReacher-v0", {"n_links": 3}, (6, 8)),
    ],
)
def test_registered_pose_envs_follow_the_protocol(env_id, kwargs, condition_slice):
    env = gym.make(env_id, control="pose", **kwargs)
    assert isinstance(env.unwrapped, ArmEnv)
    description = arm_env_description(env)
    assert description.condition_slice == condition_slice
    assert description.arm is env.unwrapped.arm
    condition = env.unwrapped.condition_space.low + 0.25 * (
        env.unwrapped.condition_space.high - env.unwrapped.condition_space.low
    )
    obs, _ = env.reset(seed=0, options={"condition": condition})
    start, stop = description.condition_slice
    np.testing.assert_allclose(obs[start:stop], condition, rtol=1e-6)
    np.testing.assert_array_equal(env.unwrapped.condition, condition)


@pytest.mark.parametrize(
    ("make_env", "control", "match"),
    [
        (lambda: gym.make("Pendulum-v1"), "pose", "has no arm, control, condition_space"),
        (lambda: gym.make("Tennis2D-v0"), "pose", r"control='pose', got 'velocity'"),
        (lambda: gym.make("PlanarReacherGoal-v0"), None, "flat Box observation"),
    ],
)
def test_protocol_refusals_name_what_is_needed(make_env, control, match):
    with pytest.raises(ValueError, match=match):
        arm_env_description(make_env(), control=control)


def test_an_env_written_from_scratch_follows_the_protocol():
    env = PointAtTarget()
    assert isinstance(env, ArmEnv) and arm_env_description(env).condition_dim == 2
    assert arm_env_description(gym.make("Tennis2D-v0"), control=None).control == "velocity"


# --- the transfer API ----------------------------------------------------------------------------


def test_record_isv_keeps_the_episodes_that_succeeded():
    env = PointAtTarget()
    expert = InverseKinematics(env.arm, noise=0.15)
    samples = record_isv(expert, env, 60, columns=["tool_tip", "distance"], seed=3)
    assert 10 < len(samples) < 60  # the noisy expert fails some episodes, which are dropped
    assert samples.condition.shape == (len(samples), 2)
    assert samples.columns["tool_tip"].shape == (len(samples), 2)
    assert np.all(samples.columns["distance"] < 0.05)
    np.testing.assert_allclose(samples.columns["tool_tip"], samples.condition, atol=0.05)
    assert samples.isv(["distance", "tool_tip"]).shape == (len(samples), 3)
    # Recorded conditions are the episodes' own, reproducible from the seed
    again = record_isv(InverseKinematics(env.arm, noise=0.15), env, 60, ["tool_tip"], seed=3)
    np.testing.assert_array_equal(again.condition, samples.condition)
    everything = record_isv(expert, env, 20, ["tool_tip"], keep=lambda info: True)
    assert len(everything) == 20


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"columns": []}, "at least one ISV entry"),
        ({"columns": ["bat_position"]}, r"no \['bat_position'\]"),
        ({"columns": ["tool_tip"], "n_episodes": 0}, "n_episodes must be an integer >= 1"),
    ],
)
def test_record_isv_refusals(kwargs, match):
    env = PointAtTarget()
    with pytest.raises(ValueError, match=match):
        record_isv(InverseKinematics(env.arm), env, **{"n_episodes": 3, **kwargs})


def test_isv_samples_refuse_unknown_columns():
    samples = ISVSamples(np.zeros((3, 2)), {"tool_tip": np.zeros((3, 2))})
    with pytest.raises(ValueError, match=r"among \['tool_tip'\]"):
        samples.isv(["fingertip"])


def test_the_transfer_teaches_a_3_link_student_it_never_let_play():
    expert_env, student_env = PointAtTarget(), PointAtTarget(link_lengths=(0.4, 0.3, 0.2))
    expert = InverseKinematics(expert_env.arm)
    samples = record_isv(expert, expert_env, 400, ["tool_tip"], deterministic=True, seed=1)
    teacher = fit_teacher(samples, n_steps=300, hidden=(64, 64))
    assert teacher.condition_dim == 2 and teacher.sample_dim == 2

    fk = AnalyticFK(student_env.arm, point="tool_tip")
    student = teach_student(student_env, teacher, fk, n_steps=400, n_conditions=512)
    untrained = teach_student(student_env, teacher, fk, n_steps=0)
    assert isinstance(student, CoachGANStudent) and student.num_timesteps == 400

    targets = np.random.default_rng(7).uniform(LOW, HIGH, size=(100, 2))
    assert score(expert, expert_env, targets) == 1.0
    trained, before = score(student, student_env, targets), score(untrained, student_env, targets)
    assert trained > 0.5 > before + 0.3
    # Scores are reproducible: the poses are sampled with a seeded generator
    assert score(student, student_env, targets) == trained


def test_restarts_go_on_with_the_student_the_teacher_scores_highest_after_the_screen():
    expert_env, student_env = PointAtTarget(), PointAtTarget(link_lengths=(0.4, 0.3, 0.2))
    samples = record_isv(InverseKinematics(expert_env.arm), expert_env, 300, ["tool_tip"])
    teacher = fit_teacher(samples, n_steps=100, hidden=(32, 32))
    fk = AnalyticFK(student_env.arm, point="tool_tip")
    kwargs = {"n_conditions": 256, "seed": 4}
    best = teach_student(
        student_env, teacher, fk, n_steps=60, restarts=3, screen_steps=20, **kwargs
    )
    assert best.seed in (4, 5, 6) and best.num_timesteps == 60
    # The validation conditions teach_student draws: 512 resets, the first seeded
    validation = []
    for i in range(512):
        student_env.reset(seed=4 + VALIDATION_SEED_OFFSET if i == 0 else None)
        validation.append(student_env.condition.copy())
    screened = {
        seed: teach_student(
            student_env, teacher, fk, n_steps=20, **{**kwargs, "seed": seed}
        ).verdict(np.array(validation), seed=4)
        for seed in (4, 5, 6)
    }
    assert best.seed == max(screened, key=screened.get)
    with pytest.raises(ValueError, match="restarts must be an integer >= 1"):
        teach_student(student_env, teacher, fk, restarts=0)
