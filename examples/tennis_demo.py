"""Play Tennis2D, record its intermediate state variables and draw a picture of a hit.

For every episode the demo reads the ball's launch condition, searches a pose whose bat
intercepts that ball (the IK search used to measure the task, standing in for an expert until
the CoachGAN pipeline trains one) and holds it in pose control. An ``ISVRecorder`` turns the
episodes into an ISV dataset, written to ``OUT/isv_dataset.npz``; ``OUT/tennis.png`` shows one
rally. Run::

    python examples/tennis_demo.py --out runs/demo --episodes 200
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import matplotlib
import numpy as np

import coachgan_envs  # noqa: F401  (registers Tennis2D-v0)
from coachgan_envs.datasets import ISVDataset
from coachgan_envs.tennis.solver import find_intercepting_poses
from coachgan_envs.wrappers import ISVRecorder

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=Path("runs/demo"))
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--n-joints", type=int, default=4)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    env = ISVRecorder(
        gym.make("Tennis2D-v0", n_joints=args.n_joints, control="pose", render_mode="rgb_array")
    )
    tennis = env.unwrapped
    rng = np.random.default_rng(args.seed)
    frames = []
    obs, info = env.reset(seed=args.seed)
    for _ in range(args.episodes):
        poses, found = find_intercepting_poses(tennis.arm, info["condition"][None], rng)
        pose = poses[0] if found[0] else tennis.joint_angles
        action = tennis.arm.normalize(pose).astype(np.float32)
        while True:
            obs, reward, terminated, truncated, info = env.step(action)
            if not frames and info["is_success"]:
                frames.append(env.render())  # the first rally that reached the wall
            if terminated or truncated:
                break
        obs, info = env.reset()

    args.out.mkdir(parents=True, exist_ok=True)
    path = env.save(args.out / "isv_dataset.npz")
    dataset = ISVDataset.load(path)
    summary = dataset.summary()
    print(f"episodes              {summary['n']}")
    print(f"intercepted           {summary['intercept_rate']:.3f}")
    print(f"returned to the wall  {summary['success_rate']:.3f}")
    print(f"mean |wall - target|  {summary['mean_abs_height_error']:.3f} m")
    print(f"wrote {path} ({len(dataset.successful())} successful rows)")

    picture = args.out / "tennis.png"
    plt.imsave(picture, frames[0] if frames else env.render())
    print(f"wrote {picture}")
    env.close()


if __name__ == "__main__":
    main()
