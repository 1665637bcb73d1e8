"""The examples run as a user would run them, and print what they promise (slow)."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.slow
def test_custom_arm_example_transfers_to_the_3_joint_student():
    out = subprocess.run(
        [sys.executable, str(EXAMPLES / "coachgan_custom_arm.py")],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    scores = {
        name: float(value)
        for name, value in re.findall(
            r"^(expert|untrained student|student) .*?([0-9.]+)$", out, re.M
        )
    }
    assert scores["expert"] > 0.9, out
    assert scores["student"] >= 0.9 * scores["expert"] and scores["untrained student"] < 0.2, out
