"""pygame drawing of a :class:`~fuzzy_gym.envs.nav_env.FuzzyNavEnv` (pygame imported lazily).

``Renderer(arena, mode)`` draws the obstacles, the goal and its tolerance
circle, the lidar rays, the trail and the robot disc with its heading. A scenario traced
from an occupancy grid (``map:``) has its grid drawn under the polygons (free, occupied and
unknown cells), the polygons over it half transparent.
``mode="rgb_array"`` returns ``uint8 (H, W, 3)`` frames from an off-screen
surface; ``mode="human"`` opens a window and keeps ``fps``. Headless use:
set ``SDL_VIDEODRIVER=dummy`` before the first frame.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["Renderer"]

BACKGROUND = (250, 250, 248)
OBSTACLE = (70, 76, 92)
WALL = (30, 30, 30)
GOAL = (40, 170, 80)
ROBOT = (40, 110, 220)
HEADING = (255, 255, 255)
RAY = (235, 120, 60)
TRAIL = (120, 160, 230)


class Renderer:
    """Draws env state to a pygame surface of about ``size`` pixels on the arena's long side."""

    def __init__(self, arena: Sequence[float], mode: str = "rgb_array", size: int = 600,
                 fps: int = 10):
        if mode not in ("human", "rgb_array"):
            raise ValueError(f"mode: must be 'human' or 'rgb_array', got {mode!r}")
        self.mode = mode
        self.size = int(size)
        self.fps = int(fps)
        self._pg: Any = None
        self._grid: tuple[Any, Any] | None = None  # (MapSource, its scaled surface)
        self._window = None
        self._clock = None
        self.set_arena(arena)

    def set_arena(self, arena: Sequence[float]) -> None:
        x0, y0, x1, y1 = (float(a) for a in arena)
        self._arena = (x0, y0, x1, y1)
        self._scale = self.size / max(x1 - x0, y1 - y0)
        self._wh = (max(1, int(round((x1 - x0) * self._scale))),
                    max(1, int(round((y1 - y0) * self._scale))))
        if self._window is not None and self._window.get_size() != self._wh:
            self._window = self._pg.display.set_mode(self._wh)

    def _px(self, x: float, y: float) -> tuple[int, int]:
        x0, y0, _, y1 = self._arena
        return int(round((x - x0) * self._scale)), int(round((y1 - y) * self._scale))

    def _init(self) -> None:
        import pygame

        self._pg = pygame
        # only the display, and only for a window: drawing on a Surface needs no init, and
        # pygame.init() would also open the audio device (errors on a machine without sound)
        if self.mode == "human":
            pygame.display.init()
            pygame.display.set_caption("fuzzy_gym")
            self._window = pygame.display.set_mode(self._wh)
            self._clock = pygame.time.Clock()

    def draw(self, env) -> np.ndarray | None:
        """Draw ``env`` (a FuzzyNavEnv); the frame for ``rgb_array``, None for ``human``."""
        if self._pg is None:
            self._init()
        pg = self._pg
        surf = pg.Surface(self._wh)
        surf.fill(BACKGROUND)
        s = self._scale
        grid = getattr(env.scenario, "map", None)
        if grid is not None:
            surf.blit(self._grid_surface(grid), (0, 0))
            layer = pg.Surface(self._wh, pg.SRCALPHA)
            for poly in env.obstacles:
                pg.draw.polygon(layer, (*OBSTACLE, 150), [self._px(x, y) for x, y in poly])
            surf.blit(layer, (0, 0))
        else:
            for poly in env.obstacles:
                pts = [self._px(x, y) for x, y in poly]
                pg.draw.polygon(surf, OBSTACLE, pts)
        pg.draw.rect(surf, WALL, pg.Rect(0, 0, *self._wh), width=2)

        goal = env.goal
        gp = self._px(goal[0], goal[1])
        pg.draw.circle(surf, GOAL, gp, max(2, int(round(env.scenario.goal_tolerance * s))), width=2)
        pg.draw.circle(surf, GOAL, gp, 3)

        x, y, heading = env.robot_pose
        centre = self._px(x, y)
        ranges = env.lidar_ranges
        ang = env.beam_angles + heading
        ends = np.c_[x + ranges * np.cos(ang), y + ranges * np.sin(ang)]
        for ex, ey in ends:
            pg.draw.line(surf, RAY, centre, self._px(ex, ey), 1)

        trail = getattr(env, "_trail", [])
        if len(trail) > 1:
            pg.draw.lines(surf, TRAIL, False, [self._px(px, py) for px, py in trail], 2)

        r = max(2, int(round(env.robot_radius * s)))
        pg.draw.circle(surf, ROBOT, centre, r)
        tip = self._px(x + env.robot_radius * np.cos(heading),
                       y + env.robot_radius * np.sin(heading))
        pg.draw.line(surf, HEADING, centre, tip, 2)

        if self.mode == "human":
            if self._window is None:
                self._window = pg.display.set_mode(self._wh)
            self._window.blit(surf, (0, 0))
            pg.event.pump()
            pg.display.flip()
            self._clock.tick(self.fps)
            return None
        return np.transpose(np.asarray(pg.surfarray.pixels3d(surf)), (1, 0, 2)).copy()

    def _grid_surface(self, grid):
        """The occupancy grid ``grid`` (a MapSource) as a surface of the frame's size, read
        once per map."""
        if self._grid is None or self._grid[0] != grid or self._grid[1].get_size() != self._wh:
            from fuzzy_gym.occupancy import grid_image

            img = grid_image(grid.load())
            raw = self._pg.surfarray.make_surface(np.ascontiguousarray(img.transpose(1, 0, 2)))
            self._grid = (grid, self._pg.transform.scale(raw, self._wh))
        return self._grid[1]

    def close(self) -> None:
        if self._pg is not None:
            if self._window is not None:
                self._pg.display.quit()
                self._window = None
            self._pg.quit()
            self._pg = None
