"""Test helpers shared by several test files."""

import json
import subprocess
import sys
from pathlib import Path

import gymnasium as gym

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


class StepCounter(gym.Wrapper):
    """Counts the steps taken through it."""

    def __init__(self, env):
        super().__init__(env)
        self.steps = 0

    def step(self, action):
        self.steps += 1
        return self.env.step(action)


def run_benchmark(script: str, out: Path, *args: str) -> dict:
    """Run ``benchmarks/<script> --out out *args`` (failing on a non-zero exit) and return the
    ``results.json`` it wrote."""
    subprocess.run(
        [sys.executable, str(BENCHMARKS / script), "--out", str(out), *args],
        check=True,
        capture_output=True,
    )
    return json.loads((out / "results.json").read_text())
