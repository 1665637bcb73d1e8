"""benchmarks.mbddpg_vs_ddpg runs on tiny settings, on this package's 3-link reacher, and
writes the results the issue asks for."""

import json
import math

import gymnasium as gym
import numpy as np
import pytest
import torch
from helpers import run_benchmark

from benchmarks import mbddpg_setup
from benchmarks.mbddpg_diagnostics import Diagnostics, action_gradient_cosines
from benchmarks.mbddpg_setup import ALGORITHMS, ENVS, algorithm_kwargs, env_config
from benchmarks.mbddpg_vs_ddpg import RESULT_KEYS, median, one_step_error
from coachgan_sb3.hyperparams import recipe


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
    for algo, res in per_algo.items():
        assert set(res) == set(RESULT_KEYS)
        assert all(len(res[key]) == 2 for key in RESULT_KEYS)
        assert all(s > 0 for s in res["seconds_per_step"])
        # A random 3-link arm's 50-step return is far below the -5 threshold
        assert res["steps_to_threshold"] == res["seconds_to_threshold"] == [None, None]
        errors = res["model_error"]
        if algo == "DDPG":
            assert errors == [None, None]
        else:
            assert all(math.isfinite(e) and e > 0 for e in errors)
    curves = json.loads((tmp_path / "curves.json").read_text())
    assert curves["mbddpg_kwargs"] == mbddpg and curves["common_kwargs"] == common
    for runs in curves["curves"]["PlanarReacher-v0-3links"].values():
        assert [[step for step, _ in curve] for curve in runs] == [[30, 60], [30, 60]]
        assert all(ret < 0 for curve in runs for _, ret in curve)
    assert (tmp_path / "learning_curves.png").stat().st_size > 10_000
    # SB3's logger: each run's records, its evaluations among them
    for algo in ("ModelBasedDDPG", "DDPG"):
        log = tmp_path / "logs" / "PlanarReacher-v0-3links" / algo / "seed1" / "progress.csv"
        header = log.read_text().splitlines()[0].split(",")
        assert "eval/mean_reward" in header and "time/total_timesteps" in header


def test_the_benchmark_settings_are_the_recipes_shared_part_and_the_defaults():
    for name, config in ENVS.items():
        entry = recipe("mbddpg", config.gym_id)
        settings = {algo: algorithm_kwargs(algo, config.common) for algo in ALGORITHMS}
        # DDPG and ModelBasedDDPG: the recipe's shared settings, nothing of ModelBasedDDPG's own
        assert settings["ModelBasedDDPG"] == settings["DDPG"], name
        assert settings["DDPG"]["gradient_steps"] == 1
        assert settings["DDPG"]["policy_kwargs"] == {"net_arch": entry["policy_kwargs"]["net_arch"]}
        for key in ("learning_rate", "batch_size", "learning_starts", "gamma", "tau"):
            assert settings["DDPG"][key] == entry[key], (name, key)
        # TD3 and SAC: SB3's defaults
        assert settings["TD3"] == settings["SAC"] == {}
        assert (config.steps, config.action_noise_std) == (entry["n_timesteps"], entry["noise_std"])
        assert config.make_kwargs == entry.get("env_kwargs", {})
    # The command line's overrides reach every algorithm, --mbddpg-kwargs ModelBasedDDPG alone
    common = ENVS["Pendulum-v1"].common
    kwargs = algorithm_kwargs(
        "ModelBasedDDPG", common, {"gamma": 0.9}, {"policy_kwargs": {"model_net_arch": [8]}}
    )
    assert kwargs["gamma"] == 0.9
    assert kwargs["policy_kwargs"] == {"net_arch": [400, 300], "model_net_arch": [8]}
    assert algorithm_kwargs("SAC", common, {"gamma": 0.9}, {"adversarial_weight": 0}) == {
        "gamma": 0.9
    }


