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


def segment_hits_circles(
    a: np.ndarray,
    b: np.ndarray,
    circles: np.ndarray,
    tol: float = 1e-9,
    chunk_elems: int = 1 << 15,
) -> np.ndarray:
    """Which segments enter the interior of at least one circle.

    A segment *hits* circle ``(x, y, R)`` when its distance to the centre is below
    ``R - tol``; a segment that only touches the circle (a tangent) does not hit it. The test
    is exact (closest point of the segment, not sampled) and vectorised over all
    segment-circle pairs in chunks of about `chunk_elems` pairs.

    Args:
        a: (S, 2) segment starts.
        b: (S, 2) segment ends.
        circles: (N, 3) circles ``x, y, R``; for a rover of radius ``rr`` among obstacles,
            pass ``R = r + rr``.
        tol: metres of penetration that are still accepted.
        chunk_elems: pairs evaluated per numpy pass (memory bound).

    Returns:
        (S,) bool array, True where segment s hits some circle.
    """
    a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 2)
    circles = np.asarray(circles, dtype=np.float64).reshape(-1, 3)
    n_seg, n_circ = a.shape[0], circles.shape[0]
    hits = np.zeros(n_seg, dtype=bool)
    if n_seg == 0 or n_circ == 0:
        return hits
    cx, cy = circles[:, 0], circles[:, 1]
    lim = circles[:, 2] - tol
    lim2 = np.where(lim > 0, lim * lim, -1.0)  # a circle of radius <= tol is never hit
    step = max(1, chunk_elems // n_circ)
    for s0 in range(0, n_seg, step):
        s1 = min(n_seg, s0 + step)
        ax, ay = a[s0:s1, 0:1], a[s0:s1, 1:2]
        dx, dy = b[s0:s1, 0:1] - ax, b[s0:s1, 1:2] - ay
        den = dx * dx + dy * dy
        px, py = cx[None, :] - ax, cy[None, :] - ay
        with np.errstate(invalid="ignore", divide="ignore"):
            t = (px * dx + py * dy) / den
        t = np.where(den > 0, np.clip(t, 0.0, 1.0), 0.0)
        ex, ey = px - t * dx, py - t * dy
        hits[s0:s1] = np.any(ex * ex + ey * ey < lim2[None, :], axis=1)
    return hits


def points_in_circles(
    points: np.ndarray, circles: np.ndarray, tol: float = 1e-9, chunk_elems: int = 1 << 15
) -> np.ndarray:
    """Which points lie strictly inside at least one circle (deeper than `tol`).

    Args:
        points: (P, 2) points.
        circles: (N, 3) circles ``x, y, R``.
        tol: metres of penetration that are still accepted.
        chunk_elems: point-circle pairs evaluated per numpy pass (memory bound).

    Returns:
        (P,) bool array.
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    circles = np.asarray(circles, dtype=np.float64).reshape(-1, 3)
    n_pts, n_circ = points.shape[0], circles.shape[0]
    inside = np.zeros(n_pts, dtype=bool)
    if n_pts == 0 or n_circ == 0:
        return inside
    lim = circles[:, 2] - tol
    lim2 = np.where(lim > 0, lim * lim, -1.0)
    step = max(1, chunk_elems // n_circ)
    for s0 in range(0, n_pts, step):
        s1 = min(n_pts, s0 + step)
        dx = points[s0:s1, 0:1] - circles[None, :, 0]
        dy = points[s0:s1, 1:2] - circles[None, :, 1]
        inside[s0:s1] = np.any(dx * dx + dy * dy < lim2[None, :], axis=1)
    return inside


def circumscribed_arc(
    center: tuple[float, float] | np.ndarray,
    radius: float,
    start_angle: float,
    sweep: float,
    max_offset: float,
    max_step: float = np.pi / 4,
) -> np.ndarray:
    """Interior vertices of a polygon circumscribed about a circular arc.

    The arc runs from ``start_angle`` through the signed angle ``sweep`` (radians,
    positive counter-clockwise). The arc is split into ``n`` equal steps ``Δ``; the polygon
    edges are the tangent lines at the ``n + 1`` step angles and its interior vertices are
    their intersections, at the mid-step angles and radius ``radius / cos(Δ / 2)``.
    Preceded by the arc's start point and followed by its end point (both on the circle),
    the polyline never enters the circle (each edge touches it) and stays within
    ``radius / cos(Δ / 2) - radius <= max_offset`` of the arc.

    Args:
        center: (x, y) of the circle.
        radius: circle radius (> 0).
        start_angle: angle of the arc's start point about the centre, radians.
        sweep: signed arc angle, radians.
        max_offset: largest allowed radial excess of the vertices over `radius`, metres.
        max_step: largest step angle Δ, radians (< π).

    Returns:
        (n, 2) interior vertices (empty when ``sweep == 0``).
    """
    theta = abs(float(sweep))
    if theta == 0.0 or radius <= 0.0:
        return np.empty((0, 2))
    max_offset = max(float(max_offset), 1e-12)
    # cos(Δ/2) = radius / (radius + max_offset), in a form that is stable for tiny offsets.
    step = 2.0 * np.arctan(np.sqrt(max_offset * (2.0 * radius + max_offset)) / radius)
    step = min(step, max_step)
    n = max(1, int(np.ceil(theta / step - 1e-12)))
    d = float(sweep) / n
    ang = start_angle + d * (np.arange(n) + 0.5)
    rv = radius / np.cos(0.5 * d)
    return np.column_stack([center[0] + rv * np.cos(ang), center[1] + rv * np.sin(ang)])


def path_is_clear_chunked(
    path: np.ndarray,
    obstacles: np.ndarray,
    rover_radius: float,
    bounds: tuple[float, float, float, float] | None = None,
    chunk: int = 32,
) -> bool:
    """`planners.geometry.path_is_clear`, run chunk by chunk on the nearby discs only.

    Same answer (a segment can only touch a disc that meets the bounding box of its
    chunk grown by the rover radius), without the (segments x obstacles) cost of one
    call on a long path.
    """
    path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    obstacles = np.asarray(obstacles, dtype=np.float64).reshape(-1, 3)
    if path.shape[0] <= 1 or obstacles.shape[0] == 0:
        return path_is_clear(path, obstacles, rover_radius, bounds)
    for a in range(0, path.shape[0] - 1, chunk):
        seg = path[a : a + chunk + 1]
        lo, hi = seg.min(axis=0), seg.max(axis=0)
        dx = np.maximum(np.maximum(lo[0] - obstacles[:, 0], obstacles[:, 0] - hi[0]), 0.0)
        dy = np.maximum(np.maximum(lo[1] - obstacles[:, 1], obstacles[:, 1] - hi[1]), 0.0)
        near = obstacles[np.hypot(dx, dy) <= obstacles[:, 2] + rover_radius + 1e-6]
        if not path_is_clear(seg, near, rover_radius, bounds):
            return False
    return True


def shortcut_path(
    path: np.ndarray, obstacles: np.ndarray, rover_radius: float, window: int | None = 40
) -> np.ndarray:
    """Greedy line-of-sight shortcutting of a clear polyline (post-processing option).

    From each kept vertex, jump to the farthest of the next `window` vertices that it
    sees by a clear straight segment (exact segment-vs-disc test on the obstacles grown
    by the rover radius); the original next vertex is always accepted.

    Args:
        path: (M, 2) clear polyline.
        obstacles: (N, 3) discs.
        rover_radius: rover radius in metres.
        window: how many vertices ahead a jump may reach (None: any).

    Returns:
        (K, 2) polyline, K <= M, same end points.
    """
    path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    m = path.shape[0]
    if m <= 2 or obstacles.shape[0] == 0:
        return path[[0, -1]] if m >= 2 else path
    circles = np.asarray(obstacles, dtype=np.float64).reshape(-1, 3).copy()
    circles[:, 2] += rover_radius
    keep = [0]
    i = 0
    while i < m - 1:
        hi = m - 1 if window is None else min(m - 1, i + window)
        seg = path[i : hi + 1]
        lo_xy, hi_xy = seg.min(axis=0), seg.max(axis=0)
        dx = np.maximum(np.maximum(lo_xy[0] - circles[:, 0], circles[:, 0] - hi_xy[0]), 0.0)
        dy = np.maximum(np.maximum(lo_xy[1] - circles[:, 1], circles[:, 1] - hi_xy[1]), 0.0)
        local = circles[np.hypot(dx, dy) < circles[:, 2]]
        js = np.arange(i + 1, hi + 1)
        ok = ~segment_hits_circles(np.broadcast_to(path[i], (js.size, 2)), path[js], local)
        ok[0] = True
        i = int(js[np.flatnonzero(ok)[-1]])
        keep.append(i)
    return path[keep]
