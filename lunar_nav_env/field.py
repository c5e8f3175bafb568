"""The `Field`: everything static about one episode's map.

A `Field` is what the terrain generators produce and what the environment builds its
pymunk world from. It is plain data (numpy arrays and floats, SI units, y up) so that
planners, evaluation code and plots can use it without the simulator.

Obstacles are discs ``(x_m, y_m, radius_m)``. ``kinds`` says which are rocks (solid:
touching one is a collision) and which are craters (regions the rover must not enter).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

ROCK = "rock"
CRATER = "crater"
KINDS = (ROCK, CRATER)


@dataclass(frozen=True)
class Field:
    """A static map: obstacles, bounds, start and goal.

    Attributes:
        obstacles: (N, 3) float64 array of x_m, y_m, radius_m.
        kinds: (N,) array of ``"rock"`` / ``"crater"``.
        bounds: (x_min_m, y_min_m, x_max_m, y_max_m) of the map; leaving it ends an episode.
        start: (x_m, y_m, heading_rad) of the rover at reset.
        goal: (x_m, y_m) centre of the goal disc.
        goal_radius_m: radius of the goal disc.
        name: a label for logs and plots (scenario letter, "field", "custom").
    """

    obstacles: np.ndarray
    kinds: np.ndarray
    bounds: tuple[float, float, float, float]
    start: tuple[float, float, float]
    goal: tuple[float, float]
    goal_radius_m: float
    name: str = "custom"
    meta: dict = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        obstacles = np.asarray(self.obstacles, dtype=np.float64).reshape(-1, 3)
        kinds = np.asarray(self.kinds, dtype="<U6").reshape(-1)
        object.__setattr__(self, "obstacles", obstacles)
        object.__setattr__(self, "kinds", kinds)
        object.__setattr__(self, "bounds", tuple(float(b) for b in self.bounds))
        start = tuple(float(s) for s in self.start)
        if len(start) == 2:
            start = (*start, 0.0)
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "goal", tuple(float(g) for g in self.goal))
        object.__setattr__(self, "goal_radius_m", float(self.goal_radius_m))
        obstacles.setflags(write=False)
        kinds.setflags(write=False)

    @property
    def n_obstacles(self) -> int:
        return int(self.obstacles.shape[0])

    @property
    def is_crater(self) -> np.ndarray:
        """Boolean mask over obstacles, True for craters."""
        return self.kinds == CRATER

    @property
    def rocks(self) -> np.ndarray:
        return self.obstacles[~self.is_crater]

    @property
    def craters(self) -> np.ndarray:
        return self.obstacles[self.is_crater]

    @property
    def size_m(self) -> tuple[float, float]:
        x0, y0, x1, y1 = self.bounds
        return (x1 - x0, y1 - y0)

    def validate(self, rover_radius_m: float = 0.0) -> None:
        """Raise ValueError naming the first problem found in this field.

        Args:
            rover_radius_m: the start pose must keep a disc of this radius clear of every
                obstacle and inside the bounds.
        """
        validate_field_arrays(
            self.obstacles,
            self.kinds,
            self.bounds,
            self.start,
            self.goal,
            self.goal_radius_m,
            rover_radius_m,
        )


def validate_field_arrays(
    obstacles: np.ndarray,
    kinds: np.ndarray,
    bounds: tuple[float, float, float, float],
    start: tuple[float, ...],
    goal: tuple[float, float],
    goal_radius_m: float,
    rover_radius_m: float = 0.0,
) -> None:
    """Check a field's data; raise ValueError naming the bad value."""
    x0, y0, x1, y1 = bounds
    if not all(np.isfinite(bounds)) or not (x1 > x0 and y1 > y0):
        raise ValueError(
            f"bounds must be finite with x_max > x_min and y_max > y_min, got {bounds}"
        )
    obstacles = np.asarray(obstacles, dtype=np.float64)
    if obstacles.ndim != 2 or obstacles.shape[1] != 3:
        raise ValueError(f"obstacles must have shape (N, 3) (x, y, radius), got {obstacles.shape}")
    if not np.all(np.isfinite(obstacles)):
        bad = int(np.argwhere(~np.isfinite(obstacles))[0, 0])
        raise ValueError(f"obstacle {bad} has a non-finite value: {obstacles[bad].tolist()}")
    if np.any(obstacles[:, 2] <= 0):
        bad = int(np.argmax(obstacles[:, 2] <= 0))
        raise ValueError(f"obstacle {bad} has a non-positive radius {obstacles[bad, 2]!r} m")
    kinds = np.asarray(kinds)
    if kinds.shape != (obstacles.shape[0],):
        raise ValueError(
            f"kinds must have one entry per obstacle ({obstacles.shape[0]}), got shape {kinds.shape}"
        )
    unknown = sorted(set(kinds.tolist()) - set(KINDS))
    if unknown:
        raise ValueError(f"unknown obstacle kind(s) {unknown}; use 'rock' or 'crater'")
    if len(start) not in (2, 3) or not all(np.isfinite(start)):
        raise ValueError(f"start must be finite (x, y) or (x, y, heading_rad), got {start}")
    if len(goal) != 2 or not all(np.isfinite(goal)):
        raise ValueError(f"goal must be a finite (x, y), got {goal}")
    if not (np.isfinite(goal_radius_m) and goal_radius_m > 0):
        raise ValueError(f"goal_radius must be a positive number of metres, got {goal_radius_m!r}")
    sx, sy = float(start[0]), float(start[1])
    r = float(rover_radius_m)
    if not (x0 + r <= sx <= x1 - r and y0 + r <= sy <= y1 - r):
        raise ValueError(f"start ({sx}, {sy}) is outside the map {bounds} (rover radius {r} m)")
    gx, gy = float(goal[0]), float(goal[1])
    if not (x0 <= gx <= x1 and y0 <= gy <= y1):
        raise ValueError(f"goal ({gx}, {gy}) is outside the map {bounds}")
    if obstacles.shape[0]:
        d = np.hypot(obstacles[:, 0] - sx, obstacles[:, 1] - sy) - obstacles[:, 2]
        if np.any(d < r):
            bad = int(np.argmin(d - r))
            raise ValueError(
                f"start ({sx}, {sy}) is inside obstacle {bad} {obstacles[bad].tolist()} "
                f"(clearance {d[bad]:.3f} m < rover radius {r} m)"
            )