def test_a_recipe_with_settings_of_modelbasedddpgs_own_is_refused(monkeypatch):
    entry = {**recipe("mbddpg", "Pendulum-v1"), "gradient_steps": 2}
    entry["policy_kwargs"] = {**entry["policy_kwargs"], "model_net_arch": [64]}
    monkeypatch.setattr(mbddpg_setup, "recipe", lambda algo, env_id: entry)
    with pytest.raises(ValueError, match=r"sets \['gradient_steps', 'model_net_arch'\]"):
        env_config("Pendulum-v1", threshold=-200.0)


def test_the_median_counts_a_seed_that_never_reached_as_the_slowest():
    assert median([3000, None, 1000]) == 3000
    assert median([None, None, 1000]) is None
    assert median([1000, None]) is None
    assert median([1000, 2000]) == 1500


def test_one_step_error_is_small_for_a_trained_model_and_about_one_for_the_mean():
    torch.manual_seed(0)
    model = mbddpg_setup.make_model(
        "Pendulum-v1",
        "ModelBasedDDPG",
        0,
        {"learning_starts": 300, "policy_kwargs": {"net_arch": [32]}},
        {"model_warmup_steps": 300, "policy_kwargs": {"model_net_arch": [64, 64]}},
    )
    model.learn(301)  # the warm-up's 300 model updates, then one more step of each
    trained = one_step_error(model, "Pendulum-v1", 1, 300)
    # G predicting no change from the mean one (its last layer zeroed)
    last = model.dynamics.net[-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.zero_()
    mean_change = one_step_error(model, "Pendulum-v1", 1, 300)
    assert trained < 0.2 < 0.5 < mean_change < 2.0


class FlippedActionEffect(torch.nn.Module):
    """G with the same prediction and the opposite derivative: 2 G(x0) - G(x), x0 = x fixed."""

    def __init__(self, net: torch.nn.Module) -> None:
        super().__init__()
        self.net = net

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return 2 * self.net(x.detach()) - self.net(x)


def test_the_action_gradient_check_follows_the_models_action_derivative():
    """mbddpg_diagnostics' cosine between the actor's gradient through G and through the
    simulator: flipping G's action derivative flips it, an action-blind G gives 0."""
    env_id = "InvertedPendulum-v5"
    model = mbddpg_setup.make_model(
        env_id,
        "ModelBasedDDPG",
        0,
        {"learning_starts": 200, "policy_kwargs": {"net_arch": [32]}},
        {"model_warmup_steps": 200, "policy_kwargs": {"model_net_arch": [32, 32]}},
    )
    model.learn(201)
    env = gym.make(env_id)
    env.reset(seed=0)
    states, rng = [], np.random.default_rng(0)
    for _ in range(20):
        data = env.unwrapped.data
        obs = env.unwrapped._get_obs()
        states.append((obs, data.qpos.copy(), data.qvel.copy()))
        _, _, terminated, _, _ = env.step(rng.uniform(-0.5, 0.5, 1))
        if terminated:
            env.reset(seed=1)
    cosines = action_gradient_cosines(model, env, states, 0.01)
    assert cosines.shape == (20,) and np.all(np.abs(cosines) <= 1 + 1e-6)
    assert np.abs(cosines).min() > 0.99  # one action dimension: each is +1 or -1
    net = model.dynamics.net
    model.dynamics.net = FlippedActionEffect(net)
    np.testing.assert_allclose(action_gradient_cosines(model, env, states, 0.01), -cosines)
    model.dynamics.net = net
    with torch.no_grad():
        net[0].weight[:, -1:] = 0.0  # the action's column: G no longer reads it
    assert np.all(action_gradient_cosines(model, env, states, 0.01) == 0)
    # Pendulum-v1 has no simulator state to restore: the check is off there
    assert Diagnostics(gym.make("Pendulum-v1"), 100, 1, 0, gradient_states=50).gradient_states == 0
    assert Diagnostics(env, 100, 1, 0, gradient_states=50).gradient_states == 50
