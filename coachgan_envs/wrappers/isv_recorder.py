"""ISV recorders: turn the finished episodes of an env into the rows of an ISV dataset.

:class:`ISVRecorder` records Tennis2D episodes (:class:`~coachgan_envs.datasets.ISVDataset`),
:class:`GoalISVRecorder` planar reacher episodes (:class:`~coachgan_envs.datasets.GoalISVDataset`).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from pathlib import Path
from typing import Any, ClassVar, Generic, SupportsFloat, TypeVar

import gymnasium as gym
import numpy as np

from coachgan_envs.datasets import GoalISVDataset, ISVDataset
from coachgan_envs.tennis.env import Tennis2DEnv

_NAN2 = np.full(2, np.nan)
DatasetT = TypeVar("DatasetT", ISVDataset, GoalISVDataset)


class _EpisodeRecorder(gym.Wrapper, Generic[DatasetT]):
    """Record one dataset row from the ``info`` of the last step of every finished episode.

    A subclass names its dataset class, the env class it records and how a last ``info``
    becomes a row (:meth:`row`); the env's description (:meth:`describe`) becomes the
    dataset metadata. An episode cut short by a ``reset`` before it ended is not recorded.
    Both are class methods, so that a dataset is built the same way from infos recorded
    elsewhere (``ISVDataset.from_minari``).
    """

    dataset_class: ClassVar[type]
    #: Name of the env in error messages; :meth:`_check_env` decides what is accepted.
    env_name: ClassVar[str]

    def __init__(self, env: gym.Env) -> None:
        if not self._check_env(env.unwrapped):
            raise TypeError(
                f"{type(self).__name__} needs a {self.env_name} env, "
                f"got {type(env.unwrapped).__name__}"
            )
        super().__init__(env)
        self._rows: list[dict[str, Any]] = []
        self._metadata = self.describe(env)

    @staticmethod
    def _check_env(env: gym.Env) -> bool:
        raise NotImplementedError

    @classmethod
    def row(cls, info: dict[str, Any], n_joints: int) -> dict[str, Any]:
        """The dataset row of an episode whose last step's ``info`` is ``info``, for an arm of
        ``n_joints`` joints (an entry the env left out, or a NaN placeholder of
        :class:`~coachgan_envs.wrappers.FixedInfoKeys`, becomes NaN)."""
        raise NotImplementedError

    @classmethod
    def describe(cls, env: gym.Env) -> dict[str, Any]:
        """The dataset metadata of ``env``'s episodes: its arm, control, env id and
        JSON-able env arguments (``render_mode`` left out)."""
        spec = env.spec
        kwargs = dict(spec.kwargs) if spec is not None else {}
        kwargs.pop("render_mode", None)
        try:
            json.dumps(kwargs, allow_nan=False)
        except (TypeError, ValueError):
            kwargs = {k: repr(v) for k, v in kwargs.items()}
        return {
            "arm": env.unwrapped.arm.to_dict(),
            "control": env.unwrapped.control,
            "env_id": spec.id if spec is not None else None,
            "env_kwargs": kwargs,
        }

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        if terminated or truncated:
            self._rows.append(self.row(info, self.env.unwrapped.arm.n_joints))
        return obs, reward, terminated, truncated, info

    @property
    def n_episodes(self) -> int:
        """Number of finished episodes recorded so far."""
        return len(self._rows)

    def dataset(self, start: int = 0) -> DatasetT:
        """The recorded episodes from number ``start`` on, as a dataset."""
        if not 0 <= start <= len(self._rows):
            raise ValueError(f"start must be in [0, {len(self._rows)}], got {start}")
        return self.dataset_class.from_rows(
            self._rows[start:], metadata=self._metadata, n_joints=self.env.unwrapped.arm.n_joints
        )

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write every recorded episode to ``path`` (atomically, see the dataset's ``save``)."""
        return self.dataset().save(path)

    def clear(self) -> None:
        """Forget the recorded episodes."""
        self._rows.clear()


