"""Argument checks shared by the algorithms, beyond those of :mod:`coachgan_envs.checks`."""

from __future__ import annotations

from typing import Any

from stable_baselines3.common.base_class import BaseAlgorithm

from coachgan_envs.checks import check_int, check_number


def check_base_arguments(
    learning_rate: Any, stats_window_size: Any, verbose: Any, seed: Any
) -> None:
    """Refuse the arguments SB3's ``BaseAlgorithm`` takes unchecked: a learning rate that is not
    finite and > 0 (a schedule: its value at the start, progress 1), a stats window < 1, a
    negative verbosity and a seed outside numpy's ``[0, 2**32 - 1]``."""
    if callable(learning_rate):
        check_number("learning_rate(1.0)", learning_rate(1.0), low=0.0, strict=True)
    else:
        check_number("learning_rate", learning_rate, low=0.0, strict=True)
    check_int("stats_window_size", stats_window_size)
    check_int("verbose", verbose, minimum=0)
    if seed is not None:
        check_int("seed", seed, minimum=0, maximum=2**32 - 1)


def check_env_to_learn(model: BaseAlgorithm) -> None:
    """Refuse to learn without an env (a model loaded without one), saying how to give one."""
    if model.env is None:
        name = type(model).__name__
        raise ValueError(
            f"this {name} has no env to learn from (it was loaded without one): pass env= to "
            f"{name}.load, or call set_env(env) first"
        )
