"""Test helpers shared by several test files."""

import json
import subprocess
import sys
import zipfile
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np

import coachgan_envs  # noqa: F401  (registers Tennis2D-v0)
from coachgan_envs.datasets import ISVDataset
from coachgan_envs.tennis.solver import find_intercepting_poses
from coachgan_envs.wrappers import ISVRecorder

#: The repository root, where ``python -m benchmarks.<name>`` runs.
ROOT = Path(__file__).resolve().parents[1]


class StepCounter(gym.Wrapper):
    """Counts the steps taken through it."""

    def __init__(self, env):
        super().__init__(env)
        self.steps = 0

    def step(self, action):
        self.steps += 1
        return self.env.step(action)


def run_benchmark(name: str, out: Path, *args: str, result: str = "results.json") -> dict:
    """Run ``python -m benchmarks.<name> --out out *args`` from the repository root (failing on
    a non-zero exit) and return the JSON file ``result`` it wrote in ``out``."""
    subprocess.run(
        [sys.executable, "-m", f"benchmarks.{name}", "--out", str(out), *args],
        check=True,
        capture_output=True,
        cwd=ROOT,
    )
    return json.loads((out / result).read_text())


def rewrite_zip_member(src: Path, dst: Path, member: str, edit: Callable[[bytes], bytes]) -> Path:
    """Copy the zip file ``src`` to ``dst`` with ``member`` replaced by ``edit(its bytes)``: a
    file as an older version of the package wrote it."""
    with zipfile.ZipFile(src) as source, zipfile.ZipFile(dst, "w") as target:
        for item in source.infolist():
            content = source.read(item.filename)
            target.writestr(item, edit(content) if item.filename == member else content)
    return dst


def held_contacts(n_launches: int, seed: int) -> ISVDataset:
    """The ISV dataset of Tennis2D episodes (4 joints) in which the arm, held still in a pose
    found to intercept each of ``n_launches`` launches, meets the ball: real contacts without
    an expert."""
    env = ISVRecorder(gym.make("Tennis2D-v0", control="pose"))
    arm = env.unwrapped.arm
    rng = np.random.default_rng(seed)
    launches = env.unwrapped.launch_ranges.sample(rng, n_launches)
    poses, found = find_intercepting_poses(arm, launches, rng)
    for c, q in zip(launches[found], poses[found], strict=True):
        action = arm.normalize(q).astype(np.float32)
        env.reset(options={"condition": c, "joint_angles": arm.clip(arm.denormalize(action))})
        done = False
        while not done:
            _, _, terminated, truncated, _ = env.step(action)
            done = terminated or truncated
    return env.dataset().intercepted_only()
