"""The study scripts run end to end on tiny settings and write what they promise."""

import json
import math
import subprocess
import sys
import time
from dataclasses import asdict

import numpy as np
import pytest
from helpers import ROOT, held_contacts, run_benchmark

from benchmarks.coachgan_reacher import PRESETS as REACHER_PRESETS
from benchmarks.coachgan_reacher import STUDENT_ARMS, summarize
from benchmarks.coachgan_transfer import _expert_contact, _shown_launches, train_student
from benchmarks.harness import StageClock, print_stage_times
from coachgan_envs import ArmSpec, LaunchRanges, Tennis2DEnv
from coachgan_envs.datasets import GoalISVDataset
from coachgan_envs.tennis.solver import find_intercepting_poses
from coachgan_sb3.coachgan import (
    AnalyticFK,
    CoachGANStudent,
    ConditionalWGANGP,
    ISVChain,
    ReboundPredictor,
    TeacherEnsemble,
    fit_teachers,
    load_teacher,
)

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
    stages = results["per_seed"][0]["extra"]["stage_seconds"]
    assert list(stages)[0].startswith("expert") and all(value > 0 for value in stages.values())
    for figure in (
        "fig6_adversarial_losses",
        "fig7_teacher_map",
        "fig8_solutions",
        "fig11_interception",
    ):
        assert (tmp_path / f"{figure}.png").stat().st_size > 10_000

    # The same seed from the run's saved expert and ISV dataset: everything after them again
    again = run_benchmark(
        "coachgan_transfer", tmp_path / "again", "--preset", "smoke", "--no-progress",
        "--expert-from", str(tmp_path),
    )  # fmt: skip
    first, second = results["per_seed"][0], again["per_seed"][0]
    # PPO from scratch trains for the transfer's wall time, so its steps are the machine's
    del first["results"]["ppo_scratch_5_joints"], second["results"]["ppo_scratch_5_joints"]
    assert second["results"] == first["results"]
    for key in ("expert", "isv_dataset"):
        assert second["seconds"][key] == first["seconds"][key]
    assert second["extra"]["expert_from"] == str(tmp_path.resolve())
    assert second["extra"]["expert_steps"] == first["extra"]["expert_steps"]


@pytest.mark.slow
def test_coachgan_reacher_smoke(tmp_path):
    # A barely trained expert ends few episodes at the goal, but passes some: --isv first
    results = run_benchmark("coachgan_reacher", tmp_path, "--preset", "smoke", "--isv", "first")
    students = [f"{kind}student_{arm}" for arm in STUDENT_ARMS for kind in ("untrained_", "")]
    assert len(students) == 12
    for name in ["expert", *students]:
        for key in ("success", "train_seconds"):
            stats = results[name][key]
            assert set(stats) >= {"mean", "std", "per_seed"} and len(stats["per_seed"]) == 1
            assert stats["mean"] == stats["per_seed"][0]
        assert 0.0 <= results[name]["success"]["mean"] <= 1.0
    assert results["student_3_links"]["train_seconds"]["mean"] > 0
    assert 0.0 <= results["student_5_unequal_links"]["analytic_success"]["mean"] <= 1.0
    assert results["isv"] == "first" and results["per_seed"][0]["extra"]["isv"]["n"] == 200
    # What a rerun needs to diagnose the seed
    assert len(GoalISVDataset.load(tmp_path / "seed0" / "isv_dataset.npz")) == 200
    teacher = load_teacher(tmp_path / "seed0" / "teacher.pt")  # the smoke preset's 2 starts
    assert isinstance(teacher, TeacherEnsemble) and len(teacher.members) == 2 and teacher.fitted
    assert (tmp_path / "coachgan_reacher.png").stat().st_size > 10_000

    # The same seed from the run's saved expert scores and ISV dataset: everything after them
    again = run_benchmark(
        "coachgan_reacher", tmp_path / "again", "--preset", "smoke", "--isv", "first",
        "--expert-from", str(tmp_path),
    )  # fmt: skip
    first, second = results["per_seed"][0], again["per_seed"][0]
    assert second["results"] == first["results"]
    for key in ("expert", "isv_dataset"):
        assert second["seconds"][key] == first["seconds"][key]
    assert second["extra"]["expert_from"] == str(tmp_path.resolve())


