"""An inverse-kinematics search for poses that intercept a ball, used to measure the task.

For every launch it places the bat across the ball's path at several points of the flight
(damped least squares on the bat centre and bat angle, inside the joint limits) and keeps the
first candidate that the batched interception check accepts. It answers "can some pose
intercept this ball?", the well-posedness question of the Tennis2D docstring; it is not a policy.
"""

from __future__ import annotations

import numpy as np

from coachgan_envs.arm import ArmSpec
from coachgan_envs.tennis.court import Court
from coachgan_envs.tennis.interception import (
    _flight_window,
    ball_paths,
    check_interception,
    flight_substeps,
)


def solve_bat_pose(
    arm: ArmSpec,
    bat_center: np.ndarray,
    bat_angle: np.ndarray | None,
    q0: np.ndarray,
    iterations: int = 60,
    damping: float = 0.05,
) -> np.ndarray:
    """Batched damped-least-squares IK: poses ``(M, n_joints)`` that put the bat centre at
    ``bat_center (M, 2)``, pointing along ``bat_angle (M,)`` (any direction if ``None``), from
    the start poses ``q0``, inside the joint limits."""
    q = arm.clip(np.array(q0, dtype=np.float64))
    rows = 2 if bat_angle is None else 3
    eye = np.eye(rows) * damping**2
    for _ in range(iterations):
        kin = arm.forward_kinematics(q)
        err = bat_center - kin.tool_center
        lever = kin.tool_center[:, None, :] - kin.joints[:, :-1, :]  # (M, N, 2)
        jac = np.stack([-lever[..., 1], lever[..., 0]], axis=1)
        if bat_angle is not None:
            err_ang = np.angle(np.exp(1j * (bat_angle - kin.link_angles[:, -1])))
            err = np.concatenate([err, err_ang[:, None]], axis=1)
            jac = np.concatenate([jac, np.ones((len(q), 1, arm.n_joints))], axis=1)
        step = np.linalg.solve(jac @ jac.transpose(0, 2, 1) + eye, err[..., None])
        q = arm.clip(q + (jac.transpose(0, 2, 1) @ step)[..., 0])
    return q


def find_intercepting_poses(
    arm: ArmSpec,
    launches: np.ndarray,
    rng: np.random.Generator,
    court: Court | None = None,
    max_steps: int | None = None,
    points_per_path: int = 8,
    restarts: int = 3,
) -> tuple[np.ndarray, np.ndarray]:
    """For each launch, search a pose that intercepts it within ``max_steps`` control steps
    (``None``: an episode of the registered ``Tennis2D-v0``).

    Returns ``(poses, found)``: ``(B, n_joints)`` poses (NaN rows where none was found) and the
    ``(B,)`` bool mask of launches for which an intercepting pose was found.
    """
    court = court or Court()
    launches = np.asarray(launches, dtype=np.float64)
    n = launches.shape[0]
    path = ball_paths(launches, court, flight_substeps(court, max_steps))
    window = _flight_window(arm, court, path)

    # Candidate bat centres: points spread over the part of each flight within reach.
    cand_launch, cand_center, cand_angle = [], [], []
    for b in range(n):
        ks = np.flatnonzero(window[:, b])
        if ks.size == 0:
            continue
        picks = ks[np.linspace(0, ks.size - 1, points_per_path).round().astype(int)]
        vel = launches[b, 2:4] + np.outer(picks + 1, [0.0, -court.gravity * court.substep_dt])
        heading = np.arctan2(vel[:, 1], vel[:, 0])
        # The bat stands across the path, tip up or tip down.
        for turn in (0.5 * np.pi, -0.5 * np.pi):
            cand_launch.append(np.full(picks.size, b))
            cand_center.append(path[picks, b])
            cand_angle.append(heading + turn)
    poses = np.full((n, arm.n_joints), np.nan)
    if not cand_launch:
        return poses, np.zeros(n, dtype=bool)
    cand_launch = np.concatenate(cand_launch)
    cand_center = np.concatenate(cand_center)
    cand_angle = np.concatenate(cand_angle)

    found = np.zeros(n, dtype=bool)
    for _ in range(restarts):
        todo = ~found[cand_launch]
        if not todo.any():
            break
        q0 = arm.sample_poses(rng, int(todo.sum()))
        q = solve_bat_pose(arm, cand_center[todo], cand_angle[todo], q0)
        ok = check_interception(arm, q, launches[cand_launch[todo]], court, max_steps).intercepted
        for b, pose in zip(cand_launch[todo][ok], q[ok], strict=True):
            if not found[b]:
                found[b] = True
                poses[b] = pose
    return poses, found
