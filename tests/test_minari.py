"""Minari datasets of the envs' episodes: fixed info keys, the round trip of episodes and their
ISV, and Minari datasets as ModelBasedDDPG demonstrations and as a teacher's samples.

Every dataset lives under a temporary MINARI_DATASETS_PATH, with HOME pointed at an empty
temporary folder too, so nothing here can fall back to ~/.minari.
"""

import math
import sys
from types import SimpleNamespace

import gymnasium as gym
import minari
import numpy as np
import pytest
from gymnasium.wrappers import FlattenObservation

import coachgan_envs  # noqa: F401  (registers the ids)
from coachgan_envs.datasets import (
    GoalISVDataset,
    ISVDataset,
    load_minari_dataset,
    minari_observations,
    record_minari_dataset,
)
from coachgan_envs.registration import ENVS
from coachgan_envs.wrappers import FixedInfoKeys, GoalISVRecorder, ISVRecorder
from coachgan_sb3.coachgan.transfer import ISVSamples
from coachgan_sb3.mbddpg import ModelBasedDDPG
from coachgan_sb3.mbddpg.mbddpg import load_demonstrations

# Minari asks for an author, a description and so on: no dataset here is published.
pytestmark = pytest.mark.filterwarnings("ignore:`.*` is set to None:UserWarning")

TENNIS_KWARGS = {"n_joints": 4, "control": "pose"}
# The goal radius is an argument recover_environment() must give back.
GOAL_KWARGS = {"n_links": 2, "control": "pose", "distance_threshold": 0.03}


@pytest.fixture(scope="module")
def minari_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("minari")
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("MINARI_DATASETS_PATH", str(root / "datasets"))
        patch.setenv("HOME", str(root / "home"))
        yield root / "datasets"
    assert not (root / "home").exists()


def linear_policy(obs_dim: int, n_actions: int, seed: int):
    """A fixed random linear map of the observation: deterministic and without state, so two
    plays of the same seeds take the same actions."""
    weights = np.random.default_rng(seed).normal(size=(n_actions, obs_dim))
    return lambda obs: np.tanh(weights @ obs).astype(np.float32)