def test_tennis_containment_counts_no_ball_outside(tmp_path):
    containment = run_benchmark(
        "tennis_containment", tmp_path, "--steps", "400", result="containment.json"
    )
    rows = containment["results"]
    assert len(rows) == 8
    for row in rows.values():
        assert row["episodes"] > 0 and row["ball_left_court"] == 0
        assert sum(row["ends"].values()) == row["episodes"]


def test_coachgan_reacher_diagnostics_reads_a_saved_teacher(tmp_path):
    """On a teacher of fingertips that are exactly the goals, the diagnostics say how the
    students miss, per student seed."""
    goals = np.random.default_rng(0).uniform(-0.14, 0.14, size=(400, 2))
    teacher = ConditionalWGANGP(2, 2, hidden=(16,))
    teacher.fit(goals, goals, n_steps=30)
    teacher.save(tmp_path / "run" / "teacher.pt")
    args = ["--run", str(tmp_path / "run"), "--links", "3", "--student-seeds", "0", "1"]
    args += ["--steps", "20", "--goals", "30"]
    diagnostics = "coachgan_reacher_diagnostics"
    rows = run_benchmark(diagnostics, tmp_path, *args, result="diagnostics.json")["students"]
    assert list(rows) == ["3 links, student seed 0", "3 links, student seed 1"]
    for row in rows.values():
        assert 0 <= row["missed"] <= 30 and 0.0 <= row["success"] <= 1.0
        assert np.isfinite(row["verdict"]) and row["fake_expert_gap_m"] > 0.0
        assert 0.0 <= row["saturated_missed"] <= 1.0


def test_reacher_diagnostics_judge_by_one_start_of_an_ensemble(tmp_path):
    goals = np.random.default_rng(0).uniform(-0.14, 0.14, size=(400, 2))
    ensemble = fit_teachers(goals, goals, n_steps=30, members=2, hidden=(16,))
    ensemble.save(tmp_path / "ensemble" / "teacher.pt")
    ensemble.members[1].save(tmp_path / "alone" / "teacher.pt")
    args = ["--links", "3", "--student-seeds", "0", "--steps", "20", "--goals", "30"]
    diagnostics = "coachgan_reacher_diagnostics"
    rows = {
        name: run_benchmark(
            diagnostics,
            tmp_path / name,
            "--run",
            str(tmp_path / run),
            *args,
            *member,
            result="diagnostics.json",
        )["students"]
        for name, run, member in (
            ("both", "ensemble", []),
            ("member1", "ensemble", ["--member", "1"]),
            ("alone", "alone", []),
        )
    }
    assert rows["member1"] == rows["alone"]  # --member 1 is that start, judging alone
    assert rows["both"] != rows["alone"]


class _HoldPose:
    """An "expert" that commands one pose whatever the ball."""

    def __init__(self, action: np.ndarray) -> None:
        self.action = action

    def predict(self, obs, deterministic=True):
        return self.action, None


def test_transfer_figures_show_launches_the_expert_intercepted():
    env = Tennis2DEnv(n_joints=4, control="pose")
    rng = np.random.default_rng(0)
    held = LaunchRanges().sample(rng, 30)
    poses, found = find_intercepting_poses(env.arm, held[5:6], rng)
    assert found[0]
    # Holding the pose that intercepts launch 5 intercepts few others: launch 5 is shown first
    expert = _HoldPose(env.arm.normalize(poses[0]).astype(np.float32))
    shown = _shown_launches(expert, env, held)
    hits = [i for i, c in enumerate(held) if np.all(np.isfinite(_expert_contact(expert, env, c)))]
    assert 5 in hits and len(shown) == 2
    np.testing.assert_array_equal(shown[0][0], held[hits[0]])
    assert np.all(np.isfinite(shown[0][1]))
    # An expert that misses every ball: the first launches, marked as missed (NaN)
    folded = _HoldPose(np.full(4, -1.0, dtype=np.float32))
    missed = _shown_launches(folded, env, held)
    np.testing.assert_array_equal([c for c, _ in missed], held[:2])
    assert all(np.isnan(bat).all() for _, bat in missed)


