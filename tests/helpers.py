"""Test helpers shared by several test files."""

import json
import subprocess
import sys
from pathlib import Path

import gymnasium as gym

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


def run_benchmark(name: str, out: Path, *args: str) -> dict:
    """Run ``python -m benchmarks.<name> --out out *args`` from the repository root (failing on
    a non-zero exit) and return the ``results.json`` it wrote."""
    subprocess.run(
        [sys.executable, "-m", f"benchmarks.{name}", "--out", str(out), *args],
        check=True,
        capture_output=True,
        cwd=ROOT,
    )
    return json.loads((out / "results.json").read_text())
