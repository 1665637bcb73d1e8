"""Task metrics: the CoachGAN paper's interception score (Figure 11) and wall accuracy on
Tennis2D, and goal reaching on the planar reachers."""

from __future__ import annotations

import math
import pickle
from collections.abc import Callable
from typing import Any

import numpy as np
import torch
from gymnasium.wrappers import TimeLimit
from stable_baselines3.common.base_class import BaseAlgorithm

from coachgan_envs.arm import ArmSpec
from coachgan_envs.datasets import GoalISVDataset
from coachgan_envs.tennis.court import Court
from coachgan_envs.tennis.env import Tennis2DEnv
from coachgan_envs.tennis.interception import check_interception
from coachgan_envs.wrappers import GoalISVRecorder
from coachgan_sb3.gan import as_float_tensor


def student_poses(
    student: Any, conditions: np.ndarray, deterministic: bool = False, seed: int = 0
) -> np.ndarray:
    """One pose (joint angles, rad) per condition from a CoachGAN student's generator."""
    policy = student.policy
    gen = torch.Generator().manual_seed(seed)
    c = as_float_tensor(conditions, device=policy.device)
    z = torch.zeros(c.shape[0], policy.latent_dim)
    if not deterministic:
        z = torch.randn(c.shape[0], policy.latent_dim, generator=gen)
    with torch.no_grad():
        q = student.pose_to_joint_angles(policy.generate(c, z.to(policy.device)))
    return q.cpu().numpy().astype(np.float64)


def _resets(env: Tennis2DEnv, conditions: np.ndarray, seed: int | None, poses=None):
    """Reset ``env`` to each condition in turn (and pose, if given); the first reset is seeded,
    which fixes the rest-pose noise of every episode."""
    for i, condition in enumerate(conditions):
        options = {"condition": condition}
        if poses is not None:
            options["joint_angles"] = poses[i]
        yield condition, env.reset(seed=seed if i == 0 else None, options=options)[0]


def first_action_poses(
    model: BaseAlgorithm, env: Tennis2DEnv, conditions: np.ndarray, seed: int | None = 0
) -> np.ndarray:
    """The target pose a pose-control policy commands at the start of each launch."""
    obs = np.stack([o for _, o in _resets(env, conditions, seed)])
    actions, _ = model.predict(obs, deterministic=True)
    return env.arm.clip(env.arm.denormalize(np.clip(actions, -1.0, 1.0)))


def interception_score(
    arm: ArmSpec, poses: np.ndarray, conditions: np.ndarray, court: Court | None = None
) -> float:
    """Fraction of launches intercepted with the arm held in the given pose (Figure 11)."""
    return float(check_interception(arm, poses, conditions, court).intercepted.mean())


def play_held_poses(
    env: Tennis2DEnv, poses: np.ndarray, conditions: np.ndarray, seed: int | None = 0
) -> dict[str, float]:
    """Play each launch out with the arm held in its pose from the start (pose control).

    Returns the fraction intercepted, the fraction returned to the wall, and the mean distance
    (m) of the wall impact from the target over the returned balls.
    """
    if env.control != "pose":
        raise ValueError(f"play_held_poses needs a pose-control env, got control={env.control!r}")
    actions = env.arm.normalize(np.asarray(poses)).astype(np.float32)
    held = env.arm.clip(env.arm.denormalize(actions))  # what the float32 actions command
    results = [
        _play(env, lambda obs, a=action: a)
        for action, _ in zip(actions, _resets(env, conditions, seed, held), strict=True)
    ]
    return _summary(results, conditions)


def play_policy(
    model: BaseAlgorithm, env: Tennis2DEnv, conditions: np.ndarray, seed: int | None = 0
) -> dict[str, float]:
    """Play each launch out with a policy acting every step (deterministic), from the rest pose;
    the same summary as :func:`play_held_poses`."""
    results = [
        _play(env, lambda o: model.predict(o, deterministic=True)[0], obs)
        for _, obs in _resets(env, conditions, seed)
    ]
    return _summary(results, conditions)


def _play(env: Tennis2DEnv, act, obs: np.ndarray | None = None) -> dict[str, Any]:
    info: dict[str, Any] = {}
    for _ in range(150):  # the registered episode length
        obs, _, terminated, _, info = env.step(act(obs))
        if terminated:
            break
    return info


def _summary(infos: list[dict[str, Any]], conditions: np.ndarray) -> dict[str, float]:
    n = len(infos)
    offsets = [
        abs(info["wall_impact_height"] - c[4])
        for info, c in zip(infos, conditions, strict=True)
        if info["is_success"]
    ]
    return {
        "interception": float(np.mean([info["intercepted"] for info in infos])) if n else math.nan,
        "returned": len(offsets) / n if n else math.nan,
        "wall_error": float(np.mean(offsets)) if offsets else math.nan,
    }


# --- planar reachers ------------------------------------------------------------------------------

#: Steps of a registered PlanarReacher episode.
REACHER_EPISODE_STEPS = 50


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
    episode_steps: int = REACHER_EPISODE_STEPS,
) -> GoalISVDataset:
    """Play one episode of ``episode_steps`` steps per goal and record it
    (:class:`~coachgan_envs.wrappers.GoalISVRecorder`); row ``i`` of the dataset is goal ``i``.

    ``env`` is a planar reacher (``PlanarReacherEnv`` or its goal variant; wrappers are dropped);
    ``n_envs`` copies of it play side by side, so that ``act(indices, observations)`` returns
    the actions of a batch of episodes (the goals' indices and their stacked observations) in
    one call. The first reset of copy ``k`` is seeded with ``seed + k``, which fixes the
    initial joint noise of every episode. The dataset's ``goal_reached`` says whether the goal
    was reached at some step, ``final_success`` whether the episode ended within the radius.
    """
    goals = np.asarray(goals, dtype=np.float64)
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
