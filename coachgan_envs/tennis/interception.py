"""Batched interception check: does an arm held still in a pose intercept a launched ball?

This is the evaluation of the CoachGAN paper (Figure 11): a model proposes one pose per ball, the
arm is held there and the ball is flown along its path. The ball is integrated exactly as
pymunk integrates it in :class:`~coachgan_envs.tennis.env.Tennis2DEnv` (semi-implicit Euler,
position first, same physics step) and touches a capsule under the same test chipmunk uses
(centre closer than the sum of the radii), so the check agrees with what the env reports for the
same pose and launch. A ball is intercepted when its first contact with the arm is with the bat,
before it touches the floor or leaves the court.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from coachgan_envs.arm import ArmSpec
from coachgan_envs.checks import check_int
from coachgan_envs.registration import max_episode_steps
from coachgan_envs.tennis.court import Court


class Interception(NamedTuple):
    """Result of :func:`check_interception` for a batch of ``B`` (pose, launch) pairs."""

    intercepted: np.ndarray  #: ``(B,)`` bool: the ball's first contact with the arm is the bat
    contact_substep: np.ndarray  #: ``(B,)`` int: physics step of the first arm contact, -1 if none
    ball_position: np.ndarray  #: ``(B, 2)``: ball centre at that contact (NaN if none)


def flight_substeps(court: Court, max_steps: int | None = None) -> int:
    """Physics steps of ``court`` in ``max_steps`` control steps (an integer >= 1); ``None``:
    in an episode of the registered ``Tennis2D-v0``."""
    if max_steps is None:
        max_steps = max_episode_steps("Tennis2D-v0")
    return check_int("max_steps", max_steps) * court.substeps


def ball_paths(launches: np.ndarray, court: Court, n_substeps: int) -> np.ndarray:
    """Ball centres after each of ``n_substeps`` free-flight physics steps, shape ``(K, B, 2)``.

    Reproduces chipmunk's update order bit for bit: the position moves with the current
    velocity, then gravity updates the velocity.
    """
    launches = np.asarray(launches, dtype=np.float64)
    pos = launches[:, 0:2].copy()
    vel = launches[:, 2:4].copy()
    dt = court.substep_dt
    dv = np.array([0.0, -court.gravity]) * dt
    path = np.empty((n_substeps,) + pos.shape)
    for k in range(n_substeps):
        pos = pos + vel * dt
        path[k] = pos
        vel = vel + dv
    return path


def _capsule_contacts(points: np.ndarray, ends: np.ndarray, radii: np.ndarray, r: float):
    """Which capsules each ball centre touches: ``points (M, 2)``, ``ends (M, S, 2, 2)``."""
    a = ends[:, :, 0, :]
    delta = ends[:, :, 1, :] - a
    rel = points[:, None, :] - a
    t = np.clip(np.sum(delta * rel, axis=-1) / np.sum(delta * delta, axis=-1), 0.0, 1.0)
    closest = a + delta * t[..., None]
    dist_sq = np.sum((closest - points[:, None, :]) ** 2, axis=-1)
    return dist_sq < (radii + r) ** 2


def check_interception(
    arm: ArmSpec,
    poses: np.ndarray,
    launches: np.ndarray,
    court: Court | None = None,
    max_steps: int | None = None,
) -> Interception:
    """Hold ``arm`` still in each pose and fly each ball; report which were intercepted.

    Args:
        arm: the arm geometry.
        poses: ``(B, n_joints)`` joint angles in radians (or ``(n_joints,)`` for one pose used
            with every launch).
        launches: ``(B, 4)`` launch states ``(x, y, vx, vy)``, or ``(B, 5)`` launch conditions
            (the target height is ignored).
        court: court geometry and physics step; the env's default court if ``None``.
        max_steps: control steps to fly each ball for, an integer >= 1; ``None``: an episode
            of the registered ``Tennis2D-v0``.
    """
    court, path, ends, radii = _held_flights(arm, poses, launches, court, max_steps)
    return _first_contacts(arm, court, path, ends, radii)


def _held_flights(
    arm: ArmSpec,
    poses: np.ndarray,
    launches: np.ndarray,
    court: Court | None,
    max_steps: int | None,
) -> tuple[Court, np.ndarray, np.ndarray, np.ndarray]:
    """The court (the default if ``None``), each launch's flight ``(K, B, 2)`` and each pose's
    capsules ``(ends, radii)`` (:meth:`ArmSpec.segments`), for the arguments of
    :func:`check_interception`, which it checks (a ValueError naming what is wrong)."""
    court = court or Court()
    launches = np.asarray(launches, dtype=np.float64)
    if launches.ndim != 2 or launches.shape[1] not in (4, 5):
        raise ValueError(f"launches must have shape (B, 4) or (B, 5), got {launches.shape}")
    poses = np.asarray(poses, dtype=np.float64)
    if poses.ndim == 1:
        poses = np.broadcast_to(poses, (launches.shape[0], poses.shape[0]))
    if poses.shape != (launches.shape[0], arm.n_joints):
        raise ValueError(
            f"poses must have shape ({launches.shape[0]}, {arm.n_joints}) to match launches and "
            f"the {arm.n_joints}-joint arm, got {poses.shape}"
        )
    if not (np.all(np.isfinite(poses)) and np.all(np.isfinite(launches))):
        raise ValueError("poses and launches must be finite")
    path = ball_paths(launches, court, flight_substeps(court, max_steps))
    return (court, path, *arm.segments(poses))


def tool_touches(
    arm: ArmSpec,
    poses: np.ndarray,
    launches: np.ndarray,
    court: Court | None = None,
    max_steps: int | None = None,
) -> np.ndarray:
    """``(B,)`` bool: would the tool alone, the links ignored, meet each ball's free flight?

    Tells the two kinds of link-first misses of :func:`check_interception` apart: a link in
    front of a tool that would have met the ball, or a tool that passes beside the ball and
    a link behind it that catches it. Arguments as for :func:`check_interception`.
    """
    court, path, ends, radii = _held_flights(arm, poses, launches, court, max_steps)
    return _first_contacts(arm, court, path, ends[:, -1:], radii[-1:]).contact_substep >= 0


def _flight_window(arm: ArmSpec, court: Court, path: np.ndarray) -> np.ndarray:
    """``(K, B)`` mask of the ball positions that can touch the arm.

    The flight ends at the first physics step that touches the floor or the out line; of the
    steps up to then, only those within the arm's reach can touch it.
    """
    r = court.ball_radius
    ended = (path[..., 1] < r) | (path[..., 0] > court.width - r)
    end_step = np.where(ended.any(axis=0), ended.argmax(axis=0), path.shape[0] - 1)
    margin = max(arm.link_radius, arm.tool_radius) + r
    near = np.linalg.norm(path - np.asarray(arm.base), axis=-1) < arm.reach + margin
    return near & (np.arange(path.shape[0])[:, None] <= end_step[None, :])


def _first_contacts(
    arm: ArmSpec,
    court: Court,
    path: np.ndarray,
    ends: np.ndarray,
    radii: np.ndarray,
    window: np.ndarray | None = None,
) -> Interception:
    """First arm contact along each path; ``ends``: ``(B, S, 2, 2)`` or one pose's ``(S, 2, 2)``."""
    n = path.shape[1]
    window = _flight_window(arm, court, path) if window is None else window
    ks, bs = np.nonzero(window)
    seg = ends[bs] if ends.ndim == 4 else np.broadcast_to(ends, (bs.size,) + ends.shape)
    touches = _capsule_contacts(path[ks, bs], seg, radii, court.ball_radius)
    hit = touches.any(axis=1)
    ks, bs, touches = ks[hit], bs[hit], touches[hit]

    first = np.full(n, path.shape[0], dtype=np.int64)
    np.minimum.at(first, bs, ks)
    is_first = ks == first[bs]
    intercepted = np.zeros(n, dtype=bool)
    intercepted[bs[is_first]] = touches[is_first, -1]  # the bat is the last capsule

    contacted = first < path.shape[0]
    ball_position = np.full((n, 2), np.nan)
    idx = np.flatnonzero(contacted)
    ball_position[idx] = path[first[idx], idx]
    return Interception(intercepted, np.where(contacted, first, -1), ball_position)


