"""What every env of the package checks in the Gymnasium API: the render mode, the action,
and ``render()`` without a render mode. Plain numpy and gymnasium (no MuJoCo, no torch)."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np

RENDER_MODES = ("human", "rgb_array")


def check_render_mode(render_mode: str | None) -> str | None:
    """``render_mode`` if it is ``None`` or one of :data:`RENDER_MODES`, else ``ValueError``."""
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ValueError(
            f"render_mode must be None or one of {list(RENDER_MODES)}, got {render_mode!r}"
        )
    return render_mode


def check_action(action: Any, shape: tuple[int, ...], clip: bool = False) -> list[float]:
    """The action as plain floats (cheaper than numpy calls on a few entries), clipped to
    ``[-1, 1]`` if ``clip``; a ``ValueError`` for a wrong shape, NaN or inf.

    Every env steps through this, so it keeps to the fewest calls: one array conversion, and
    the clip only when some entry lies outside.
    """
    a = np.asarray(action, dtype=np.float64)
    if a.shape != shape:
        raise ValueError(f"action must have shape {shape}, got {a.shape}")
    values = a.tolist()
    if not all(map(math.isfinite, values)):
        raise ValueError(f"action must be finite (no NaN or inf), got {values}")
    if clip and (max(values) > 1.0 or min(values) < -1.0):
        values = [min(1.0, max(-1.0, v)) for v in values]
    return values


def warn_no_render_mode() -> None:
    """Gymnasium's warning for ``render()`` on an env made without a render mode."""
    gym.logger.warn(
        "You are calling render method without specifying any render mode. "
        'You can specify the render_mode at initialization, e.g. render_mode="rgb_array"'
    )
