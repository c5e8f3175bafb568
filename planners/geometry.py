"""Exact disc-world geometry shared by every planner and by the tests.

Obstacles are discs ``(x_m, y_m, radius_m)``; the rover is a disc of radius
``rover_radius`` centred on the path. Clearance is measured from the rover centre to an
obstacle's *surface*: ``|p - c| - r_obstacle``; a path is clear when that stays
``>= rover_radius`` along every segment (not only at the vertices).
"""

from __future__ import annotations

import numpy as np


def point_segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from each point to each segment.

    Args:
        points: (N, 2) points.
        a: (S, 2) segment starts.
        b: (S, 2) segment ends.

    Returns:
        (S, N) array of Euclidean distances from point n to the closest point of segment s.
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 2)
    ab = b - a  # (S, 2)
    denom = np.einsum("ij,ij->i", ab, ab)  # (S,)
    ap = points[None, :, :] - a[:, None, :]  # (S, N, 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.einsum("snk,sk->sn", ap, ab) / denom[:, None]
    t = np.where(denom[:, None] > 0, np.clip(t, 0.0, 1.0), 0.0)
    closest = a[:, None, :] + t[..., None] * ab[:, None, :]
    return np.hypot(points[None, :, 0] - closest[..., 0], points[None, :, 1] - closest[..., 1])


def segment_clearances(path: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
    """Minimum surface clearance of each path segment over all obstacles.

    Args:
        path: (M, 2) polyline (M >= 1; a single point is treated as one degenerate segment).
        obstacles: (N, 3) discs.

    Returns:
        (max(M-1, 1),) array: for each segment, min over obstacles of
        ``dist(segment, centre) - radius`` (``inf`` when there are no obstacles).
    """
    path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    obstacles = np.asarray(obstacles, dtype=np.float64).reshape(-1, 3)
    if path.shape[0] == 1:
        path = np.vstack([path, path])
    n_seg = path.shape[0] - 1
    if obstacles.shape[0] == 0:
        return np.full(n_seg, np.inf)
    d = point_segment_distance(obstacles[:, :2], path[:-1], path[1:]) - obstacles[None, :, 2]
    return d.min(axis=1)


def min_clearance(path: np.ndarray, obstacles: np.ndarray) -> float:
    """Smallest distance from the polyline to any obstacle surface (negative if it enters one)."""
    return float(segment_clearances(path, obstacles).min())


def first_blocked_segment(
    path: np.ndarray, obstacles: np.ndarray, rover_radius: float, tol: float = 1e-9
) -> int:
    """Index of the first segment whose rover disc touches an obstacle, or -1 if none does."""
    clear = segment_clearances(path, obstacles) >= rover_radius - tol
    bad = np.flatnonzero(~clear)
    return int(bad[0]) if bad.size else -1


def path_is_clear(
    path: np.ndarray,
    obstacles: np.ndarray,
    rover_radius: float,
    bounds: tuple[float, float, float, float] | None = None,
    tol: float = 1e-9,
) -> bool:
    """True if every segment keeps the rover disc out of every obstacle disc.

    Args:
        path: (M, 2) polyline.
        obstacles: (N, 3) discs.
        rover_radius: rover disc radius in metres.
        bounds: optional (x_min, y_min, x_max, y_max); the rover centre must stay inside.
        tol: numerical tolerance in metres.
    """
    path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    if path.shape[0] == 0 or not np.all(np.isfinite(path)):
        return False
    if bounds is not None:
        x0, y0, x1, y1 = bounds
        if (
            path[:, 0].min() < x0 - tol
            or path[:, 0].max() > x1 + tol
            or path[:, 1].min() < y0 - tol
            or path[:, 1].max() > y1 + tol
        ):
            return False
    return first_blocked_segment(path, obstacles, rover_radius, tol) < 0


def path_length(path: np.ndarray) -> float:
    """Polyline length in metres."""
    path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    if path.shape[0] < 2:
        return 0.0
    return float(np.sum(np.hypot(*np.diff(path, axis=0).T)))


def ends_in_goal(path: np.ndarray, goal: tuple[float, float], goal_radius: float) -> bool:
    """True if the last vertex of the path lies in the goal disc."""
    path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    if path.shape[0] == 0:
        return False
    return bool(np.hypot(path[-1, 0] - goal[0], path[-1, 1] - goal[1]) <= goal_radius + 1e-9)
