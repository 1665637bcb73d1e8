"""Drawing the Tennis2D court with pygame, in a window or off screen into an RGB array."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.error import DependencyNotInstalled

from coachgan_envs.arm import ArmSpec
from coachgan_envs.tennis.court import Court

try:
    import pygame
except ImportError as exc:  # pragma: no cover - depends on the install
    raise DependencyNotInstalled(
        'Rendering Tennis2D needs pygame: pip install "coachgan[render]"'
    ) from exc

_SKY = (245, 246, 250)
_FLOOR = (90, 140, 90)
_WALL = (120, 120, 130)
_TARGET = (220, 60, 60)
_LINK = (60, 70, 90)
_JOINT = (30, 30, 40)
_BAT = (200, 140, 40)
_BALL = (230, 200, 30)
_TRAIL = (230, 200, 30)
_CONTACT = (40, 120, 220)


class CourtRenderer:
    """Draws the court, the wall target, the arm and its bat, the ball and its trail.

    Args:
        court: court geometry (sets the visible area).
        arm: the arm to draw.
        render_mode: ``"human"`` opens a window; ``"rgb_array"`` draws off screen (no display
            needed) and :meth:`draw` returns a ``(height, width, 3)`` uint8 array.
        metadata: the env's metadata (``render_fps`` paces the window).
        size: ``(width, height)`` in pixels.
    """

    def __init__(
        self,
        court: Court,
        arm: ArmSpec,
        render_mode: str,
        metadata: dict[str, Any],
        size: tuple[int, int] = (640, 400),
    ) -> None:
        self.court, self.arm, self.render_mode = court, arm, render_mode
        self.fps = metadata["render_fps"]
        self.width, self.height = size
        # A margin of 0.2 m around the court, floor near the bottom of the picture.
        self.scale = self.width / (court.width + 0.4)
        self.origin = (0.2 * self.scale, self.height - 0.3 * self.scale)
        if render_mode == "human":
            pygame.init()
            pygame.display.init()
            self.window = pygame.display.set_mode(size)
            pygame.display.set_caption("Tennis2D")
            self.clock = pygame.time.Clock()
        self.canvas = pygame.Surface(size)

    def to_pixels(self, xy: Sequence[float]) -> tuple[int, int]:
        return (
            round(self.origin[0] + xy[0] * self.scale),
            round(self.origin[1] - xy[1] * self.scale),
        )

    def draw(
        self,
        q: np.ndarray,
        ball: tuple[float, float],
        trail: Sequence[tuple[float, float]],
        target_height: float,
        bat_position: np.ndarray | None,
    ) -> np.ndarray | None:
        canvas, px, court, arm = self.canvas, self.to_pixels, self.court, self.arm
        canvas.fill(_SKY)
        width_px = max(2, round(0.03 * self.scale))
        pygame.draw.line(canvas, _FLOOR, px((-0.2, 0.0)), px((court.width + 0.2, 0.0)), width_px)
        top = (self.origin[1] + 0.3 * self.scale) / self.scale
        pygame.draw.line(canvas, _WALL, px((0.0, 0.0)), px((0.0, top)), width_px)
        target = px((0.0, target_height))
        pygame.draw.line(canvas, _TARGET, (target[0] - 6, target[1]), (target[0] + 6, target[1]), 4)
        pygame.draw.line(canvas, (200, 200, 200), px((court.width, 0.0)), px((court.width, top)), 1)

        kin = arm.forward_kinematics(q)
        joints = [px(p) for p in kin.joints]
        link_px = max(2, round(2 * arm.link_radius * self.scale))
        for a, b in zip(joints[:-1], joints[1:], strict=True):
            pygame.draw.line(canvas, _LINK, a, b, link_px)
        bat_px = max(2, round(2 * arm.tool_radius * self.scale))
        pygame.draw.line(canvas, _BAT, joints[-1], px(kin.tool_tip), bat_px)
        for j in joints[:-1]:
            pygame.draw.circle(canvas, _JOINT, j, max(2, link_px // 2 + 1))

        for i, p in enumerate(trail):
            shade = 0.35 + 0.65 * i / max(1, len(trail))
            colour = tuple(int(255 - (255 - c) * shade) for c in _TRAIL)
            pygame.draw.circle(canvas, colour, px(p), 2)
        if bat_position is not None:
            pygame.draw.circle(canvas, _CONTACT, px(bat_position), 4, 1)
        pygame.draw.circle(canvas, _BALL, px(ball), max(3, round(court.ball_radius * self.scale)))

        if self.render_mode == "human":
            self.window.blit(canvas, (0, 0))
            pygame.event.pump()
            pygame.display.update()
            self.clock.tick(self.fps)
            return None
        return np.transpose(np.array(pygame.surfarray.pixels3d(canvas)), axes=(1, 0, 2))

    def close(self) -> None:
        if self.render_mode == "human":
            pygame.display.quit()
            pygame.quit()