def fixed_pose_rates(
    arm: ArmSpec,
    poses: np.ndarray,
    launches: np.ndarray,
    court: Court | None = None,
    max_steps: int | None = None,
) -> np.ndarray:
    """Fraction of ``launches`` that each of ``poses`` (``(P, n_joints)``) intercepts, held still
    for ``max_steps`` control steps (``None``: an episode of the registered ``Tennis2D-v0``).

    The ball paths are flown once and shared by all poses.
    """
    court = court or Court()
    launches = np.asarray(launches, dtype=np.float64)
    path = ball_paths(launches, court, flight_substeps(court, max_steps))
    window = _flight_window(arm, court, path)
    ks, bs = np.nonzero(window)
    points = path[ks, bs]
    ends, radii = arm.segments(np.asarray(poses, dtype=np.float64))
    margin = radii.max() + court.ball_radius
    rates = np.empty(len(ends))
    for i, pose_ends in enumerate(ends):
        # Only the points inside this pose's bounding box can touch it.
        flat = pose_ends.reshape(-1, 2)
        box = np.all((points > flat.min(0) - margin) & (points < flat.max(0) + margin), axis=1)
        pose_window = np.zeros_like(window)
        pose_window[ks[box], bs[box]] = True
        rates[i] = _first_contacts(
            arm, court, path, pose_ends, radii, pose_window
        ).intercepted.mean()
    return rates
