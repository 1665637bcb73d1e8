"""benchmarks.mbddpg_demonstrations: ModelBasedDDPG's part end to end on tiny settings (the
expert, its demonstrations, the reference returns, the normalised curves and the reuse of
what a rerun finds), the conversion of the demonstrations for the GAIL worker, its Reacher-v5
made from Reacher-v4, and, where the side venv is built, GAIL itself (slow)."""

import json
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from helpers import ROOT, run_benchmark

from benchmarks import mbddpg_demonstrations as study
from benchmarks.gail_worker import ReacherV5FromV4, episodes
from benchmarks.imitation_venv import DEFAULT_PATH as IMITATION_VENV

ENV = "Reacher-v5"  # 50-step episodes: the tiny run's quickest env
TINY = (
    *("--envs", ENV, "--methods", "ModelBasedDDPG", "--seeds", "0", "1", "--serial"),
    # TD3 learns from step 101: an untrained actor, whose small torques beat random ones
    *("--expert-steps", "100", "--demo-episodes", "3", "--random-episodes", "4"),
    *("--steps", "60", "--eval-freq", "30", "--eval-episodes", "1"),
    "--common-kwargs",
    json.dumps(
        {
            "learning_starts": 20,
            "batch_size": 16,
            "buffer_size": 500,
            "policy_kwargs": {"net_arch": [16]},
        }
    ),
    "--mbddpg-kwargs",
    json.dumps({"model_warmup_steps": 5, "policy_kwargs": {"model_net_arch": [16]}}),
)


class ZeroPolicy:
    """An "expert" that applies no torque."""

    def predict(self, obs, deterministic=True):
        return np.zeros(2, dtype=np.float32), None


def test_tiny_run_records_the_expert_and_normalises_against_its_returns(tmp_path):
    results = run_benchmark("mbddpg_demonstrations", tmp_path, *TINY)
    per_env = results["envs"][ENV]

    # The demonstrations file: 3 whole episodes of 50 transitions
    with np.load(tmp_path / "demonstrations" / f"{ENV}.npz") as data:
        demos = {key: data[key] for key in data.files}
    assert demos["observations"].shape == demos["next_observations"].shape == (150, 10)
    assert demos["actions"].shape == (150, 2)
    assert np.flatnonzero(demos["episode_starts"]).tolist() == [0, 50, 100]
    assert np.flatnonzero(demos["dones"]).tolist() == [49, 99, 149]
    assert not demos["terminated"].any()  # Reacher only ends by its time limit
    np.testing.assert_allclose(
        demos["rewards"].reshape(3, 50).sum(axis=1), demos["episode_returns"]
    )
    # R_expert is the mean of those episodes, R_random that of the seeded random episodes
    assert per_env["R_expert"] == pytest.approx(demos["episode_returns"].mean())
    random = study.random_returns(ENV, 4, study.RANDOM_SEED)
    assert per_env["random_returns"] == pytest.approx(random)
    assert per_env["R_random"] == pytest.approx(np.mean(random))
    r_random, r_expert = per_env["R_random"], per_env["R_expert"]
    assert r_expert > r_random
    assert per_env["goal_return"] == pytest.approx(r_random + 0.9 * (r_expert - r_random))
    assert per_env["zero_action_normalised"] == pytest.approx(
        (per_env["zero_action_return"] - r_random) / (r_expert - r_random)
    )

    runs = per_env["methods"]["ModelBasedDDPG"]["per_seed"]
    assert [run["seed"] for run in runs] == [0, 1]
    for run in runs:
        assert [step for step, _ in run["returns"]] == [30, 60]
        for (step, value), (same_step, ret) in zip(run["curve"], run["returns"], strict=True):
            assert step == same_step
            assert value == pytest.approx((ret - r_random) / (r_expert - r_random))
        reached = [step for step, value in run["curve"] if value >= study.GOAL]
        assert run["steps_to_goal"] == (reached[0] if reached else None)
        assert run["seconds_per_step"] > 0
        assert len(run["seconds"]) == 2 and 0 < run["seconds"][0] < run["seconds"][1]
    assert (tmp_path / "normalised_return.png").stat().st_size > 10_000
    assert results["settings"]["expert_steps"] == {ENV: 100}

    # A rerun reuses the expert, its demonstrations and the finished runs
    expert = tmp_path / "experts" / f"{ENV}.zip"
    demo_file = tmp_path / "demonstrations" / f"{ENV}.npz"
    stamps = {path: path.stat().st_mtime_ns for path in (expert, demo_file)}
    again = run_benchmark("mbddpg_demonstrations", tmp_path, *TINY)
    assert {path: path.stat().st_mtime_ns for path in stamps} == stamps
    assert per_env["expert"]["trained_now"] and not again["envs"][ENV]["expert"]["trained_now"]
    assert again["envs"][ENV]["methods"] == per_env["methods"]
    assert again["envs"][ENV]["R_random"] == r_random
    # An expert of other settings is refused, not mixed in
    with pytest.raises(ValueError, match="was trained with"):
        study.prepare_expert(ENV, tmp_path, 101, 0, 3, 4)


