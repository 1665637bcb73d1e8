"""Scoring on the planar reachers: play one episode per goal and record whether the fingertip
reached it (:class:`~coachgan_envs.wrappers.GoalISVRecorder`)."""

from __future__ import annotations

import pickle
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector.utils import concatenate, create_empty_array
from gymnasium.wrappers import TimeLimit

from coachgan_envs import max_episode_steps
from coachgan_envs.arm import ArmSpec
from coachgan_envs.datasets import GoalISVDataset
from coachgan_envs.wrappers import GoalISVRecorder
from coachgan_sb3.coachgan.student import CoachGANStudent


def reach_goals(
    env: Any,
    goals: np.ndarray,
    act: Callable[[np.ndarray, Any], np.ndarray],
    seed: int | None = 0,
    n_envs: int = 1,
    episode_steps: int | None = None,
) -> GoalISVDataset:
    """Play one episode of ``episode_steps`` steps per goal and record it
    (:class:`~coachgan_envs.wrappers.GoalISVRecorder`); row ``i`` of the dataset is goal ``i``.

    ``n_envs`` copies of ``env`` play side by side: goals ``j * n_envs .. (j + 1) * n_envs - 1``
    in round ``j``, goal ``j * n_envs + k`` on copy ``k``, whose first reset is seeded
    ``seed + k`` (which fixes the initial joint noise of every episode).

    Args:
        env: a planar reacher (``PlanarReacherEnv`` or its goal variant); its wrappers are
            dropped, and it is copy 0 (the others are made from its arguments).
        goals: ``(n, 2)`` goals.
        act: ``act(indices, observations)``, the actions of a round: the indices of its goals
            and their observations, batched (a dict of arrays for a goal env).
        seed: seed of the copies' first resets; ``None`` leaves ``env``'s random state as it
            is and the other copies unseeded.
        n_envs: copies played side by side.
        episode_steps: steps of an episode; ``None``: ``env``'s time limit
            (:func:`~coachgan_envs.max_episode_steps`).

    Returns:
        One row per goal: ``goal_reached`` says whether the goal was reached at some step,
        ``final_success`` whether the episode ended within the radius.
    """
    goals = np.asarray(goals, dtype=np.float64)
    if episode_steps is None:
        episode_steps = max_episode_steps(env)
    reacher = env.unwrapped
    space = reacher.observation_space
    # Not SB3's DummyVecEnv and evaluate_policy (tried): every episode has its own goal, which
    # the DummyVecEnv's automatic reset (no options) cannot pass without a wrapper handing each
    # reset its goal, and evaluate_policy splits the episodes its own way and batches idle envs
    # too, which moves a policy's float32 actions in their last bits when len(goals) is not a
    # multiple of n_envs. Gymnasium's vector envs give every env the same reset options.
    # The envs are EzPickle: a pickle round trip makes a fresh env of the same arguments.
    copies = [reacher] + [pickle.loads(pickle.dumps(reacher)) for _ in range(1, n_envs)]
    recorders = [GoalISVRecorder(TimeLimit(e, max_episode_steps=episode_steps)) for e in copies]
    owners: list[list[int]] = [[] for _ in recorders]
    for start in range(0, len(goals), n_envs):
        indices = np.arange(start, min(start + n_envs, len(goals)))
        seeds = [seed + k if seed is not None and start == 0 else None for k in range(n_envs)]
        observations = []
        for k, i in enumerate(indices):
            options = {"condition": goals[i]}
            observations.append(recorders[k].reset(seed=seeds[k], options=options)[0])
            owners[k].append(int(i))
        # The reachers never terminate: every episode is truncated after episode_steps.
        for _ in range(episode_steps):
            batch = concatenate(space, observations, create_empty_array(space, len(indices)))
            actions = act(indices, batch)
            playing = zip(recorders[: len(indices)], actions, strict=True)
            observations = [rec.step(a)[0] for rec, a in playing]
    used = [k for k, rows in enumerate(owners) if rows]
    if not used:
        return recorders[0].dataset()
    dataset = GoalISVDataset.concatenate([recorders[k].dataset() for k in used])
    return dataset[np.argsort(np.concatenate([owners[k] for k in used]))]


def reach_with_policy(
    model: Any, env: Any, goals: np.ndarray, seed: int | None = 0, n_envs: int = 25
) -> GoalISVDataset:
    """Each goal reached for by ``model`` (an SB3 model, or anything with its ``predict``)
    acting every step (deterministic) from the env's starting state, ``n_envs`` episodes at a
    time; see :func:`reach_goals`. ``model`` sees the env's observations as they are: wrap a
    ``VecNormalize`` model in :class:`~coachgan_sb3.coachgan.experts.NormalizedPolicy`."""

    def act(_: np.ndarray, observations: Any) -> np.ndarray:
        return model.predict(observations, deterministic=True)[0]

    return reach_goals(env, goals, act, seed, n_envs)


def reach_with_held_poses(
    env: Any, poses: np.ndarray, goals: np.ndarray, seed: int | None = 0
) -> GoalISVDataset:
    """Each goal reached for by commanding its pose (joint angles, rad) at every step of a
    pose-control reacher: the servos drive the arm there from the starting state and hold it;
    see :func:`reach_goals`."""
    if env.unwrapped.control != "pose":
        raise ValueError(
            f"reach_with_held_poses needs a pose-control env, got control={env.unwrapped.control!r}"
        )
    actions = env.unwrapped.arm.normalize(np.asarray(poses)).astype(np.float32)
    return reach_goals(env, goals, lambda indices, _: actions[indices], seed)


def disc_goals(rng: np.random.Generator, n: int, radius: float) -> np.ndarray:
    """``n`` goals uniform in the disc of ``radius`` (by rejection, like the env's targets)."""
    points = rng.uniform(-radius, radius, size=(4 * n + 16, 2))
    return points[np.linalg.norm(points, axis=1) < radius][:n]


def goal_isv(dataset: GoalISVDataset, isv: str) -> tuple[np.ndarray, np.ndarray]:
    """The teacher's ``(goals, fingertips)`` from an expert's dataset: ``isv="first"`` the
    fingertip when it first reached the goal, ``"final"`` where it ended the episode (of the
    episodes that ended at the goal)."""
    if isv == "final":
        rows = dataset.ended_at_goal()
        return rows.condition, rows.final_fingertip
    rows = dataset.reached_only()
    return rows.condition, rows.fingertip_at_goal


def score_student(
    student: CoachGANStudent, env: gym.Env, goals: np.ndarray, seed: int, env_seed: int
) -> tuple[dict[str, float], np.ndarray]:
    """The student's scores on ``goals`` and its poses' fingertips: one sampled pose per goal
    (``seed``), held by the servos of the pose-control ``env`` (its first reset seeded
    ``env_seed``): the success at the episode's end, whether the fingertip reached the goal
    at some step, the same judged by the pose's forward kinematics alone, and the median
    final error in metres."""
    arm: ArmSpec = env.unwrapped.arm
    poses = student.sample_poses(goals, seed=seed)
    played = reach_with_held_poses(env, poses, goals, seed=env_seed)
    # What the float32 pose actions command, as the env receives them.
    commanded = arm.denormalize(arm.normalize(poses).astype(np.float32))
    fingertips = arm.forward_kinematics(commanded).tool_tip
    radius = env.unwrapped.distance_threshold
    return {
        "success": float(played.final_success.mean()),
        "reached_at_some_step": float(played.goal_reached.mean()),
        "analytic_success": float((np.linalg.norm(fingertips - goals, axis=1) <= radius).mean()),
        "median_error_m": float(np.median(played.final_distance)),
    }, fingertips
