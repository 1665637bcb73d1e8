"""benchmarks.mbddpg_vs_ddpg runs on tiny settings, on this package's 3-link reacher, and
writes the results the issue asks for."""

import json

from helpers import run_benchmark

from benchmarks.mbddpg_setup import ALGORITHMS, ENVS, algorithm_kwargs
from coachgan_sb3.hyperparams import model_kwargs, recipe


def test_mbddpg_vs_ddpg_tiny_run_on_planar_reacher(tmp_path):
    common = {
        "learning_starts": 20,
        "batch_size": 16,
        "buffer_size": 500,
        "policy_kwargs": {"net_arch": [16]},
    }
    mbddpg = {"model_warmup_steps": 5, "policy_kwargs": {"model_net_arch": [16]}}
    results = run_benchmark(
        "mbddpg_vs_ddpg",
        tmp_path,
        "--envs",
        "PlanarReacher-v0-3links",
        "--algos",
        "ModelBasedDDPG",
        "DDPG",
        "--seeds",
        "0",
        "1",
        "--steps",
        "60",
        "--eval-freq",
        "30",
        "--eval-episodes",
        "1",
        "--common-kwargs",
        json.dumps(common),
        "--mbddpg-kwargs",
        json.dumps(mbddpg),
        "--logs",
    )
    assert set(results) == {"PlanarReacher-v0-3links"}
    per_algo = results["PlanarReacher-v0-3links"]
    assert set(per_algo) == {"ModelBasedDDPG", "DDPG"}
    for res in per_algo.values():
        assert set(res) == {"steps_to_threshold", "seconds_per_step"}
        assert len(res["steps_to_threshold"]) == len(res["seconds_per_step"]) == 2
        assert all(s > 0 for s in res["seconds_per_step"])
        # A random 3-link arm's 50-step return is far below the -5 threshold
        assert res["steps_to_threshold"] == [None, None]
    curves = json.loads((tmp_path / "curves.json").read_text())
    # The benchmark's settings, the reachers' changes to them, then the command line's
    settings = curves["mbddpg_kwargs"]["PlanarReacher-v0-3links"]
    assert settings["model_warmup_steps"] == 5 and settings["policy_kwargs"] == {
        "model_net_arch": [16]
    }
    assert settings["gradient_steps"] == 1 and settings["policy_correction"] is True
    for runs in curves["curves"]["PlanarReacher-v0-3links"].values():
        assert [[step for step, _ in curve] for curve in runs] == [[30, 60], [30, 60]]
        assert all(ret < 0 for curve in runs for _, ret in curve)
    assert (tmp_path / "learning_curves.png").stat().st_size > 10_000
    # SB3's logger: each run's records, its evaluations among them
    for algo in ("ModelBasedDDPG", "DDPG"):
        log = tmp_path / "logs" / "PlanarReacher-v0-3links" / algo / "seed1" / "progress.csv"
        header = log.read_text().splitlines()[0].split(",")
        assert "eval/mean_reward" in header and "time/total_timesteps" in header


def test_the_benchmark_settings_are_the_recipes_of_mbddpg_yml():
    for name, config in ENVS.items():
        entry = recipe("mbddpg", config.gym_id)
        settings = {
            algo: algorithm_kwargs(algo, config.common, config.mbddpg) for algo in ALGORITHMS
        }
        # ModelBasedDDPG trains with its recipe as rl-zoo3 does; the others share its matched part
        assert settings["ModelBasedDDPG"] == model_kwargs(entry), name
        for algo in ("DDPG", "TD3"):
            assert settings[algo]["gradient_steps"] == 1
            assert settings[algo]["policy_kwargs"] == {
                "net_arch": entry["policy_kwargs"]["net_arch"]
            }
            for key in ("learning_rate", "batch_size", "learning_starts", "gamma", "tau"):
                assert settings[algo][key] == entry[key], (name, key)
        assert (config.steps, config.action_noise_std) == (entry["n_timesteps"], entry["noise_std"])
        assert config.make_kwargs == entry.get("env_kwargs", {})
