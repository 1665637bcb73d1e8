"""The rl-zoo3 entry point and the recipe files it shares with the library and benchmarks."""

import importlib.util
import inspect
import subprocess
import sys

import numpy as np
import pytest
import yaml

from coachgan_sb3 import ModelBasedDDPG
from coachgan_sb3.coachgan.tennis.expert import PPO_KWARGS, TennisValidation, train_expert
from coachgan_sb3.hyperparams import HYPERPARAMS_DIR, LinearSchedule, model_kwargs, recipe
from coachgan_sb3.zoo import zoo_arguments

# The test extra installs rl-zoo3. Not imported here: importing it patches Gymnasium's TimeLimit
# (a "TimeLimit.truncated" info key) for the whole test session; the zoo runs in subprocesses.
if importlib.util.find_spec("rl_zoo3") is None:
    pytest.skip("rl-zoo3 is not installed", allow_module_level=True)


def zoo(tmp_path, *args: str) -> None:
    """``python -m coachgan_sb3.zoo *args`` with its logs in ``tmp_path``, torch on 1 thread."""
    subprocess.run(
        [sys.executable, "-m", "coachgan_sb3.zoo", *args, "-f", str(tmp_path), "--num-threads=1"],
        check=True,
        capture_output=True,
        cwd=tmp_path,
    )


def test_zoo_trains_mbddpg_from_the_shipped_recipe_and_enjoy_plays_it(tmp_path):
    # A few hundred steps, smaller networks: the recipe's other settings as shipped
    small = "policy_kwargs:dict(net_arch=[16],model_net_arch=[16])"
    zoo(tmp_path, "train", "--algo", "mbddpg", "--env", "Pendulum-v1", "-n", "300", "--seed", "0",
        "--eval-freq", "-1", "-params", "learning_starts:100", small)  # fmt: skip
    run = tmp_path / "mbddpg" / "Pendulum-v1_1"
    model = ModelBasedDDPG.load(run / "Pendulum-v1.zip")
    shipped = recipe("mbddpg", "Pendulum-v1")
    assert model.num_timesteps == 300 and model.learning_starts == 100
    assert (model.gamma, model.batch_size) == (shipped["gamma"], shipped["batch_size"])
    # ModelBasedDDPG's own settings: its constructor's defaults, the recipe sets none of them
    defaults = inspect.signature(ModelBasedDDPG).parameters
    for name in ("gradient_steps", "model_train_freq", "policy_correction", "adversarial_weight"):
        assert name not in shipped and getattr(model, name) == defaults[name].default
    config = yaml.unsafe_load((run / "Pendulum-v1" / "config.yml").read_text())
    assert dict(config)["noise_std"] == shipped["noise_std"]
    zoo(tmp_path, "enjoy", "--algo", "mbddpg", "--env", "Pendulum-v1", "-n", "50", "--no-render")


def test_zoo_evaluates_on_the_env_of_the_recipes_env_kwargs(tmp_path):
    # PlanarReacher-v0's recipe has n_links=3; rl-zoo3 alone evaluates on the 2-link default
    zoo(tmp_path, "train", "--algo", "mbddpg", "--env", "PlanarReacher-v0", "-n", "200",
        "--eval-freq", "100", "--eval-episodes", "1", "-params", "learning_starts:50",
        "policy_kwargs:dict(net_arch=[16],model_net_arch=[16])")  # fmt: skip
    evaluations = np.load(tmp_path / "mbddpg" / "PlanarReacher-v0_1" / "evaluations.npz")
    assert list(evaluations["timesteps"]) == [100, 200]


def test_zoo_arguments_add_the_packages_envs_and_recipe_where_there_is_one():
    conf = str(HYPERPARAMS_DIR / "ppo.yml")
    args = zoo_arguments("train", ["--algo", "ppo", "--env", "Tennis2D-v0"])
    assert args[-4:] == ["--gym-packages", "coachgan_envs", "--conf-file", conf]
    assert "--conf-file" not in zoo_arguments("train", ["--algo", "ppo", "--env", "CartPole-v1"])
    assert "--conf-file" not in zoo_arguments("enjoy", ["--algo", "ppo", "--env", "Tennis2D-v0"])
    mine = ["--algo", "ppo", "--env=Tennis2D-v0", "--conf-file", "my.yml", "--gym-packages", "x"]
    assert zoo_arguments("train", mine) == mine


def test_a_recipe_is_read_as_rl_zoo3_reads_it():
    entry = recipe("ppo", "Tennis2D-v0")
    kwargs = model_kwargs(entry)
    assert isinstance(kwargs["learning_rate"], LinearSchedule)
    assert kwargs["learning_rate"](0.5) == 0.5 * 3e-4
    assert not {"n_timesteps", "n_envs", "normalize", "env_kwargs", "callback"} & set(kwargs)
    assert PPO_KWARGS["n_steps"] == entry["n_steps"]
    # The reachers share one entry (a yaml anchor); the 3-link one adds its env argument
    assert recipe("mbddpg", "PlanarReacher-v0") == {
        **recipe("mbddpg", "Reacher-v5"),
        "env_kwargs": {"n_links": 3},
    }
    with pytest.raises(ValueError, match="not for 'Hopper-v9'"):
        recipe("mbddpg", "Hopper-v9")
    with pytest.raises(ValueError, match=r"algo must be one of \['mbddpg', 'ppo'\]"):
        recipe("sac", "Pendulum-v1")
    with pytest.raises(ValueError, match="only 'lin_<value>' schedules"):
        model_kwargs({"learning_rate": "exp_1e-3"})


def test_tennis_validation_plays_the_training_envs_arm():
    arm = {"n_joints": 3, "link_lengths": [0.5, 0.4, 0.3]}
    model = train_expert(64, n_envs=2, seed=0, validation_launches=4, eval_freq=64,
                         env_kwargs={"link_lengths": arm["link_lengths"]}, n_joints=3,
                         n_steps=32, batch_size=32)  # fmt: skip
    validation = TennisValidation(4, 64, None)
    validation.init_callback(model)
    assert validation.env.arm.n_joints == 3
    assert list(validation.env.arm.link_lengths) == arm["link_lengths"]
    with pytest.raises(ValueError, match="validation_launches"):
        TennisValidation(0)
