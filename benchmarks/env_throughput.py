"""Env steps per second of this package's envs beside Gymnasium's Reacher-v5 and Pendulum-v1.

Every env is made with ``gym.make`` (so all carry the same standard wrappers) and stepped with
pre-drawn uniform random actions, resetting when an episode ends (reset time counts). The envs
take turns for several rounds and the table reports medians, with each env's speed as a ratio
of Reacher-v5's measured in the same round (goals: Tennis2D at least 1.0, the 2-link planar
reacher at least 0.9). It also times the batched
interception check on 500 launches. Usage::

    python -m benchmarks.env_throughput --out benchmarks/results
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np

import coachgan_envs  # noqa: F401  (registers this package's ids)
from benchmarks.figures import pyplot, save_figure
from benchmarks.harness import add_out, command_line, machine, print_table, study_parser, write_json
from coachgan_envs import ArmSpec, LaunchRanges
from coachgan_envs.tennis.interception import check_interception

ENVS = {
    "Tennis2D-v0 velocity 4j": ("Tennis2D-v0", {"control": "velocity", "n_joints": 4}),
    "Tennis2D-v0 velocity 5j": ("Tennis2D-v0", {"control": "velocity", "n_joints": 5}),
    "Tennis2D-v0 pose 4j": ("Tennis2D-v0", {"control": "pose", "n_joints": 4}),
    "Tennis2D-v0 pose 5j": ("Tennis2D-v0", {"control": "pose", "n_joints": 5}),
    "PlanarReacher-v0 torque 2l": ("PlanarReacher-v0", {}),
    "PlanarReacher-v0 pose 2l": ("PlanarReacher-v0", {"control": "pose"}),
    "PlanarReacher-v0 torque 4l": ("PlanarReacher-v0", {"n_links": 4}),
    "PlanarReacherGoal-v0 2l": ("PlanarReacherGoal-v0", {}),
    "UnityReacher-v0": ("UnityReacher-v0", {}),
    "Reacher-v5": ("Reacher-v5", {}),
    "Pendulum-v1": ("Pendulum-v1", {}),
}
BASELINE = "Reacher-v5"


def steps_per_second(env: gym.Env, actions: np.ndarray) -> float:
    env.reset(seed=0)
    start = time.perf_counter()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    return len(actions) / (time.perf_counter() - start)


def launches_per_second(n_joints: int, n_launches: int = 500, repeats: int = 5) -> float:
    rng = np.random.default_rng(0)
    arm = ArmSpec.default(n_joints)
    launches, poses = LaunchRanges().sample(rng, n_launches), arm.sample_poses(rng, n_launches)
    check_interception(arm, poses, launches)  # warm-up
    start = time.perf_counter()
    for _ in range(repeats):
        check_interception(arm, poses, launches)
    return repeats * n_launches / (time.perf_counter() - start)


def main() -> None:
    parser = study_parser(__doc__)
    parser.add_argument("--steps", type=int, default=5000, help="steps per env per round")
    parser.add_argument("--rounds", type=int, default=5)
    add_out(parser, default="benchmarks/results")
    args = parser.parse_args()

    envs = {name: gym.make(env_id, **kw) for name, (env_id, kw) in ENVS.items()}
    rng = np.random.default_rng(0)
    actions = {
        name: rng.uniform(
            env.action_space.low, env.action_space.high, (args.steps,) + env.action_space.shape
        ).astype(np.float32)
        for name, env in envs.items()
    }
    rates: dict[str, list[float]] = {name: [] for name in envs}
    for _ in range(args.rounds):
        for name, env in envs.items():
            rates[name].append(steps_per_second(env, actions[name]))

    baseline = np.array(rates[BASELINE])
    results = {
        name: {
            "steps_per_second": float(np.median(r)),
            "per_round": r,
            f"ratio_to_{BASELINE}": float(np.median(np.array(r) / baseline)),
        }
        for name, r in rates.items()
    }
    check = {f"{n}j": launches_per_second(n) for n in (4, 5)}

    ratio = f"ratio_to_{BASELINE}"
    print_table(
        [("env", "<28"), ("steps/s", ">10.0f"), (f"vs {BASELINE}", ">14.2f")],
        ((name, r["steps_per_second"], r[ratio]) for name, r in results.items()),
    )
    for name, rate in check.items():
        print(f"{'interception check ' + name:<28} {rate:>10.0f} launches/s")

    payload = {
        "command": command_line(),
        "machine": machine(),
        "envs": results,
        "interception_check_launches_per_second": check,
    }
    write_json(args.out / "env_throughput.json", payload)
    fig, ax = pyplot().subplots(figsize=(8, 4.5))
    names = list(results)
    ax.barh(names, [results[n]["steps_per_second"] for n in names], color="tab:blue")
    ax.set_xlabel("env steps per second (median of rounds)")
    ax.invert_yaxis()
    fig.tight_layout()
    save_figure(fig, args.out / "env_throughput.png", dpi=120)
    print(f"wrote {args.out / 'env_throughput.json'}")


if __name__ == "__main__":
    main()
