"""The FetchReach-to-3D-arms CoachGAN study runs end to end on its smoke preset and writes what
it promises (slow: about two minutes, the rerun from its expert included)."""

import gymnasium as gym
import numpy as np
import pytest
from helpers import run_benchmark

from benchmarks.coachgan_fetch import (
    EXPERT_ENV_ID,
    STUDENT_ARMS,
    drawn_goals,
    fetch_outcome,
    load_isv_dataset,
    play,
)
from coachgan_sb3.coachgan.teacher import load_teacher


def test_goals_drawn_without_playing_are_the_played_ones():
    """--expert-from draws the held-out goals again without the expert: FetchReach's steps do
    not change the goals its later resets draw (two copies, three rounds)."""
    rng = np.random.default_rng(0)
    envs = [gym.make(EXPERT_ENV_ID) for _ in range(2)]
    played = play(envs, 5, lambda _, obs: rng.uniform(-1, 1, (len(obs["observation"]), 4)),
                  fetch_outcome, seed=7)  # fmt: skip
    again = drawn_goals([gym.make(EXPERT_ENV_ID) for _ in range(2)], 5, seed=7)
    np.testing.assert_array_equal(again, played.goal)
    assert len(np.unique(again, axis=0)) == 5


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

    # The same seed from the run's saved expert scores and ISV dataset: everything after them
    # again, but the baselines, which train for the new transfer's seconds
    again = run_benchmark(
        "coachgan_fetch", tmp_path / "again", "--preset", "smoke", "--serial",
        "--expert-from", str(tmp_path),
    )  # fmt: skip
    first, second = seed, again["per_seed"][0]
    for run in (first, second):
        for arm in STUDENT_ARMS:
            del run["results"][f"sac_her_scratch_{arm}"]
    assert second["results"] == first["results"]
    for key in ("expert", "isv_dataset"):
        assert second["seconds"][key] == first["seconds"][key]
    assert second["extra"]["isv"] == first["extra"]["isv"]
    assert second["extra"]["expert_from"] == str(tmp_path.resolve())