def test_a_study_student_depends_on_its_seed_alone(tmp_path):
    """The main job trains students in two processes, in whatever order they come: a student's
    draws must not depend on the students trained before it, and its saved file loads back
    the same poses."""
    data = held_contacts(12, seed=0)
    teacher = ConditionalWGANGP(5, 2, hidden=(16,))
    teacher.fit(data.condition, data.bat_position, n_steps=5)
    fk, launches = (
        AnalyticFK(ArmSpec.default(5)),
        LaunchRanges().sample(np.random.default_rng(1), 20),
    )
    first, _ = train_student(teacher, fk, 20, 3, tmp_path / "first.zip")
    train_student(teacher, fk, 20, 4, tmp_path / "between.zip")  # moves torch's global state
    second, _ = train_student(teacher, fk, 20, 3, tmp_path / "second.zip")
    other, _ = train_student(teacher, fk, 20, 4, tmp_path / "other.zip")
    poses = first.sample_poses(launches, seed=3)
    np.testing.assert_array_equal(second.sample_poses(launches, seed=3), poses)
    assert not np.array_equal(other.sample_poses(launches, seed=3), poses)
    loaded = CoachGANStudent.load(
        tmp_path / "first.zip", env=Tennis2DEnv(n_joints=5, control="pose")
    )
    np.testing.assert_array_equal(loaded.sample_poses(launches, seed=3), poses)


def test_the_stage_clock_sums_a_stage_that_runs_twice_and_prints_the_rest(capsys):
    clock = StageClock()
    for stage in ("fit", "score", "fit"):
        with clock(stage):
            time.sleep(0.01)
    assert list(clock.seconds) == ["fit", "score"]
    assert clock.seconds["fit"] >= 0.02 and 0.01 <= clock.seconds["score"] < clock.seconds["fit"]
    print_stage_times([clock.seconds, {"fit": 1.0}], total=2.0)
    lines = capsys.readouterr().out.splitlines()
    assert lines[1] == "Where the 2 s went:"
    fit, other = lines[3].split(), lines[-1].split()
    assert fit[0] == "fit" and float(fit[1]) == pytest.approx(1.0 + clock.seconds["fit"], abs=0.05)
    assert other[0] == "other" and float(other[-2]) == pytest.approx(
        2.0 - 1.0 - sum(clock.seconds.values()), abs=0.05
    )

    # Seeds side by side: more seconds in the stages than on the clock, shares of their sum
    print_stage_times([{"fit": 3.0, "score": 1.0}, {"fit": 3.0, "score": 1.0}], total=5.0)
    lines = capsys.readouterr().out.splitlines()
    assert lines[1].startswith("Where the time went: 8 s in the stages") and "in 5 s" in lines[1]
    rows = [line.split() for line in lines[3:]]
    assert [(r[0], float(r[1]), r[2]) for r in rows] == [
        ("fit", 6.0, "75.0%"),
        ("score", 2.0, "25.0%"),
    ]


def test_the_reach_studies_give_success_as_a_fraction_of_the_experts():
    def seed(expert: float, student: float) -> dict:
        results = {"expert": {"success": expert}, "student_arm": {"success": student}}
        return {"results": results, "seconds": {"student_arm": 2.0}}

    summary = summarize([seed(0.8, 0.5), seed(0.4, 0.4)])  # means 0.6 and 0.45
    assert summary["student_arm"]["success_vs_expert"] == pytest.approx(0.45 / 0.6)
    assert summary["student_arm"]["train_seconds"]["mean"] == 2.0
    assert "success_vs_expert" not in summary["expert"]
    # An expert that never succeeded: no ratio to give (not a ZeroDivisionError)
    assert math.isnan(summarize([seed(0.0, 0.5)])["student_arm"]["success_vs_expert"])