def test_the_demonstrations_become_the_gail_workers_trajectories():
    arrays = study.record_demonstrations(ZeroPolicy(), ENV, 2, seed=5)
    trajectories = episodes(arrays)
    assert len(trajectories) == 2
    for i, trajectory in enumerate(trajectories):
        rows = slice(50 * i, 50 * (i + 1))
        # T observations and the last next observation; T actions
        np.testing.assert_array_equal(trajectory["obs"][:-1], arrays["observations"][rows])
        np.testing.assert_array_equal(trajectory["obs"][-1], arrays["next_observations"][rows][-1])
        np.testing.assert_array_equal(trajectory["acts"], arrays["actions"][rows])
        assert trajectory["terminal"]
    np.testing.assert_array_equal(arrays["episode_seeds"], [5, 6])

    broken = {**arrays, "next_observations": arrays["next_observations"].copy()}
    broken["next_observations"][10] += 1.0
    with pytest.raises(ValueError, match="episode 0: next_observations do not chain"):
        episodes(broken)
    unfinished = {**arrays, "dones": np.zeros_like(arrays["dones"])}
    with pytest.raises(ValueError, match="episode 0 .* never ends"):
        episodes(unfinished)
    with pytest.raises(ValueError, match=r"missing \['episode_starts'\]"):
        episodes({k: v for k, v in arrays.items() if k != "episode_starts"})


@pytest.mark.filterwarnings("ignore:.*Reacher-v4 is out of date")
def test_reacher_v4_wrapped_for_the_gail_worker_is_reacher_v5_step_for_step():
    v5, wrapped = gym.make("Reacher-v5"), ReacherV5FromV4(gym.make("Reacher-v4"))
    assert wrapped.observation_space.shape == v5.observation_space.shape
    rng = np.random.default_rng(0)
    for seed in (3, 4):
        obs_v5, _ = v5.reset(seed=seed)
        obs_wrapped, _ = wrapped.reset(seed=seed)
        np.testing.assert_array_equal(obs_wrapped, obs_v5)
        for _ in range(50):
            action = rng.uniform(-1, 1, 2).astype(np.float32)
            obs_v5, reward_v5, *ends_v5, _ = v5.step(action)
            obs_wrapped, reward_wrapped, *ends_wrapped, _ = wrapped.step(action)
            np.testing.assert_array_equal(obs_wrapped, obs_v5)
            assert reward_wrapped == pytest.approx(reward_v5, abs=1e-12)
            assert ends_wrapped == ends_v5


def test_normalisation_steps_to_goal_and_the_options():
    assert study.normalised(-50.0, r_random=-100.0, r_expert=0.0) == 0.5
    result = study.goal_result([[10, -60.0], [20, -5.0], [30, -9.0]], [1.0, 2.0, 3.0], -100.0, 0.0)
    assert [value for _, value in result["curve"]] == pytest.approx([0.4, 0.95, 0.91])
    assert (result["steps_to_goal"], result["seconds_to_goal"]) == (20, 2.0)
    assert study.goal_result([[10, -60.0]], [1.0], -100.0, 0.0)["steps_to_goal"] is None

    merged = study.gail_settings("Pendulum-v1", {"ppo": {"n_steps": 64}, "n_envs": 2})
    assert merged["ppo"]["n_steps"] == 64 and merged["ppo"]["gamma"] == 0.9
    assert merged["n_envs"] == 2 and study.GAIL_SETTINGS["Pendulum-v1"]["n_envs"] == 4
    with pytest.raises(ValueError, match=r"may set \['gail', 'n_envs', 'ppo'\].*\['sac'\]"):
        study.gail_settings("Pendulum-v1", {"sac": {}})


