"""Scoring on the planar reachers: play one episode per goal and record whether the fingertip
reached it (:class:`~coachgan_envs.wrappers.GoalISVRecorder`)."""

from __future__ import annotations

import pickle
from collections.abc import Callable
from typing import Any

import numpy as np
from gymnasium.wrappers import TimeLimit

from coachgan_envs import max_episode_steps
from coachgan_envs.datasets import GoalISVDataset
from coachgan_envs.wrappers import GoalISVRecorder


def _stack(observations: list[Any]) -> Any:
    """A batch of observations (arrays, or the dicts of a goal env)."""
    if isinstance(observations[0], dict):
        return {key: np.stack([o[key] for o in observations]) for key in observations[0]}
    return np.stack(observations)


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
    ``episode_steps=None`` plays an episode of ``env``'s time limit
    (:func:`~coachgan_envs.max_episode_steps`).

    ``env`` is a planar reacher (``PlanarReacherEnv`` or its goal variant; wrappers are dropped);
    ``n_envs`` copies of it play side by side, so that ``act(indices, observations)`` returns
    the actions of a batch of episodes (the goals' indices and their stacked observations) in
    one call. The first reset of copy ``k`` is seeded with ``seed + k``, which fixes the
    initial joint noise of every episode. The dataset's ``goal_reached`` says whether the goal
    was reached at some step, ``final_success`` whether the episode ended within the radius.
    """
    goals = np.asarray(goals, dtype=np.float64)
    if episode_steps is None:
        episode_steps = max_episode_steps(env)
    reacher = env.unwrapped
    # The envs are EzPickle: a pickle round trip makes a fresh env of the same arguments.
    copies = [reacher] + [pickle.loads(pickle.dumps(reacher)) for _ in range(1, n_envs)]
    recorders = [GoalISVRecorder(TimeLimit(e, max_episode_steps=episode_steps)) for e in copies]
    owners: list[list[int]] = [[] for _ in recorders]
    for start in range(0, len(goals), n_envs):
        indices = np.arange(start, min(start + n_envs, len(goals)))
        seeds = [seed + k if seed is not None and start == 0 else None for k in range(n_envs)]
        observations = []
        for k, i in enumerate(indices):
            options = {"target": goals[i]}
            observations.append(recorders[k].reset(seed=seeds[k], options=options)[0])
            owners[k].append(int(i))
        # The reachers never terminate: every episode is truncated after episode_steps.
        for _ in range(episode_steps):
            actions = act(indices, _stack(observations))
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
    ``VecNormalize`` model in :class:`~coachgan_sb3.expert.NormalizedPolicy`."""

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