def test_arm_cost_compares_a_student_with_ppo_from_scratch(tmp_path):
    """Tiny budgets: the table's cost is the student's first training second at or above PPO's
    final interception, over PPO's whole training time."""
    launches = LaunchRanges().sample(np.random.default_rng(0), 300)
    arm = Tennis2DEnv(n_joints=4, control="pose").arm
    poses, found = find_intercepting_poses(arm, launches, np.random.default_rng(1))
    teacher = ConditionalWGANGP(5, 2, hidden=(16,))
    teacher.fit(launches[found], arm.tool_position(poses[found]), n_steps=30)
    teacher.save(tmp_path / "run" / "teacher.pt")
    args = ["--run", str(tmp_path / "run"), "--arms", "3_joints", "--ppo-steps", "1024"]
    args += ["--student-steps", "200", "--held-out", "60"]
    results = run_benchmark("coachgan_arm_cost", tmp_path, *args)
    row = results["arms"]["3_joints"]
    ppo, student = row["ppo_from_scratch"], row["coachgan_student"]
    assert row["links"] == [0.7, 0.5, 0.3] and ppo["train_seconds"] > 0
    assert len(student["curve"]["seconds"]) == len(student["curve"]["interception"]) == 3
    curve = zip(student["curve"]["seconds"], student["curve"]["interception"], strict=True)
    reached = [seconds for seconds, value in curve if value >= ppo["interception"]]
    assert row["student_seconds_to_ppo_final"] == (reached[0] if reached else None)
    if reached:
        assert row["cost_ratio"] == pytest.approx(reached[0] / ppo["train_seconds"])
    assert (tmp_path / "arm_cost.png").stat().st_size > 10_000


def test_transfer_diagnostics_split_the_misses_of_retrained_students(tmp_path):
    launches = LaunchRanges().sample(np.random.default_rng(0), 300)
    env = Tennis2DEnv(n_joints=5, control="pose")
    poses, found = find_intercepting_poses(env.arm, launches, np.random.default_rng(1))
    teacher = ConditionalWGANGP(5, 2, hidden=(16,))
    teacher.fit(launches[found], env.arm.tool_position(poses[found]), n_steps=30)
    CoachGANStudent("MlpPolicy", env, teacher=teacher).save(
        tmp_path / "run" / "student_actual_kinematics.zip"
    )
    args = ["--run", str(tmp_path / "run"), "--kinds", "actual_kinematics"]
    args += ["--student-seeds", "0", "1", "--steps", "20", "--launches", "40"]
    diagnostics = "coachgan_transfer_diagnostics"
    rows = run_benchmark(diagnostics, tmp_path, *args, result="diagnostics.json")["students"]
    assert list(rows) == [f"actual_kinematics, student seed {s}" for s in (0, 1)]
    for row in rows.values():
        missed = round(40 * (1 - row["interception"]))
        assert row["link_first"] + row["no_contact"] == missed and np.isfinite(row["verdict"])
        assert row["bat_blocked"] + row["bat_beside"] == row["link_first"]


def test_transfer_diagnostics_refit_the_rebound_teacher_from_the_isv_dataset(tmp_path):
    held_contacts(40, seed=0).save(tmp_path / "seed3" / "isv_dataset.npz")
    args = ["--run", str(tmp_path / "seed3"), "--kinds", "--refit-rebound", "far", "near"]
    args += ["--teacher-steps", "5", "--student-seeds", "0", "--steps", "10", "--launches", "30"]
    diagnostics = "coachgan_transfer_diagnostics"
    rows = run_benchmark(diagnostics, tmp_path, *args, result="diagnostics.json")["students"]
    assert list(rows) == [
        f"rebound_speed, refit, {m} misses, student seed 0" for m in ("far", "near")
    ]
    for row in rows.values():
        missed = round(30 * (1 - row["interception"]))
        assert row["link_first"] + row["no_contact"] == missed and np.isfinite(row["verdict"])


def test_transfer_diagnostics_average_the_runs_own_rebound_predictor_with_more(tmp_path):
    run = tmp_path / "seed3"
    held_contacts(40, seed=0).save(run / "isv_dataset.npz")
    env = Tennis2DEnv(n_joints=5, control="pose")
    own = ReboundPredictor(hidden=(8,))
    rebound = ISVChain(AnalyticFK(env.arm), own)
    CoachGANStudent("MlpPolicy", env, isv_map=rebound).save(run / "student_rebound_speed.zip")
    args = ["--run", str(run), "--kinds", "--rebound-members", "1", "2"]
    args += ["--teacher-steps", "5", "--student-seeds", "0", "--steps", "10", "--launches", "30"]
    diagnostics = "coachgan_transfer_diagnostics"
    rows = run_benchmark(diagnostics, tmp_path, *args, result="diagnostics.json")["students"]
    assert list(rows) == [
        f"rebound_speed, own predictor and {k} more, student seed 0" for k in (0, 1)
    ]
    for row in rows.values():
        assert row["link_first"] + row["no_contact"] == round(30 * (1 - row["interception"]))