def reacher_expert(env: gym.Env):
    """Poses the fingertip onto goals with x > 0 (two-link inverse kinematics, the fingertip in
    line with the last link), the rest pose for the others: episodes of both kinds."""
    arm = env.unwrapped.arm
    l1, l2 = arm.link_lengths[0], arm.link_lengths[1] + arm.tool_length

    def act(obs):
        x, y = obs["desired_goal"]
        if x <= 0:
            return np.zeros(2, dtype=np.float32)
        c2 = np.clip((x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1.0, 1.0)
        q2 = math.acos(c2)
        q1 = math.atan2(y, x) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
        return arm.normalize(np.array([q1, q2])).astype(np.float32)

    return act


def play(env: gym.Env, policy, n_episodes: int, seed: int) -> SimpleNamespace:
    """Play episodes ``seed, seed + 1, ...`` as record_minari_dataset does; what they saw."""
    observations, actions, rewards = [], [], []
    for i in range(n_episodes):
        obs, _ = env.reset(seed=seed + i)
        observations.append(obs)
        done = False
        while not done:
            action = policy(obs)
            obs, reward, terminated, truncated, _ = env.step(action)
            observations.append(obs)
            actions.append(action)
            rewards.append(reward)
            done = terminated or truncated
    return SimpleNamespace(
        observations=observations, actions=np.array(actions), rewards=np.array(rewards)
    )


def episodes_of(dataset) -> SimpleNamespace:
    episodes = list(dataset.iterate_episodes())
    return SimpleNamespace(
        actions=np.concatenate([e.actions for e in episodes]),
        rewards=np.concatenate([e.rewards for e in episodes]),
        infos=[e.infos for e in episodes],
    )


@pytest.fixture(scope="module")
def tennis(minari_root):
    """Six Tennis2D episodes recorded by Minari, and the same ones through an ISVRecorder."""
    policy = linear_policy(21, 4, seed=6)  # one of its episodes returns the ball, no other hits it
    dataset = record_minari_dataset(
        "coachgan/tennis-test-v0", "Tennis2D-v0", policy, 6, env_kwargs=TENNIS_KWARGS, seed=3
    )
    recorder = ISVRecorder(gym.make("Tennis2D-v0", **TENNIS_KWARGS))
    played = play(recorder, policy, 6, seed=3)
    return SimpleNamespace(dataset=dataset, played=played, isv=recorder.dataset())


@pytest.fixture(scope="module")
def goal(minari_root):
    """Six PlanarReacherGoal episodes recorded by Minari, and the same through a recorder."""
    recorder = GoalISVRecorder(gym.make("PlanarReacherGoal-v0", **GOAL_KWARGS))
    policy = reacher_expert(recorder)
    dataset = record_minari_dataset(
        "coachgan/goal-test-v0", "PlanarReacherGoal-v0", policy, 6, env_kwargs=GOAL_KWARGS
    )
    played = play(recorder, policy, 6, seed=0)
    return SimpleNamespace(dataset=dataset, played=played, isv=recorder.dataset())


# --- fixed info keys ---------------------------------------------------------------------------


@pytest.mark.parametrize("env_id", list(ENVS))
def test_fixed_info_keys_fill_the_declared_placeholders_from_reset_on(env_id):
    env = FixedInfoKeys(gym.make(env_id, max_episode_steps=60))
    placeholders = env.unwrapped.info_placeholders()
    assert all(np.isnan(value).all() for value in placeholders.values())
    _, info = env.reset(seed=0)
    keys = set(info)
    env.action_space.seed(0)
    done = False
    while not done:
        *_, terminated, truncated, info = env.step(env.action_space.sample())
        done = terminated or truncated
        assert set(info) == keys  # the structure a DataCollector needs
        for name, placeholder in placeholders.items():
            assert np.shape(info[name]) == np.shape(placeholder)  # the env's value's, if any
    # The env left the placeholders' entries out of its own info at reset, and they are all
    # it can lack: every entry of the wrapped info is the env's or declared.
    _, bare = env.env.reset(seed=0)
    assert not set(bare) & set(placeholders)
    assert set(bare) | set(placeholders) == keys
    assert env.spec.additional_wrappers[-1].name == "FixedInfoKeys"


def test_fixed_info_keys_refuses_envs_without_placeholders():
    with pytest.raises(TypeError, match="info_placeholders"):
        FixedInfoKeys(gym.make("Pendulum-v1"))


# --- round trips -------------------------------------------------------------------------------


def test_tennis_episodes_round_trip_through_minari(tennis):
    loaded = minari.load_dataset("coachgan/tennis-test-v0")
    assert loaded.total_episodes == 6
    env = loaded.recover_environment()
    assert env.spec.id == "Tennis2D-v0" and env.spec.kwargs == TENNIS_KWARGS
    assert isinstance(env, FixedInfoKeys)  # the infos it gives have the dataset's keys
    env.close()
    episodes = episodes_of(loaded)
    np.testing.assert_array_equal(minari_observations(loaded), np.array(tennis.played.observations))
    np.testing.assert_array_equal(episodes.actions, tennis.played.actions)
    np.testing.assert_array_equal(episodes.rewards, tennis.played.rewards)
    # The ISV the recorder kept of the same episodes, from the infos alone (the id here).
    isv = ISVDataset.from_minari("coachgan/tennis-test-v0")
    assert isv.equals(tennis.isv) and len(isv) == 6
    # Rows of both kinds: a returned ball (finite ISV) and none (NaN from the placeholders).
    assert isv.success.sum() == 1 and (isv.contact_step == -1).sum() == 5
    assert np.isfinite(isv.wall_impact_height[isv.success]).all()
    assert np.isnan(isv.bat_position[isv.contact_step == -1]).all()


def test_goal_episodes_round_trip_through_minari(goal, minari_root):
    path = minari_root / "coachgan" / "goal-test-v0"
    loaded = load_minari_dataset(path)
    env = loaded.recover_environment()
    assert env.spec.id == "PlanarReacherGoal-v0" and env.spec.kwargs == GOAL_KWARGS
    env.close()
    episodes = episodes_of(loaded)
    np.testing.assert_array_equal(episodes.actions, goal.played.actions)
    np.testing.assert_array_equal(episodes.rewards, goal.played.rewards)
    assert episodes.infos[0]["goal_step"][0] == -1  # the reset's info is recorded too
    isv = GoalISVDataset.from_minari(path / "data")  # the data folder names it as well
    assert isv.equals(goal.isv)
    assert isv.distance_threshold == 0.03
    assert isv.goal_reached.any() and not isv.goal_reached.all()
    assert np.isnan(isv.fingertip_at_goal[~isv.goal_reached]).all()


def test_a_teacher_samples_the_isv_of_a_minari_dataset(tennis, goal):
    samples = ISVSamples.from_minari(tennis.dataset, ["bat_position"], keep="bat_contact")
    hit = tennis.isv.contact_step >= 0
    np.testing.assert_array_equal(samples.condition, tennis.isv.condition[hit])
    np.testing.assert_array_equal(samples.isv(), tennis.isv.bat_position[hit])
    samples = ISVSamples.from_minari(goal.dataset, ["fingertip_at_goal"], keep="goal_reached")
    np.testing.assert_array_equal(samples.isv(), goal.isv.reached_only().fingertip_at_goal)
    with pytest.raises(ValueError, match="not finite"):
        ISVSamples.from_minari(goal.dataset, ["fingertip_at_goal"], keep=lambda info: True)
    with pytest.raises(ValueError, match="keep 'hit'"):
        ISVSamples.from_minari(goal.dataset, ["fingertip_at_goal"], keep="hit")


# --- demonstrations ----------------------------------------------------------------------------


def test_model_based_ddpg_takes_a_minari_dataset_as_demonstrations(tennis, minari_root):
    expert = load_demonstrations(np.array(tennis.played.observations), 21)
    env = gym.make("Tennis2D-v0", **TENNIS_KWARGS)
    model = ModelBasedDDPG("MlpPolicy", env, demonstrations=tennis.dataset, buffer_size=100)
    np.testing.assert_array_equal(model.demonstrations, expert)
    for name in ("coachgan/tennis-test-v0", minari_root / "coachgan" / "tennis-test-v0"):
        np.testing.assert_array_equal(load_demonstrations(name, 21), expert)


def test_dict_observations_are_flattened_as_flatten_observation_does(goal):
    flat = FlattenObservation(gym.make("PlanarReacherGoal-v0", **GOAL_KWARGS))
    expected = [flat.observation(obs) for obs in goal.played.observations]
    np.testing.assert_array_equal(
        load_demonstrations(goal.dataset, flat.observation_space.shape[0]),
        np.array(expected, dtype=np.float32),
    )


# --- refusals ----------------------------------------------------------------------------------


def test_bad_minari_input_is_refused_with_what_is_allowed(tennis, goal, minari_root):
    with pytest.raises(ValueError, match=r"dataset 'coachgan/missing-v0' is neither.*must be"):
        ISVDataset.from_minari("coachgan/missing-v0")
    with pytest.raises(ValueError, match="demonstrations 'expert' is neither"):
        load_demonstrations("expert", 21)
    with pytest.raises(ValueError, match="dataset must be a minari.MinariDataset.*got int"):
        load_minari_dataset(42)
    with pytest.raises(ValueError, match="without a Minari dataset"):
        load_minari_dataset(minari_root.parent)
    with pytest.raises(ValueError, match="needs a dataset of a Tennis2D env"):
        ISVDataset.from_minari(goal.dataset)
    with pytest.raises(ValueError, match="needs a dataset of a PlanarReacher env"):
        GoalISVDataset.from_minari(tennis.dataset)
    with pytest.raises(ValueError, match="policy must have a predict"):
        record_minari_dataset("coachgan/never-v0", "Tennis2D-v0", "expert", 1)
    # Recorded without its infos: nothing to build ISV rows from.
    collector = minari.DataCollector(gym.make("Tennis2D-v0"))
    collector.reset(seed=0)
    collector.step(collector.action_space.sample())
    bare = collector.create_dataset("coachgan/no-infos-v0")
    collector.close()
    with pytest.raises(ValueError, match=r"dataset 'coachgan/no-infos-v0' holds no infos"):
        ISVDataset.from_minari(bare)
    with pytest.raises(ValueError, match="holds no infos"):
        ISVSamples.from_minari("coachgan/no-infos-v0", ["bat_position"])


def test_without_minari_reading_a_dataset_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "minari", None)  # what `import minari` meets uninstalled
    with pytest.raises(
        ImportError, match=r"demonstrations as a Minari dataset.*coachgan\[minari\]"
    ):
        load_demonstrations("coachgan/tennis-test-v0", 21)
    with pytest.raises(ImportError, match=r"coachgan\[minari\]"):
        record_minari_dataset("coachgan/never-v0", "Tennis2D-v0", lambda obs: obs, 1)
