"""This package's training recipes, in rl-baselines3-zoo's yaml format: one file per algorithm
(``ppo.yml``: the CoachGAN tennis expert; ``mbddpg.yml``: ModelBasedDDPG on the benchmark envs),
one entry per env id. The library and the benchmarks read them here, and ``python -m
coachgan_sb3.zoo`` gives them to rl-zoo3, so each recipe is written in one place.
"""

from __future__ import annotations

import copy
import functools
from pathlib import Path
from typing import Any

import yaml

HYPERPARAMS_DIR = Path(__file__).resolve().parent

#: Keys of an entry that rl-zoo3 itself uses, the rest going to the model's constructor.
ZOO_KEYS = frozenset(
    {
        "n_timesteps",
        "n_envs",
        "policy",
        "normalize",
        "env_kwargs",
        "noise_type",
        "noise_std",
        "callback",
        "env_wrapper",
        "vec_env_wrapper",
        "frame_stack",
        "monitor_kwargs",
    }
)
#: Keys whose ``"lin_<value>"`` strings are linear schedules, as rl-zoo3 reads them.
SCHEDULE_KEYS = ("learning_rate", "clip_range", "clip_range_vf")


class LinearSchedule:
    """rl-zoo3's ``"lin_<value>"``: ``value`` decaying linearly to 0 over the training."""

    def __init__(self, initial_value: float) -> None:
        self.initial_value = float(initial_value)

    def __call__(self, progress_remaining: float) -> float:
        return progress_remaining * self.initial_value

    def __repr__(self) -> str:
        return f"LinearSchedule({self.initial_value})"


@functools.cache
def _file(algo: str) -> dict[str, Any]:
    path = HYPERPARAMS_DIR / f"{algo}.yml"
    if not path.exists():
        known = sorted(p.stem for p in HYPERPARAMS_DIR.glob("*.yml"))
        raise ValueError(f"algo must be one of {known} (files in {HYPERPARAMS_DIR}), got {algo!r}")
    return yaml.safe_load(path.read_text())


def has_recipe(algo: str, env_id: str) -> bool:
    """Whether ``algo.yml`` exists and has an entry for ``env_id``."""
    return (HYPERPARAMS_DIR / f"{algo}.yml").exists() and env_id in _file(algo)


def recipe(algo: str, env_id: str) -> dict[str, Any]:
    """The entry for ``env_id`` in ``algo.yml``, as rl-zoo3 reads it (a copy).

    Raises:
        ValueError: No such file, or no entry for ``env_id`` in it.
    """
    entries = _file(algo)
    if env_id not in entries:
        raise ValueError(f"{algo}.yml has recipes for {sorted(entries)}, not for {env_id!r}")
    return copy.deepcopy(entries[env_id])


def model_kwargs(entry: dict[str, Any]) -> dict[str, Any]:
    """The constructor arguments of a recipe ``entry``: every key but rl-zoo3's own
    (:data:`ZOO_KEYS`), ``"lin_<value>"`` schedules as :class:`LinearSchedule`."""
    kwargs = {k: copy.deepcopy(v) for k, v in entry.items() if k not in ZOO_KEYS}
    for key in SCHEDULE_KEYS:
        value = kwargs.get(key)
        if isinstance(value, str):
            kind, _, initial = value.partition("_")
            if kind != "lin":
                raise ValueError(f"{key}: only 'lin_<value>' schedules are known, got {value!r}")
            kwargs[key] = LinearSchedule(float(initial))
    return kwargs
