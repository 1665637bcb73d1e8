"""ISVRecorder: turn the episodes of a Tennis2D env into rows of an ISV dataset."""

from __future__ import annotations

import dataclasses
import json
import math
import os
from pathlib import Path
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np

from coachgan_envs.datasets import ISVDataset
from coachgan_envs.tennis.env import Tennis2DEnv

_NAN2 = np.full(2, np.nan)


class ISVRecorder(gym.Wrapper):
    """Record the intermediate state variables (ISV) of every finished Tennis2D episode.

    Each episode that ends (terminated or truncated) becomes one row of an
    :class:`~coachgan_envs.datasets.ISVDataset`: the launch condition and target, the bat
    position, joint angles and env step at the first bat contact, the ball velocity just after
    it, the wall impact height, and the ``intercepted`` and ``success`` flags; the arm
    description and the env's id and arguments go into the dataset metadata. An episode cut
    short by a ``reset`` before it ended is not recorded.

    Args:
        env: a Tennis2D env, possibly wrapped (``env.unwrapped`` must be a
            :class:`~coachgan_envs.tennis.env.Tennis2DEnv`); wrap it outside the ``TimeLimit``
            so truncated episodes are recorded too.

    Example::

        env = ISVRecorder(gym.make("Tennis2D-v0"))
        ...  # play episodes, e.g. with an SB3 model
        env.dataset().successful().save("expert_isv.npz")
    """

    def __init__(self, env: gym.Env) -> None:
        if not isinstance(env.unwrapped, Tennis2DEnv):
            raise TypeError(f"ISVRecorder needs a Tennis2D env, got {type(env.unwrapped).__name__}")
        super().__init__(env)
        self._rows: list[dict[str, Any]] = []
        self._metadata = self._describe(env)

    @staticmethod
    def _describe(env: gym.Env) -> dict[str, Any]:
        tennis: Tennis2DEnv = env.unwrapped  # type: ignore[assignment]
        spec = env.spec
        kwargs = dict(spec.kwargs) if spec is not None else {}
        kwargs.pop("render_mode", None)
        try:
            json.dumps(kwargs, allow_nan=False)
        except (TypeError, ValueError):
            kwargs = {k: repr(v) for k, v in kwargs.items()}
        return {
            "arm": tennis.arm.to_dict(),
            "court": dataclasses.asdict(tennis.court),
            "control": tennis.control,
            "env_id": spec.id if spec is not None else None,
            "env_kwargs": kwargs,
        }

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        if terminated or truncated:
            n = self.env.unwrapped.arm.n_joints
            self._rows.append(
                {
                    "condition": info["condition"],
                    "bat_position": info.get("bat_position", _NAN2),
                    "rebound_velocity": info.get("rebound_velocity", _NAN2),
                    "wall_impact_height": info.get("wall_impact_height", math.nan),
                    "contact_joint_angles": info.get("contact_joint_angles", np.full(n, np.nan)),
                    "contact_step": info["contact_step"],
                    "intercepted": info["intercepted"],
                    "success": info["is_success"],
                }
            )
        return obs, reward, terminated, truncated, info

    @property
    def n_episodes(self) -> int:
        """Number of finished episodes recorded so far."""
        return len(self._rows)

    def dataset(self, start: int = 0) -> ISVDataset:
        """The recorded episodes from number ``start`` on, as an :class:`ISVDataset`."""
        if not 0 <= start <= len(self._rows):
            raise ValueError(f"start must be in [0, {len(self._rows)}], got {start}")
        return ISVDataset.from_rows(
            self._rows[start:], metadata=self._metadata, n_joints=self.env.unwrapped.arm.n_joints
        )

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write every recorded episode to ``path`` (atomically, see :meth:`ISVDataset.save`)."""
        return self.dataset().save(path)

    def clear(self) -> None:
        """Forget the recorded episodes."""
        self._rows.clear()
