"""The env ids of the package, and how long an episode of each lasts.

An episode length is written once, here, as the registered ``max_episode_steps``; everything
else reads it back with :func:`max_episode_steps`.
"""

from __future__ import annotations

import gymnasium as gym
from gymnasium.envs.registration import EnvSpec, register, registry

#: id -> (entry point, max_episode_steps).
ENVS = {
    "Tennis2D-v0": ("coachgan_envs.tennis.env:Tennis2DEnv", 150),  # 3 s
    # 50 steps like Gymnasium's Reacher-v5.
    "PlanarReacher-v0": ("coachgan_envs.reacher.planar:PlanarReacherEnv", 50),
    "PlanarReacherGoal-v0": ("coachgan_envs.reacher.goal:PlanarReacherGoalEnv", 50),
    # 1000 steps like the Unity ML-Agents Reacher.
    "UnityReacher-v0": ("coachgan_envs.reacher.unity:UnityReacherEnv", 1000),
    # 50 steps of 0.04 s like gymnasium-robotics' FetchReach-v4.
    "ArmReach3D-v0": ("coachgan_envs.reacher.reach3d:ArmReach3DEnv", 50),
}


def register_envs() -> None:
    """Register every id of :data:`ENVS` not registered yet (string entry points: the
    reachers' modules, and MuJoCo, load only when one of them is made)."""
    for env_id, (entry_point, steps) in ENVS.items():
        if env_id not in registry:
            register(id=env_id, entry_point=entry_point, max_episode_steps=steps)


def max_episode_steps(env: str | gym.Env) -> int:
    """The steps of an episode of ``env``: its ``TimeLimit``.

    Args:
        env: a registered id (its registered ``max_episode_steps``), or an env: one made by
            ``gym.make`` gives the limit it was made with (the id's registered one for its
            ``unwrapped`` env, which ``gym.make`` gives no limit); one built directly from its
            class gives the limit of the id registered for that class.

    Raises:
        ValueError: for an env with no registered id, or an id registered without a limit.
    """
    if isinstance(env, str):
        spec = gym.spec(env)
    else:
        spec = env.spec or _spec_of_class(type(env.unwrapped))
        if spec.max_episode_steps is None:
            spec = gym.spec(spec.id)
    if spec.max_episode_steps is None:
        raise ValueError(f"{spec.id} is registered without max_episode_steps")
    return spec.max_episode_steps


def _spec_of_class(cls: type) -> EnvSpec:
    entry_point = f"{cls.__module__}:{cls.__qualname__}"
    for spec in registry.values():
        if spec.entry_point == entry_point:
            return spec
    raise ValueError(f"{cls.__qualname__} is made without gym.make and no id is registered for it")
