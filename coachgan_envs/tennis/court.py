"""The Tennis2D court: its geometry, its physics constants and the launch distribution.

Shared by the pymunk world of :class:`~coachgan_envs.tennis.env.Tennis2DEnv` and by the batched
interception check, so both fly the ball through the same court with the same time step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from coachgan_envs.arm import ArmSpec
from coachgan_envs.checks import check_int, check_number, check_range

#: Names of the entries of a launch condition vector, the condition ``c`` of CoachGAN.
CONDITION_NAMES = ("launch_x", "launch_y", "launch_vx", "launch_vy", "target_height")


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
        substeps: physics steps per control step.

    The wall, the floor and the out line are tested as half-planes after every physics step
    (the ball centre closer than ``ball_radius`` to the line, or past it): the ball moves in a
    straight line within a step, so the env finds where it crossed exactly and ends the episode
    there, at any speed. Only the arm's contacts are pymunk's, found where the ball overlaps a
    link or the bat at the end of a physics step: a ball moving less than
    :meth:`contact_margin` per physics step cannot pass through a held arm, which bounds the
    launches (:meth:`max_ball_speed`, :func:`check_launches`), and the env adds physics steps
    while a link near the ball moves fast, to keep their relative motion under it.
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

    def contact_margin(self, arm: ArmSpec) -> float:
        """``ball_radius`` plus ``arm``'s thinnest radius (m): moving less than this relative
        to the arm per physics step, the ball cannot pass through a link or the bat."""
        return self.ball_radius + min(arm.link_radius, arm.tool_radius)

    def max_ball_speed(self, arm: ArmSpec) -> float:
        """Fastest ball (m/s) whose contacts with a held ``arm`` the physics step resolves: it
        moves at most :meth:`contact_margin` per physics step."""
        return self.contact_margin(arm) / self.substep_dt


def check_launches(
    court: Court,
    arm: ArmSpec,
    low: np.ndarray,
    high: np.ndarray,
    names: tuple[str, ...] = CONDITION_NAMES,
) -> None:
    """Refuse launch conditions the court cannot play, for every condition in the box
    ``[low, high]`` of ``(x, y, vx, vy, target_height)`` (one condition: ``low == high``).

    A launch starts inside the court, above the floor and between the wall and the arm's base
    (``ball_radius < x < base x``, ``y > ball_radius``), moves towards the arm (``vx > 0``), at a
    speed the physics can carry: the fastest it flies before it lands,
    ``sqrt(vx^2 + vy^2 + 2 g (y - ball_radius))``, is at most ``court.max_ball_speed(arm)``; its
    target is on the wall (``target_height > 0``).

    Raises:
        ValueError: naming the entry (from ``names``) and the allowed range.
    """
    r, base_x = court.ball_radius, arm.base[0]
    bounds = {  # entry index: (lowest allowed, highest allowed), both exclusive
        0: (r, base_x),
        1: (r, math.inf),
        2: (0.0, math.inf),
        4: (0.0, math.inf),
    }
    for i, (lowest, highest) in bounds.items():
        if not (low[i] > lowest and high[i] < highest):
            value = low[i] if low[i] == high[i] else (low[i], high[i])
            raise ValueError(
                f"{names[i]} must lie in ({lowest:g}, {highest:g}), got {value}: a launch starts "
                "inside the court, above the floor, between the wall and the arm, moves towards "
                "the arm and aims at the wall above the floor"
            )
    vy = max(abs(low[3]), abs(high[3]))
    speed = math.sqrt(high[2] ** 2 + vy**2 + 2.0 * court.gravity * (high[1] - r))
    limit = court.max_ball_speed(arm)
    if speed > limit:
        raise ValueError(
            f"{names[2]}, {names[3]} and {names[1]} let the ball fly at {speed:.2f} m/s before "
            f"it lands, above the {limit:.2f} m/s the physics step carries (the ball may move "
            "ball_radius plus the arm's thinnest radius per physics step); lower them or use "
            "more physics substeps"
        )


@dataclass(frozen=True)
class LaunchRanges:
    """Uniform ranges the launch condition is drawn from at every reset; the env refuses
    ranges its court cannot play (:func:`check_launches`).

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
            object.__setattr__(self, field, check_range(public, getattr(self, field)))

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
