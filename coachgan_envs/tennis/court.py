"""The Tennis2D court: its geometry, its physics constants and the launch distribution.

Shared by the pymunk world of :class:`~coachgan_envs.tennis.env.Tennis2DEnv` and by the batched
interception check, so both fly the ball through the same court with the same time step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from coachgan_envs.checks import check_int, check_number

#: Names of the entries of a launch condition vector, the condition ``c`` of CoachGAN.
CONDITION_NAMES = ("launch_x", "launch_y", "launch_vx", "launch_vy", "target_height")


def _check_range(name: str, value: Any) -> tuple[float, float]:
    try:
        low, high = (float(v) for v in value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a (low, high) pair of numbers, got {value!r}") from exc
    if not (math.isfinite(low) and math.isfinite(high)) or low > high:
        raise ValueError(
            f"{name} must be a finite (low, high) pair with low <= high, got {value!r}"
        )
    return low, high


@dataclass(frozen=True)
class Court:
    """Geometry and physics of the 2D court, in metres, seconds and kilograms.

    The floor is the line ``y = 0`` from the wall to ``width``; the wall is the vertical line
    ``x = 0``; a ball whose centre comes within ``ball_radius`` of ``x = width`` is out of the
    court.

    Args:
        width: distance from the wall to the out line behind the arm.
        gravity: downward acceleration.
        ball_radius: radius of the ball.
        ball_elasticity, bat_elasticity, wall_elasticity: pymunk elasticities; a collision uses
            the product of the two shapes' values.
        dt: duration of one control step (one ``env.step``).
        substeps: physics steps per control step; the fastest ball and the fastest bat move
            less than a contact diameter per physics step, so the ball cannot tunnel.
    """

    width: float = 4.2
    gravity: float = 9.81
    ball_radius: float = 0.035
    ball_elasticity: float = 0.95
    bat_elasticity: float = 0.9
    wall_elasticity: float = 0.9
    dt: float = 0.02
    substeps: int = 5

    def __post_init__(self) -> None:
        for name in ("width", "gravity", "ball_radius", "dt"):
            value = check_number(name, getattr(self, name), low=0.0, strict=True)
            object.__setattr__(self, name, value)
        for name in ("ball_elasticity", "bat_elasticity", "wall_elasticity"):
            value = getattr(self, name)
            if not isinstance(value, int | float) or not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must be a number in [0, 1], got {value!r}")
        check_int("physics substeps", self.substeps)

    @property
    def substep_dt(self) -> float:
        return self.dt / self.substeps


@dataclass(frozen=True)
class LaunchRanges:
    """Uniform ranges the launch condition is drawn from at every reset.

    Args:
        x, y: launch position of the ball (near the wall).
        vx, vy: launch velocity of the ball (``vx > 0``: towards the arm).
        target_height: height of the target on the wall.
    """

    x: tuple[float, float] = (0.2, 0.5)
    y: tuple[float, float] = (0.3, 1.7)
    vx: tuple[float, float] = (2.0, 4.0)
    vy: tuple[float, float] = (-0.5, 4.0)
    target_height: tuple[float, float] = (0.5, 2.0)

    def __post_init__(self) -> None:
        names = {"x": "launch_x", "y": "launch_y", "vx": "launch_vx", "vy": "launch_vy"}
        for field, public in {**names, "target_height": "target_height"}.items():
            object.__setattr__(self, field, _check_range(public, getattr(self, field)))
        if self.vx[0] <= 0:
            raise ValueError(f"launch_vx must be > 0 (towards the arm), got {self.vx}")
        if self.y[0] <= 0 or self.target_height[0] <= 0:
            raise ValueError("launch_y and target_height must lie above the floor (> 0)")

        bounds = np.array([self.x, self.y, self.vx, self.vy, self.target_height])
        bounds.flags.writeable = False
        object.__setattr__(self, "_bounds", bounds)

    @property
    def low(self) -> np.ndarray:
        """Lower bounds of ``(x, y, vx, vy, target_height)``."""
        return self._bounds[:, 0]

    @property
    def high(self) -> np.ndarray:
        """Upper bounds of ``(x, y, vx, vy, target_height)``."""
        return self._bounds[:, 1]

    def sample(self, rng: np.random.Generator, n: int | None = None) -> np.ndarray:
        """Launch conditions ``(x, y, vx, vy, target_height)``: shape ``(5,)`` or ``(n, 5)``."""
        size = None if n is None else (n, 5)
        return rng.uniform(self.low, self.high, size=size)
