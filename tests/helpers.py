"""Test helpers shared by several test files."""

import json
import subprocess
import sys
import zipfile
from collections.abc import Callable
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