class ISVRecorder(_EpisodeRecorder[ISVDataset]):
    """Record the intermediate state variables (ISV) of every finished Tennis2D episode.

    Each episode that ends (terminated or truncated) becomes one row of an
    :class:`~coachgan_envs.datasets.ISVDataset`: the launch condition and target, the bat
    position, joint angles and env step at the first bat contact, the ball velocity just after
    it, the wall impact height, and the ``intercepted`` and ``success`` flags; the arm
    description, the court and the env's id and arguments go into the dataset metadata. An
    episode cut short by a ``reset`` before it ended is not recorded.

    Args:
        env: a Tennis2D env, possibly wrapped (``env.unwrapped`` must be a
            :class:`~coachgan_envs.tennis.env.Tennis2DEnv`); wrap it outside the ``TimeLimit``
            so truncated episodes are recorded too.

    Example::

        env = ISVRecorder(gym.make("Tennis2D-v0"))
        ...  # play episodes, e.g. with an SB3 model
        env.dataset().successful().save("expert_isv.npz")
    """

    dataset_class = ISVDataset
    env_name = "Tennis2D"

    @staticmethod
    def _check_env(env: gym.Env) -> bool:
        return isinstance(env, Tennis2DEnv)

    @classmethod
    def describe(cls, env: gym.Env) -> dict[str, Any]:
        return {**super().describe(env), "court": dataclasses.asdict(env.unwrapped.court)}

    @classmethod
    def row(cls, info: dict[str, Any], n_joints: int) -> dict[str, Any]:
        return {
            "condition": info["condition"],
            "bat_position": info.get("bat_position", _NAN2),
            "rebound_velocity": info.get("rebound_velocity", _NAN2),
            "wall_impact_height": info.get("wall_impact_height", math.nan),
            "contact_joint_angles": info.get("contact_joint_angles", np.full(n_joints, np.nan)),
            "contact_step": info["contact_step"],
            "intercepted": info["intercepted"],
            "success": info["is_success"],
        }


class GoalISVRecorder(_EpisodeRecorder[GoalISVDataset]):
    """Record whether, when and where a planar reacher reached its goal, every episode.

    Each episode that ends becomes one row of a
    :class:`~coachgan_envs.datasets.GoalISVDataset`, read from the ``info`` of its last step
    (see :class:`~coachgan_envs.reacher.planar.PlanarReacherEnv`): the target, ``goal_reached``,
    ``goal_step``, ``fingertip_at_goal`` and ``goal_joint_angles`` (NaN when never reached), and
    the fingertip and joint angles after the last step; the arm, the control, the goal radius
    and the env's id and arguments go into the dataset metadata. An episode cut short by a
    ``reset`` before it ended is not recorded.

    Args:
        env: a ``PlanarReacher-v0`` or ``PlanarReacherGoal-v0`` env, possibly wrapped; wrap it
            outside the ``TimeLimit`` so that its truncated episodes are recorded.

    Example::

        env = GoalISVRecorder(gym.make("PlanarReacherGoal-v0"))
        ...  # play episodes, e.g. with an SB3 model
        env.dataset().reached_only().save("expert_goal_isv.npz")
    """

    dataset_class = GoalISVDataset
    env_name = "PlanarReacher"

    @staticmethod
    def _check_env(env: gym.Env) -> bool:
        # Imported here: the wrappers load without MuJoCo until a reacher is recorded.
        from coachgan_envs.reacher.planar import PlanarReacherEnv

        return isinstance(env, PlanarReacherEnv)

    @classmethod
    def describe(cls, env: gym.Env) -> dict[str, Any]:
        return {**super().describe(env), "distance_threshold": env.unwrapped.distance_threshold}

    @classmethod
    def row(cls, info: dict[str, Any], n_joints: int) -> dict[str, Any]:
        return {
            "condition": info["condition"],
            "fingertip_at_goal": info.get("fingertip_at_goal", _NAN2),
            "goal_joint_angles": info.get("goal_joint_angles", np.full(n_joints, np.nan)),
            "goal_step": info["goal_step"],
            "goal_reached": info["goal_reached"],
            "final_fingertip": info["fingertip"],
            "final_joint_angles": info["joint_angles"],
        }
