"""The task scores of the CoachGAN stages: Tennis2D's held poses and fake expert, the reachers'
goals, ISV pairs and student scores."""

import gymnasium as gym
import numpy as np
import pytest
import torch

import coachgan_envs  # noqa: F401  (registers the ids)
from coachgan_envs import ArmSpec, LaunchRanges, Tennis2DEnv
from coachgan_envs.tennis.solver import find_intercepting_poses
from coachgan_sb3.coachgan import AnalyticFK, CoachGANStudent, ConditionalWGANGP
from coachgan_sb3.coachgan.reacher.evaluation import (
    disc_goals,
    goal_isv,
    reach_goals,
    reach_with_held_poses,
    score_student,
)
from coachgan_sb3.coachgan.tennis.evaluation import fake_expert_poses, score_held_poses


def test_held_pose_scores_agree_between_the_check_and_the_env():
    env = Tennis2DEnv(control="pose")
    rng = np.random.default_rng(0)
    launches = LaunchRanges().sample(rng, 40)
    poses, found = find_intercepting_poses(env.arm, launches, rng)
    poses = np.where(found[:, None], poses, env.arm.sample_poses(rng, 40))
    scores = score_held_poses(env.arm, env, poses, launches)
    assert set(scores) == {"interception", "returned", "wall_error", "held_interception_played"}
    assert scores["interception"] == scores["held_interception_played"] > 0.5


def test_fake_expert_poses_reach_the_generated_bat_positions():
    arm, rng = ArmSpec.default(4), np.random.default_rng(1)
    launches = LaunchRanges().sample(rng, 300)
    poses, found = find_intercepting_poses(arm, launches, rng)
    torch.manual_seed(0)
    teacher = ConditionalWGANGP(5, 2, hidden=(32, 32))
    teacher.fit(launches[found], arm.tool_position(poses[found]), n_steps=50)
    held = launches[:30]
    q = fake_expert_poses(teacher, arm, held, seed=3)
    gen = torch.Generator().manual_seed(3)
    with torch.no_grad():
        z = torch.randn(30, teacher.latent_dim, generator=gen)
        targets = teacher.generate(torch.as_tensor(held, dtype=torch.float32), z).numpy()
    error = np.linalg.norm(arm.tool_position(q) - targets, axis=1)
    assert np.median(error) < 0.01
    np.testing.assert_array_equal(q, fake_expert_poses(teacher, arm, held, seed=3))


def test_disc_goals_lie_in_the_disc_and_repeat():
    goals = disc_goals(np.random.default_rng(5), 500, radius=0.2)
    assert goals.shape == (500, 2) and np.all(np.linalg.norm(goals, axis=1) < 0.2)
    np.testing.assert_array_equal(goals, disc_goals(np.random.default_rng(5), 500, radius=0.2))


@pytest.fixture(scope="module")
def reacher_played():
    """Held random poses of a 3-link pose reacher, some of them reaching their goal."""
    env = gym.make("PlanarReacher-v0", n_links=3, control="pose")
    arm = env.unwrapped.arm
    rng = np.random.default_rng(2)
    poses = arm.sample_poses(rng, 60)
    # Half the goals are where the pose puts the fingertip, half are random
    goals = np.concatenate(
        [arm.forward_kinematics(poses[:30]).tool_tip, disc_goals(rng, 30, radius=0.2)]
    )
    return env, reach_with_held_poses(env, poses, goals)


def test_goal_isv_picks_the_first_or_the_final_fingertip(reacher_played):
    _, played = reacher_played
    goals, tips = goal_isv(played, "first")
    reached = played.reached_only()
    assert 0 < len(goals) < 60 and len(goals) == len(reached)
    np.testing.assert_array_equal(tips, reached.fingertip_at_goal)
    goals, tips = goal_isv(played, "final")
    np.testing.assert_array_equal(tips, played.ended_at_goal().final_fingertip)


def test_score_student_reports_env_and_analytic_success(reacher_played):
    env, _ = reacher_played
    student = CoachGANStudent(
        "MlpPolicy", env, isv_map=AnalyticFK(env.unwrapped.arm, point="tool_tip"), seed=0
    )
    goals = disc_goals(np.random.default_rng(3), 20, radius=0.2)
    scores, tips = score_student(student, env, goals, seed=0, env_seed=1)
    assert set(scores) == {"success", "reached_at_some_step", "analytic_success", "median_error_m"}
    assert tips.shape == (20, 2) and scores["median_error_m"] > 0.0
    # Ending within the radius means having reached the goal at some step
    assert 0.0 <= scores["success"] <= scores["reached_at_some_step"] <= 1.0
    again, _ = score_student(student, env, goals, seed=0, env_seed=1)
    assert again == scores


def test_reach_goals_plays_goal_k_of_each_round_on_copy_k_seeded_seed_plus_k():
    """Side by side or one at a time, an episode depends only on its copy's seed and place."""
    env = gym.make("PlanarReacher-v0", n_links=2, control="pose")
    arm = env.unwrapped.arm
    poses = arm.sample_poses(np.random.default_rng(4), 7)
    goals = arm.forward_kinematics(poses).tool_tip
    actions = arm.normalize(poses).astype(np.float32)

    def act(indices, observations):
        assert observations.shape == (len(indices), env.observation_space.shape[0])
        return actions[indices]

    together = reach_goals(env, goals, act, seed=10, n_envs=3, episode_steps=20)
    np.testing.assert_array_equal(together.condition, goals)
    for k in range(3):  # copy k plays goals k, k + 3, ... in turn, its first reset seeded 10 + k
        rows = np.arange(k, 7, 3)
        alone = reach_goals(
            env, goals[rows], lambda i, _, rows=rows: actions[rows[i]], 10 + k, 1, 20
        )
        for name in type(alone).fields:
            np.testing.assert_array_equal(getattr(together, name)[rows], getattr(alone, name))
