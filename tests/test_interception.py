import time

import numpy as np
import pymunk
import pytest

from coachgan_envs import ArmSpec, Court, LaunchRanges, Tennis2DEnv, max_episode_steps
from coachgan_envs.tennis.interception import (
    ball_paths,
    check_interception,
    fixed_pose_rates,
    flight_substeps,
    tool_touches,
)
from coachgan_envs.tennis.solver import find_intercepting_poses


def held_episode(env: Tennis2DEnv, condition, pose):
    action = env.arm.normalize(pose).astype(np.float32)
    pose = env.arm.clip(env.arm.denormalize(action))
    env.reset(seed=0, options={"condition": condition, "joint_angles": pose})
    for _ in range(max_episode_steps(env)):
        _, _, terminated, _, info = env.step(action)
        if terminated:
            break
    return pose, info


def test_ball_paths_match_pymunk_bit_for_bit():
    court = Court()
    launches = LaunchRanges().sample(np.random.default_rng(0), 5)
    path = ball_paths(launches, court, 200)
    for b, (x, y, vx, vy, _) in enumerate(launches):
        space = pymunk.Space()
        space.gravity = (0.0, -court.gravity)
        body = pymunk.Body(1.0, 1.0)
        body.position, body.velocity = (x, y), (vx, vy)
        space.add(body, pymunk.Circle(body, court.ball_radius))
        for k in range(200):
            space.step(court.substep_dt)
            assert tuple(body.position) == tuple(path[k, b])


def test_batched_check_agrees_with_the_env():
    env = Tennis2DEnv(control="pose")
    rng = np.random.default_rng(3)
    conditions = env.launch_ranges.sample(rng, 240)
    # Half the poses are searched to intercept, half are random (mostly misses).
    poses, found = find_intercepting_poses(env.arm, conditions[:120], rng)
    poses = np.where(found[:, None], poses, env.arm.sample_poses(rng, 120))
    poses = np.concatenate([poses, env.arm.sample_poses(rng, 120)])
    held, reported = [], []
    for condition, pose in zip(conditions, poses, strict=True):
        pose, info = held_episode(env, condition, pose)
        held.append(pose)
        reported.append(info["intercepted"])
    result = check_interception(env.arm, np.array(held), conditions, env.court)
    reported = np.array(reported)
    assert 60 < reported.sum() < 200  # both outcomes are well represented
    np.testing.assert_array_equal(result.intercepted, reported)


def test_tool_touches_tells_the_two_link_first_misses_apart():
    arm, court = ArmSpec.default(5), Court()
    rng = np.random.default_rng(0)
    launches = LaunchRanges().sample(rng, 400)
    poses, found = find_intercepting_poses(arm, launches, rng)
    launches, poses = (
        launches[found],
        arm.clip(poses[found] + rng.normal(0.0, 0.15, (found.sum(), 5))),
    )
    check = check_interception(arm, poses, launches, court)
    touches = tool_touches(arm, poses, launches, court)
    # The tool's own distance to each free flight, up to the step that lands or leaves
    path = ball_paths(launches, court, flight_substeps(court))
    r = court.ball_radius
    ended = (path[..., 1] < r) | (path[..., 0] > court.width - r)
    flown = np.cumsum(ended, axis=0) - ended == 0
    tool = arm.segments(poses)[0][:, -1]
    a, ab = tool[:, 0], tool[:, 1] - tool[:, 0]
    t = np.clip(np.sum((path - a) * ab, -1) / np.sum(ab * ab, -1), 0.0, 1.0)
    distance = np.linalg.norm(path - a - t[..., None] * ab, axis=-1)
    np.testing.assert_array_equal(touches, np.any(flown & (distance < arm.tool_radius + r), axis=0))
    assert np.all(touches[check.intercepted]) and not np.any(touches[check.contact_substep < 0])
    link_first = ~check.intercepted & (check.contact_substep >= 0)
    assert np.sum(link_first & touches) > 5 and np.sum(link_first & ~touches) > 5