@pytest.mark.parametrize(
    "args, message",
    [
        (
            ["--methods", "GAIL", "--imitation-venv", "/nonexistent"],
            "python -m benchmarks.imitation_venv",
        ),
        (["--mbddpg-kwargs", '{"demo_reward": "add"}'], "must not set"),
        (["--steps", "0"], "must be an integer >= 1"),
    ],
)
def test_bad_options_are_refused_before_any_expert_trains(
    tmp_path, monkeypatch, capsys, args, message
):
    argv = ["mbddpg_demonstrations", "--out", str(tmp_path), *args]
    monkeypatch.setattr(sys, "argv", argv)
    with pytest.raises(SystemExit):
        study.main()
    assert message in capsys.readouterr().err
    assert not (tmp_path / "experts").exists()


needs_imitation_venv = pytest.mark.skipif(
    not (IMITATION_VENV / "bin" / "python").exists(),
    reason="the side venv is not built (python -m benchmarks.imitation_venv)",
)


@pytest.mark.slow
@needs_imitation_venv
def test_gail_worker_trains_on_the_demonstrations_in_the_side_venv(tmp_path):
    demo_file = tmp_path / "demos.npz"
    study.save_npz(demo_file, study.record_demonstrations(ZeroPolicy(), ENV, 2, seed=0))
    settings = study.gail_settings(
        ENV, {"ppo": {"n_steps": 64, "batch_size": 32}, "gail": {"demo_batch_size": 32}}
    )
    result = study.gail_run(
        ENV,
        0,
        256,
        128,
        1,
        False,
        settings,
        -40.0,
        -10.0,
        str(demo_file),
        str(IMITATION_VENV / "bin" / "python"),
    )
    assert [step for step, _ in result["curve"]] == [128, 256]
    for (_, value), (_, ret) in zip(result["curve"], result["returns"], strict=True):
        assert value == pytest.approx((ret + 40.0) / 30.0)
    assert result["versions"]["imitation"] == "1.0.1"
    assert result["gym_id"].startswith("Reacher-v4")
    assert result["steps_per_round"] == 64


@pytest.mark.slow
@needs_imitation_venv
def test_the_side_venvs_reacher_v5_is_this_venvs():
    """gymnasium 0.29's Reacher-v4, wrapped, against gymnasium 1.x's Reacher-v5."""
    actions = np.random.default_rng(1).uniform(-1, 1, (50, 2)).round(3)
    script = (
        "import json, sys; import numpy as np; sys.path.insert(0, 'benchmarks'); "
        "from gail_worker import make_env; env = make_env('Reacher-v5'); "
        "obs, _ = env.reset(seed=7); rows = [obs.tolist()]; rewards = []; "
        f"actions = np.array({actions.tolist()}, dtype=np.float32)\n"
        "for a in actions:\n"
        "    obs, r, *_ = env.step(a); rows.append(obs.tolist()); rewards.append(r)\n"
        "print(json.dumps([rows, rewards]))"
    )
    done = subprocess.run(
        [str(IMITATION_VENV / "bin" / "python"), "-c", script],
        capture_output=True,
        text=True,
        check=True,
        cwd=ROOT,
    )
    rows, rewards = json.loads(done.stdout.splitlines()[-1])
    env = gym.make("Reacher-v5")
    obs, _ = env.reset(seed=7)
    here, here_rewards = [obs], []
    for action in actions.astype(np.float32):
        obs, reward, *_ = env.step(action)
        here.append(obs)
        here_rewards.append(reward)
    np.testing.assert_allclose(rows, here, atol=1e-12)
    np.testing.assert_allclose(rewards, here_rewards, atol=1e-12)
