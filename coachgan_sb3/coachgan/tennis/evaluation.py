"""Task metrics: the CoachGAN paper's interception score (Figure 11) and wall accuracy on
Tennis2D, and goal reaching on the planar reachers."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.base_class import BaseAlgorithm

from coachgan_envs import max_episode_steps
from coachgan_envs.arm import ArmSpec
from coachgan_envs.tennis.court import Court
from coachgan_envs.tennis.env import Tennis2DEnv
from coachgan_envs.tennis.interception import check_interception
from coachgan_envs.tennis.solver import solve_bat_pose
from coachgan_sb3.coachgan.teacher import Teacher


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
    for _ in range(max_episode_steps(env)):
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


def score_held_poses(
    arm: ArmSpec, env: Tennis2DEnv, poses: np.ndarray, conditions: np.ndarray
) -> dict[str, float]:
    """The scores of one pose per launch held still: the interception of Figure 11 (the batched
    check), and from playing the balls out in ``env``, the fraction returned to the wall, the
    wall error and the interception the env reports (equal to the check's)."""
    played = play_held_poses(env, poses, conditions)
    return {
        "interception": interception_score(arm, poses, conditions),
        **{k: played[k] for k in ("returned", "wall_error")},
        "held_interception_played": played["interception"],
    }


def fake_expert_poses(
    teacher: Teacher, arm: ArmSpec, conditions: np.ndarray, seed: int
) -> np.ndarray:
    """Poses of ``arm`` (the expert's) that put its bat where the teacher's fake expert
    generator says, for each launch (the best of 4 IK restarts): how well the generator alone
    has learned the skill."""
    gen = torch.Generator().manual_seed(seed)
    c = torch.as_tensor(conditions, dtype=torch.float32)
    with torch.no_grad():
        targets = teacher.generate(c, torch.randn(len(c), teacher.latent_dim, generator=gen))
    targets = targets.numpy().astype(np.float64)
    rng = np.random.default_rng(seed)
    best, best_err = None, np.full(len(c), np.inf)
    for _ in range(4):  # restarts: keep the pose that gets closest
        q = solve_bat_pose(arm, targets, None, arm.sample_poses(rng, len(c)), iterations=80)
        err = np.linalg.norm(arm.tool_position(q) - targets, axis=1)
        better = err < best_err
        best = q if best is None else np.where(better[:, None], q, best)
        best_err = np.minimum(err, best_err)
    return best