def test_fast_balls_never_pass_through_a_held_bat():
    """Balls fired at the bat from many directions, as fast as the launch rule allows (the
    court's max_ball_speed on their way down to the floor)."""
    env = Tennis2DEnv(control="pose")
    arm, court = env.arm, env.court
    pose = arm.clip(arm.denormalize(np.array([0.55, -0.2, 0.3, 0.4], dtype=np.float32)))
    kin = arm.forward_kinematics(pose)
    centre, along = kin.tool_center, (kin.tool_tip - kin.effector) / arm.tool_length
    normal = np.array([-along[1], along[0]])
    if normal[0] > 0:  # face the wall side, away from the links
        normal = -normal
    shots = 0
    angles = np.linspace(-0.8, 0.8, 25)  # wider angles from the effector side meet a link
    offsets = np.linspace(-0.4, 0.4, 5) * arm.tool_length
    for angle in angles:
        direction = np.cos(angle) * -normal + np.sin(angle) * along
        if direction[0] <= 0:  # a launch moves towards the arm
            continue
        for offset in offsets:
            start = centre + offset * along - 0.5 * direction
            fall = 2.0 * court.gravity * (start[1] - court.ball_radius)
            speed = 0.98 * np.sqrt(court.max_ball_speed(arm) ** 2 - fall)
            t = 0.5 / speed
            velocity = speed * direction + np.array([0.0, 0.5 * court.gravity * t])
            _, info = held_episode(env, [*start, *velocity, 1.0], pose)
            assert info["bat_contact"], (angle, offset)
            shots += 1
    assert shots >= 50
    assert speed > 1.5 * np.hypot(env.launch_ranges.vx[1], env.launch_ranges.vy[1])


def test_check_scores_500_launches_well_under_a_second():
    arm = ArmSpec.default(5)
    rng = np.random.default_rng(0)
    launches = LaunchRanges().sample(rng, 500)
    poses = arm.sample_poses(rng, 500)
    check_interception(arm, poses, launches)  # warm up
    start = time.perf_counter()
    result = check_interception(arm, poses, launches)
    assert time.perf_counter() - start < 0.5
    assert result.intercepted.shape == (500,)


def test_check_rejects_bad_shapes():
    arm = ArmSpec.default(4)
    for check in (check_interception, tool_touches):
        with pytest.raises(ValueError, match="launches"):
            check(arm, np.zeros((3, 4)), np.zeros((3, 3)))
        with pytest.raises(ValueError, match="poses"):
            check(arm, np.zeros((3, 5)), np.zeros((3, 4)))
        with pytest.raises(ValueError, match="finite"):
            check(arm, np.full((1, 4), np.nan), np.ones((1, 4)))
    with pytest.raises(ValueError, match="max_steps must be an integer >= 1"):
        check_interception(arm, np.zeros((1, 4)), np.ones((1, 4)), max_steps=0)


def test_balls_fly_for_an_episode_of_the_registered_env_by_default():
    court = Court(substeps=3)
    steps = max_episode_steps("Tennis2D-v0")
    assert flight_substeps(court) == steps * 3
    assert flight_substeps(court, 7) == 21
    arm = ArmSpec.default(4)
    launches = LaunchRanges().sample(np.random.default_rng(2), 40)
    poses = arm.sample_poses(np.random.default_rng(3), 40)
    default = check_interception(arm, poses, launches)
    explicit = check_interception(arm, poses, launches, max_steps=steps)
    for a, b in zip(default, explicit, strict=True):
        np.testing.assert_array_equal(a, b)


def test_tennis_is_well_posed():
    """Most launches can be intercepted by some pose; no fixed pose intercepts many.

    The best fixed poses are picked on one sample of launches and scored on another, so the
    score is not inflated by picking the luckiest pose for a small sample.
    """
    rng = np.random.default_rng(11)
    search, held_out = LaunchRanges().sample(rng, 200), LaunchRanges().sample(rng, 500)
    for n_joints in (4, 5):
        arm = ArmSpec.default(n_joints)
        poses, found = find_intercepting_poses(arm, search, rng)
        assert found.mean() >= 0.98
        candidates = np.concatenate([poses[found], arm.sample_poses(rng, 50)])
        best = candidates[np.argsort(fixed_pose_rates(arm, candidates, search))[-10:]]
        rates = fixed_pose_rates(arm, best, held_out)
        assert 0.1 < rates.max() <= 0.25
