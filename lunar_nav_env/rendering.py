"""Pygame rendering of a LunarNav episode (imported lazily; install the ``render`` extra).

Physics is in metres with y up; only this module flips and scales to pixels.
"""

from __future__ import annotations

import math
import os

import numpy as np
from gymnasium.error import DependencyNotInstalled

from lunar_nav_env.field import Field
from lunar_nav_env.rover import footprint_world

try:
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    import pygame
    import pygame.gfxdraw
except ImportError as e:  # pragma: no cover - exercised only without the extra
    raise DependencyNotInstalled(
        'pygame is not installed; run `pip install "lunar-nav-env[render]"`'
    ) from e

SAND = (214, 200, 170)
OUTSIDE = (120, 110, 95)
ROCK_COLOUR = (70, 66, 62)
CRATER_FILL = (170, 150, 120)
CRATER_RIM = (120, 100, 80)
GOAL_COLOUR = (30, 150, 60)
TRAIL_COLOUR = (20, 60, 200)
ROVER_COLOUR = (230, 230, 235)
ROVER_EDGE = (20, 20, 20)
CONE_COLOUR = (255, 220, 60, 70)
DETECTION_COLOUR = (220, 30, 30)
OVERLAY_COLOURS = [(255, 140, 0), (160, 40, 200), (0, 160, 160), (200, 0, 120)]

#: Longest side of the rendered image in pixels.
DEFAULT_SIZE_PX = 720


class Renderer:
    """Draws one field; `draw` returns an H x W x 3 uint8 frame.

    Args:
        field: the map to draw.
        human: open a window (``render_mode="human"``) instead of drawing off-screen.
        size_px: longest side of the image in pixels.
    """

    def __init__(self, field: Field, human: bool = False, size_px: int = DEFAULT_SIZE_PX) -> None:
        self.field = field
        x0, y0, x1, y1 = field.bounds
        self.scale = size_px / max(x1 - x0, y1 - y0)
        self.width = int(round((x1 - x0) * self.scale))
        self.height = int(round((y1 - y0) * self.scale))
        self.human = human
        self._window = None
        self._clock = None
        if human:
            pygame.init()
            pygame.display.init()
            self._window = pygame.display.set_mode((self.width, self.height))
            pygame.display.set_caption(f"LunarNav {field.name}")
            self._clock = pygame.time.Clock()
        self._surface = pygame.Surface((self.width, self.height))
        self._background = self._draw_background()

    def px(self, x: float, y: float) -> tuple[int, int]:
        """World metres to pixel coordinates (y flipped)."""
        x0, y0, _, _ = self.field.bounds
        return (int(round((x - x0) * self.scale)), int(round(self.height - (y - y0) * self.scale)))

    def _draw_background(self) -> pygame.Surface:
        surf = pygame.Surface((self.width, self.height))
        surf.fill(SAND)
        f = self.field
        for (x, y, r), kind in zip(f.obstacles, f.kinds, strict=True):
            c = self.px(x, y)
            rp = max(1, int(round(r * self.scale)))
            if kind == "crater":
                pygame.draw.circle(surf, CRATER_FILL, c, rp)
                pygame.draw.circle(surf, CRATER_RIM, c, rp, max(1, rp // 8))
        for (x, y, r), kind in zip(f.obstacles, f.kinds, strict=True):
            if kind == "rock":
                pygame.draw.circle(
                    surf, ROCK_COLOUR, self.px(x, y), max(1, int(round(r * self.scale)))
                )
        gx, gy = f.goal
        pygame.draw.circle(
            surf, GOAL_COLOUR, self.px(gx, gy), max(2, int(round(f.goal_radius_m * self.scale))), 2
        )
        return surf

    def draw(
        self,
        pose: tuple[float, float, float],
        trail: list[tuple[float, float]],
        detections: np.ndarray,
        camera_range_m: float,
        camera_fov_rad: float,
        overlay: dict[str, np.ndarray] | None = None,
        status: str = "running",
    ) -> np.ndarray:
        """Draw a frame and return it as an (H, W, 3) uint8 array."""
        surf = self._surface
        surf.blit(self._background, (0, 0))
        x, y, th = pose
        # Camera cone (clipped to the map diagonal for the oracle / wide presets).
        x0, y0, x1, y1 = self.field.bounds
        rng_m = min(camera_range_m, math.hypot(x1 - x0, y1 - y0))
        cone = pygame.Surface((self.width, self.height), pygame.SRCALPHA)
        if camera_fov_rad >= 2 * math.pi - 1e-9:
            pygame.draw.circle(cone, CONE_COLOUR, self.px(x, y), int(rng_m * self.scale))
        else:
            n = 16
            pts = [self.px(x, y)] + [
                self.px(
                    x + rng_m * math.cos(th - camera_fov_rad / 2 + camera_fov_rad * i / n),
                    y + rng_m * math.sin(th - camera_fov_rad / 2 + camera_fov_rad * i / n),
                )
                for i in range(n + 1)
            ]
            pygame.draw.polygon(cone, CONE_COLOUR, pts)
        surf.blit(cone, (0, 0))
        for i, (_, path) in enumerate(sorted((overlay or {}).items())):
            if len(path) >= 2:
                colour = OVERLAY_COLOURS[i % len(OVERLAY_COLOURS)]
                pygame.draw.lines(surf, colour, False, [self.px(px, py) for px, py in path], 2)
        if len(trail) >= 2:
            pygame.draw.lines(surf, TRAIL_COLOUR, False, [self.px(px, py) for px, py in trail], 2)
        for dx, dy, dr in np.asarray(detections).reshape(-1, 3):
            pygame.draw.circle(
                surf, DETECTION_COLOUR, self.px(dx, dy), max(2, int(round(dr * self.scale))), 2
            )
        body_colour = {"running": ROVER_COLOUR, "reached": GOAL_COLOUR}.get(
            status, DETECTION_COLOUR
        )
        for poly in footprint_world(pose):
            pts = [self.px(px, py) for px, py in poly]
            pygame.draw.polygon(surf, body_colour, pts)
            pygame.draw.polygon(surf, ROVER_EDGE, pts, 1)
        nose = self.px(x + 0.2 * math.cos(th), y + 0.2 * math.sin(th))
        pygame.draw.line(surf, ROVER_EDGE, self.px(x, y), nose, 2)
        return np.transpose(np.array(pygame.surfarray.pixels3d(surf)), axes=(1, 0, 2)).copy()

    def show(self, fps: int) -> None:
        """Blit the last frame to the window (human mode)."""
        if self._window is None:
            return
        pygame.event.pump()
        self._window.blit(self._surface, (0, 0))
        pygame.display.flip()
        self._clock.tick(fps)

    def close(self) -> None:
        if self._window is not None:
            pygame.display.quit()
            self._window = None


def save_gif(frames: list[np.ndarray], path: str, fps: int = 10) -> None:
    """Write frames (H x W x 3 uint8) to an animated GIF (needs pillow, in the render extra)."""
    try:
        from PIL import Image
    except ImportError as e:  # pragma: no cover
        raise DependencyNotInstalled(
            'pillow is not installed; run `pip install "lunar-nav-env[render]"`'
        ) from e
    images = [Image.fromarray(f) for f in frames]
    images[0].save(
        path,
        save_all=True,
        append_images=images[1:],
        duration=int(1000 / fps),
        loop=0,
        optimize=True,
    )


def save_png(frame: np.ndarray, path: str) -> None:
    """Write one frame to a PNG file."""
    surf = pygame.surfarray.make_surface(np.transpose(frame, (1, 0, 2)))
    pygame.image.save(surf, path)