def test_terminations_study_compares_the_arms_on_a_terminating_env(tmp_path):
    results = run_benchmark(
        "mbddpg_terminations", tmp_path, "--seeds", "0", "--steps", "600", "--eval-freq", "600",
        "--eval-episodes", "1", "--probe", "64", "--serial",
    )  # fmt: skip
    runs = results["runs"]
    assert set(runs) == {"termination model", "no termination model"}
    [with_model], [without] = runs["termination model"], runs["no termination model"]
    [point] = with_model["curve"]
    # InvertedPendulum ends often while the policy is poor: the head has learnt to tell
    assert point["p_terminal"] > 10 * point["p_other"]
    assert math.isnan(without["curve"][0]["p_terminal"])  # no head, no probability
    assert (tmp_path / "runs" / "termination_model" / "seed0.json").exists()


def test_profile_times_mbddpg_against_ddpg(tmp_path):
    results = run_benchmark(
        "mbddpg_profile", tmp_path, "--envs", "Pendulum-v1", "--settle", "5", "--steps", "20",
        "--updates", "10",
    )  # fmt: skip
    row = results["summary"]["Pendulum-v1"]["now"]
    assert row["seconds_per_step"] > 0 and row["step_ratio"] > 0 and row["update_ratio"] > 0


@pytest.mark.parametrize("study", ["coachgan_transfer", "coachgan_reacher", "coachgan_fetch"])
def test_the_studies_refuse_a_teacher_of_no_starts_before_training(study, tmp_path):
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            f"benchmarks.{study}",
            "--out",
            str(tmp_path),
            "--teacher-members",
            "0",
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )
    assert done.returncode == 2 and "--teacher-members must be >= 1, got 0" in done.stderr


@pytest.mark.parametrize("study", ["coachgan_transfer", "coachgan_reacher", "coachgan_fetch"])
@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--teacher-steps", "0"], "--teacher-steps must be >= 1, got 0"),
        (["--student-steps", "-5"], "--student-steps must be >= 1, got -5"),
        (["--expert-from", "EMPTY"], "lacks what the seeds need"),
    ],
)
def test_the_studies_refuse_bad_settings_before_training(study, args, message, tmp_path):
    args = [str(tmp_path / "empty") if a == "EMPTY" else a for a in args]
    command = [sys.executable, "-m", f"benchmarks.{study}", "--out", str(tmp_path)]
    done = subprocess.run([*command, *args], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert done.returncode == 2 and message in done.stderr
    if "--expert-from" in args:
        # Names every file the seed needs from the earlier run
        saved = "expert_ppo.zip" if study == "coachgan_transfer" else "isv_dataset.npz"
        assert f"seed0/{saved}" in done.stderr and "runs/seed0.json" in done.stderr


def test_the_reacher_study_refuses_an_expert_of_another_preset(tmp_path):
    # An earlier run whose expert trained for other steps: its expert is not this run's
    earlier = tmp_path / "earlier"
    (earlier / "seed0").mkdir(parents=True)
    (earlier / "runs").mkdir()
    (earlier / "seed0" / "isv_dataset.npz").write_bytes(b"")  # not read: refused before
    preset = {**asdict(REACHER_PRESETS["default"]), "expert_steps": 1500}
    (earlier / "runs" / "seed0.json").write_text(json.dumps({"kwargs": {"preset": preset}}))
    command = [sys.executable, "-m", "benchmarks.coachgan_reacher", "--out", str(tmp_path / "new")]
    done = subprocess.run(
        [*command, "--expert-from", str(earlier)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )
    assert done.returncode == 2
    steps = REACHER_PRESETS["default"].expert_steps
    assert f"seed0's expert_steps is 1500, this run's {steps}" in done.stderr
    assert not (tmp_path / "new").exists()
