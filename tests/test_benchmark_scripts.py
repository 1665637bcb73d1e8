"""The study scripts run end to end on tiny settings and write what they promise."""

import json
import subprocess
import sys

import pytest
from helpers import ROOT, run_benchmark

MODELS = (
    "expert",
    "untrained_student",
    "fake_expert_generator",
    "actual_kinematics",
    "approximated_kinematics",
    "rebound_speed",
)


@pytest.mark.slow
def test_coachgan_transfer_smoke(tmp_path):
    results = run_benchmark("coachgan_transfer", tmp_path, "--preset", "smoke", "--no-progress")
    for name in MODELS:
        for key in ("interception", "train_seconds"):
            stats = results[name][key]
            assert set(stats) >= {"mean", "std", "per_seed"} and len(stats["per_seed"]) == 1
            assert stats["mean"] == stats["per_seed"][0]
        assert 0.0 <= results[name]["interception"]["mean"] <= 1.0
    for figure in (
        "fig6_adversarial_losses",
        "fig7_teacher_map",
        "fig8_solutions",
        "fig11_interception",
    ):
        assert (tmp_path / f"{figure}.png").stat().st_size > 10_000


@pytest.mark.slow
def test_coachgan_reacher_smoke(tmp_path):
    # A barely trained expert ends few episodes at the goal, but passes some: --isv first
    results = run_benchmark("coachgan_reacher", tmp_path, "--preset", "smoke", "--isv", "first")
    for name in (
        "expert",
        "untrained_student_3_links",
        "student_3_links",
        "untrained_student_4_links",
        "student_4_links",
    ):
        for key in ("success", "train_seconds"):
            stats = results[name][key]
            assert set(stats) >= {"mean", "std", "per_seed"} and len(stats["per_seed"]) == 1
            assert stats["mean"] == stats["per_seed"][0]
        assert 0.0 <= results[name]["success"]["mean"] <= 1.0
    assert results["student_3_links"]["train_seconds"]["mean"] > 0
    assert 0.0 <= results["student_4_links"]["analytic_success"]["mean"] <= 1.0
    assert results["isv"] == "first" and results["per_seed"][0]["extra"]["isv"]["n"] == 200
    assert (tmp_path / "coachgan_reacher.png").stat().st_size > 10_000


def test_tennis_containment_counts_no_ball_outside(tmp_path):
    args = ["-m", "benchmarks.tennis_containment", "--steps", "400", "--out", str(tmp_path)]
    subprocess.run([sys.executable, *args], check=True, capture_output=True, cwd=ROOT)
    rows = json.loads((tmp_path / "containment.json").read_text())["results"]
    assert len(rows) == 8
    for row in rows.values():
        assert row["episodes"] > 0 and row["ball_left_court"] == 0
        assert sum(row["ends"].values()) == row["episodes"]
