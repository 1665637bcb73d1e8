"""The FetchReach-to-3D-arms CoachGAN study runs end to end on its smoke preset and writes what
it promises (slow: about a minute)."""

import numpy as np
import pytest
from helpers import run_benchmark

from benchmarks.coachgan_fetch import STUDENT_ARMS, load_isv_dataset
from coachgan_sb3.coachgan.teacher import load_teacher


@pytest.mark.slow
def test_coachgan_fetch_smoke(tmp_path):
    results = run_benchmark("coachgan_fetch", tmp_path, "--preset", "smoke", "--serial")
    assert len(STUDENT_ARMS) == 3
    kinds = ("untrained_student_", "student_")
    students = [f"{kind}{arm}" for arm in STUDENT_ARMS for kind in kinds]
    models = ["expert", *students, *(f"sac_her_scratch_{arm}" for arm in STUDENT_ARMS)]
    assert list(results["per_seed"][0]["results"]) == models
    for name in models:
        for key in ("success", "train_seconds"):
            stats = results[name][key]
            assert set(stats) >= {"mean", "std", "per_seed"} and len(stats["per_seed"]) == 1
            assert stats["mean"] == stats["per_seed"][0]
        assert 0.0 <= results[name]["success"]["mean"] <= 1.0
    seed = results["per_seed"][0]
    for arm in STUDENT_ARMS:
        # The students' training seconds, and the baselines trained for the transfer's
        assert results[f"student_{arm}"]["train_seconds"]["mean"] > 0
        assert 0.0 <= results[f"student_{arm}"]["analytic_success"]["mean"] <= 1.0
        transfer = seed["extra"]["transfer_seconds"][arm]
        assert transfer > seed["seconds"][f"student_{arm}"] > 0
        assert seed["seconds"][f"sac_her_scratch_{arm}"] >= transfer
        assert seed["extra"]["baseline_steps"][arm] > 0
    # Each baseline has its arm's time, and two run at a time (on the two cores)
    baselines = sum(seed["seconds"][f"sac_her_scratch_{arm}"] for arm in STUDENT_ARMS)
    assert seed["extra"]["stage_seconds"]["baselines"] < 0.9 * baselines
    assert results["transfer_seconds"]["teacher"]["mean"] > 0
    # The seed's ISV dataset (episodes that ended within FetchReach's 5 cm) and its teacher
    goals, grippers = load_isv_dataset(tmp_path / "seed0" / "isv_dataset.npz")
    assert goals.shape == grippers.shape and goals.shape[1] == 3
    assert len(goals) == seed["extra"]["isv"]["teacher_pairs"] >= 2
    assert np.all(np.linalg.norm(grippers - goals, axis=1) <= 0.05)
    assert load_teacher(tmp_path / "seed0" / "teacher.pt").fitted
    assert (tmp_path / "coachgan_fetch.png").stat().st_size > 10_000
