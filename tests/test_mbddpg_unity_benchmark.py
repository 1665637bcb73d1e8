"""benchmarks.mbddpg_unity_reacher runs end to end on tiny settings and writes what it
promises; its callback stops at solved, max episodes and max minutes (slow)."""

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from helpers import run_benchmark

# Tiny networks, buffer and warm-up, and 50-step episodes: seconds, not hours
TINY = [
    "--arms",
    "2",
    "--episode-steps",
    "50",
    "--common-kwargs",
    json.dumps(
        {
            "learning_starts": 20,
            "batch_size": 32,
            "buffer_size": 1000,
            "policy_kwargs": {"net_arch": [32, 32]},
        }
    ),
    "--mbddpg-kwargs",
    json.dumps({"model_warmup_steps": 5, "policy_kwargs": {"model_net_arch": [32]}}),
]
KEYS = {
    "arms",
    "episodes_run",
    "solved_episode",
    "episode_scores",
    "moving_average",
    "episode_seconds",
    "seconds",
    "seconds_per_episode",
    "steps_run",
    "seconds_per_step",
    "stopped_by",
}


def run_script(out: Path, *args: str) -> dict:
    return run_benchmark("mbddpg_unity_reacher", out, *TINY, *args)


@pytest.mark.slow
def test_mbddpg_unity_reacher_smoke(tmp_path):
    results = run_script(tmp_path, "--max-episodes", "2", "--algos", "ModelBasedDDPG", "DDPG")
    assert results["paper"] == {"episodes_to_solve_20_arms": 184, "episodes_to_solve_1_arm": 548}
    assert "--max-episodes" in results["command"]
    for algo in ("ModelBasedDDPG", "DDPG"):
        res = results[algo]
        assert set(res) == KEYS
        assert res["arms"] == 2 and res["episodes_run"] == 2 and res["steps_run"] == 100
        assert res["stopped_by"] == "max_episodes" and res["solved_episode"] is None
        assert len(res["episode_scores"]) == len(res["moving_average"]) == 2
        assert len(res["episode_seconds"]) == 2
        assert all(0.0 <= s <= 5.0 for s in res["episode_scores"])  # at most 0.1 x 50 steps
        assert res["moving_average"][1] == pytest.approx(np.mean(res["episode_scores"]))
        assert res["seconds_per_episode"] == pytest.approx(res["seconds"] / 2)
        assert res["seconds_per_step"] > 0
    # The shared settings for 20 arms, under the command line's; ModelBasedDDPG's own are its
    # defaults but for the command line's
    settings = results["settings"]["algorithms"]
    for algo in ("ModelBasedDDPG", "DDPG"):
        assert settings[algo]["gradient_steps"] == 1 and settings[algo]["gamma"] == 0.99
        assert settings[algo]["learning_starts"] == 20
    assert settings["ModelBasedDDPG"]["model_warmup_steps"] == 5
    assert "policy_correction" not in settings["ModelBasedDDPG"]
    assert (tmp_path / "scores.png").stat().st_size > 10_000

    timed = run_script(tmp_path / "timed", "--max-minutes", "0", "--algos", "ModelBasedDDPG")
    res = timed["ModelBasedDDPG"]
    assert res["stopped_by"] == "max_minutes"
    assert res["episodes_run"] == 0 and res["seconds_per_episode"] is None


@pytest.mark.slow
def test_unity_score_callback_stops_when_solved():
    from benchmarks.mbddpg_unity_reacher import UnityScoreCallback

    callback = UnityScoreCallback(arms=2, max_episodes=1000, max_seconds=3600.0, label="test")
    callback.model = SimpleNamespace(learning_starts=0)
    callback._on_training_start()
    done = np.array([True, True])
    keep_going = []
    for episode in range(1, 151):
        callback.num_timesteps = 2 * episode
        # 20 per episode for 50 episodes, then 40: episodes 1-100 average exactly 30, so the
        # run is solved at episode 100, the first with a full window
        score = 20.0 if episode <= 50 else 40.0
        callback.locals = {"rewards": np.array([score, score]), "dones": done}
        keep_going.append(callback._on_step())
        if not keep_going[-1]:
            break
    assert callback.stopped_by == "solved"
    assert callback.tracker.solved_episode == 100 == len(keep_going)
    assert all(keep_going[:-1])
    assert callback.moving_average[-1] == pytest.approx(30.0)
    assert len(callback.episode_seconds) == 100
