"""The PPO expert recipe: keeping the weights that intercepted the most validation launches."""

import numpy as np
import pytest
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.logger import configure
from stable_baselines3.common.vec_env import VecNormalize

from coachgan_envs import LaunchRanges, Tennis2DEnv
from coachgan_sb3.coachgan import CoachGANStudent, ConditionalWGANGP
from coachgan_sb3.coachgan.experts import NormalizedPolicy
from coachgan_sb3.coachgan.tennis.evaluation import play_policy
from coachgan_sb3.coachgan.tennis.expert import (
    KeepBestInterception,
    make_tennis_vec_env,
    train_expert,
)
from coachgan_sb3.coachgan.tennis.isv_data import record_isv


def launches(n: int = 12) -> np.ndarray:
    return LaunchRanges().sample(np.random.default_rng(7), n)


def test_train_expert_evaluates_on_schedule_and_returns_the_best_weights():
    env = Tennis2DEnv(n_joints=4, control="pose")
    keep = KeepBestInterception(env, launches(), eval_freq=256)
    model = train_expert(
        1024, n_envs=2, seed=2, callback=keep, validation_launches=0, n_steps=128, batch_size=64
    )
    assert [s for s, _ in keep.history] == [256, 512, 768, 1024]
    assert keep.best_interception == max(score for _, score in keep.history)
    # The returned model plays the validation launches exactly as the best evaluation did.
    replay = play_policy(NormalizedPolicy(model), env, launches())["interception"]
    assert replay == keep.best_interception


def test_training_stops_at_the_first_validation_that_reaches_the_target():
    env = Tennis2DEnv(n_joints=4, control="pose")
    kwargs = {"n_envs": 2, "seed": 2, "validation_launches": 0, "n_steps": 128, "batch_size": 64}
    full = KeepBestInterception(env, launches(), eval_freq=256)
    train_expert(2048, callback=full, **kwargs)
    scores = [score for _, score in full.history]
    # A target the full run reaches at its k-th validation, not before
    target = sorted(set(scores))[-2] if len(set(scores)) > 1 else scores[0]
    k = next(i for i, score in enumerate(scores) if score >= target)
    stopped = KeepBestInterception(env, launches(), eval_freq=256, target=target)
    model = train_expert(2048, callback=stopped, **kwargs)
    assert stopped.history == full.history[: k + 1]
    assert model.num_timesteps == full.history[k][0] < 2048 or k == len(scores) - 1
    with pytest.raises(ValueError, match=r"target must be None or in \(0, 1\], got 1.5"):
        KeepBestInterception(env, launches(), eval_freq=256, target=1.5)


def test_keep_best_restores_the_weights_and_statistics_of_the_best_evaluation():
    env = Tennis2DEnv(n_joints=4, control="pose")
    venv = VecNormalize(make_tennis_vec_env(2, seed=0), norm_reward=False)
    model = PPO("MlpPolicy", venv, seed=0)
    model.set_logger(configure(None, []))
    keep = KeepBestInterception(env, launches(30), eval_freq=10**9)
    keep.init_callback(model)
    keep.on_training_start({}, {})
    candidates = []
    gen = torch.Generator().manual_seed(0)
    for i in range(4):
        with torch.no_grad():  # a different policy and observation scaling each round
            for p in model.policy.parameters():
                p.add_(0.5 * torch.randn(p.shape, generator=gen))
        venv.obs_rms.mean = np.full_like(venv.obs_rms.mean, 0.1 * i)
        keep._evaluate()
        weights = {k: v.clone() for k, v in model.policy.state_dict().items()}
        candidates.append((keep.history[-1][1], weights, venv.obs_rms.mean.copy()))
    keep.on_training_end()
    scores = [c[0] for c in candidates]
    best = scores.index(max(scores))  # the first of equal bests
    assert keep.best_interception == scores[best]
    for name, value in model.policy.state_dict().items():
        assert torch.equal(value, candidates[best][1][name])
    np.testing.assert_array_equal(venv.obs_rms.mean, candidates[best][2])


def test_the_tennis_transfer_repeats_bit_for_bit():
    """Same seed, same numbers: a short version of the main job (expert, ISV dataset, teacher,
    student) run twice in one process gives identical data, weights and poses."""

    def transfer():
        torch.manual_seed(0)
        expert = train_expert(
            512, n_envs=2, seed=0, validation_launches=6, eval_freq=256, n_steps=128, batch_size=64
        )
        data = record_isv(expert, 30, seed=1, n_envs=2)
        teacher = ConditionalWGANGP(5, 2, hidden=(16,))
        rows = data.intercepted_only()
        teacher.fit(rows.condition, rows.bat_position, n_steps=10)
        env = Tennis2DEnv(n_joints=5, control="pose")
        student = CoachGANStudent("MlpPolicy", env, teacher=teacher, seed=0).learn(10)
        return data, student.sample_poses(launches(), seed=0)

    (first_data, first_poses), (second_data, second_poses) = transfer(), transfer()
    assert first_data.equals(second_data) and len(first_data) == 30
    assert first_data.intercepted.sum() >= 2  # the teacher had contacts to learn from
    np.testing.assert_array_equal(first_poses, second_poses)


def test_train_expert_passes_env_kwargs_to_the_training_envs():
    lengths = (0.7, 0.5, 0.3)
    model = train_expert(
        256,
        n_envs=2,
        n_joints=3,
        env_kwargs={"link_lengths": lengths},
        validation_launches=4,
        eval_freq=256,
        n_steps=128,
        batch_size=64,
    )
    arms = model.get_env().get_attr("arm")
    assert [arm.link_lengths for arm in arms] == [lengths, lengths]
