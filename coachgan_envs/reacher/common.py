"""What the MuJoCo reachers share: argument and action checks, and off-screen rendering."""

from __future__ import annotations

import math
import os
import sys
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

RENDER_MODES = ("human", "rgb_array")


def check_render_mode(render_mode: str | None) -> str | None:
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ValueError(
            f"render_mode must be None or one of {list(RENDER_MODES)}, got {render_mode!r}"
        )
    return render_mode


def check_action(action: Any, shape: tuple[int, ...]) -> list[float]:
    """The action as plain floats (cheaper than numpy calls on a few entries), unclipped; a
    ``ValueError`` for a wrong shape, NaN or inf."""
    a = np.asarray(action, dtype=np.float64)
    if a.shape != shape:
        raise ValueError(f"action must have shape {shape}, got {a.shape}")
    values = a.tolist()
    if not all(map(math.isfinite, values)):
        raise ValueError(f"action must be finite (no NaN or inf), got {values}")
    return values


def has_display() -> bool:
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def make_renderer(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    render_mode: str,
    width: int,
    height: int,
    camera: dict[str, Any],
    camera_name: str | None = None,
):
    """Gymnasium's ``MujocoRenderer`` for an env, made to work on a headless machine.

    Gymnasium reads ``MUJOCO_GL`` when it opens its OpenGL context; left unset with no display
    it settles on GLFW, which fails. We pick OSMesa, the software renderer the set-up script
    installs (set ``MUJOCO_GL`` yourself, e.g. to ``egl`` on a GPU machine, to override). With
    no display, ``"human"`` raises instead of letting GLFW abort the process.
    """
    if not has_display():
        if render_mode == "human":
            raise RuntimeError(
                'render_mode="human" needs a display (DISPLAY or WAYLAND_DISPLAY is unset); '
                'use render_mode="rgb_array" on a headless machine'
            )
        os.environ.setdefault("MUJOCO_GL", "osmesa")
    # Imported here: it pulls in an OpenGL binding the envs do not need otherwise.
    from gymnasium.envs.mujoco.mujoco_rendering import MujocoRenderer

    return MujocoRenderer(model, data, camera, width=width, height=height, camera_name=camera_name)


def warn_no_render_mode() -> None:
    gym.logger.warn(
        "You are calling render method without specifying any render mode. "
        'You can specify the render_mode at initialization, e.g. render_mode="rgb_array"'
    )
