"""The camera: which obstacles the rover sees, and how well.

Geometry (all modes but "oracle")
---------------------------------
The camera sits at the rover centre and looks along its heading. An obstacle disc of centre
distance ``d`` and radius ``r`` is *in the cone* when

* its nearest point is within range: ``d - r <= range_m``, and
* its angular extent overlaps the field of view: ``|bearing| - asin(min(1, r / d)) <= fov/2``.

It is *seen* when some part of that angular extent (clipped to the field of view) is not
covered by the angular extents of nearer rocks: rocks occlude, craters (depressions) do not.
"Nearer" compares the distance to the surface, ``d - r``.

A detection is reported as (range to centre m, bearing rad counter-clockwise from the
heading, radius m). The paper's camera estimates "the distance and the angle" of objects
of known size; we report the centre so that a detection is the obstacle disc itself.

Modes
-----
* ``virtual``: perfect detection inside the cone (the paper's virtual-detection field tests).
* ``camera``: each seen obstacle is missed with probability ``camera_miss_prob``. Otherwise
  the camera measures what it can see, the range to the obstacle's nearest surface
  ``s = d - r``, with noise ``N(0, (sigma_m + frac * s)^2)``, the bearing with noise
  ``N(0, sigma_bearing^2)``, and the size with a relative error ``N(0, sigma_size^2)``
  (radius clipped to >= 1 cm); the reported range to the centre is the measured surface
  range plus the estimated radius. So the near edge of a large crater is located as well
  as a small rock, while its far extent is uncertain. No false positives.
* ``wide``: ``virtual`` with an 8 m, 360 deg preset.
* ``oracle``: every obstacle of the map, no occlusion, no noise (for offline use).
"""

from __future__ import annotations

import math

import numpy as np

TWO_PI = 2.0 * math.pi


def wrap_angle(a: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (a + math.pi) % TWO_PI - math.pi


def _subtract(intervals: list[tuple[float, float]], lo: float, hi: float) -> bool:
    """True if [lo, hi] is not entirely covered by the union of `intervals`."""
    if hi - lo <= 1e-12:
        return False
    uncovered_from = lo
    for a, b in sorted(intervals):
        if a > uncovered_from + 1e-12:
            return True
        if b > uncovered_from:
            uncovered_from = b
        if uncovered_from >= hi - 1e-12:
            return False
    return uncovered_from < hi - 1e-12


def visible_obstacles(
    obstacles: np.ndarray,
    occludes: np.ndarray,
    candidates: list[int],
    pose: tuple[float, float, float],
    range_m: float,
    fov_rad: float,
) -> list[tuple[int, float, float]]:
    """Obstacles seen from `pose` among `candidates`, with their true range and bearing.

    Args:
        obstacles: (N, 3) discs x_m, y_m, radius_m.
        occludes: (N,) bool, True for obstacles that hide what is behind them (rocks).
        candidates: indices to consider (any superset of the obstacles within range).
        pose: camera pose (x_m, y_m, heading_rad).
        range_m: detection range measured to the obstacle surface.
        fov_rad: full field of view (<= 2 pi).

    Returns:
        (index, range to centre m, bearing rad) for every seen obstacle, nearest surface first.
    """
    x, y, th = pose
    half = 0.5 * fov_rad
    full_circle = fov_rad >= TWO_PI - 1e-9
    cands = []
    for i in candidates:
        ox, oy, r = obstacles[i]
        dx, dy = ox - x, oy - y
        d = math.hypot(dx, dy)
        surface = d - r
        if surface > range_m:
            continue
        bearing = wrap_angle(math.atan2(dy, dx) - th)
        half_width = math.pi if d <= r else math.asin(r / d)
        if not full_circle and abs(bearing) - half_width > half:
            continue
        cands.append((surface, int(i), d, bearing, half_width))
    if not cands:
        return []
    cands.sort()
    covered: list[tuple[float, float]] = []
    seen = []
    for _, i, d, bearing, half_width in cands:
        lo, hi = bearing - half_width, bearing + half_width
        if full_circle:
            # Work on the unwrapped circle: split intervals that cross +-pi.
            pieces = _split_wrapped(lo, hi)
        else:
            pieces = [(max(lo, -half), min(hi, half))]
        if any(_subtract(covered, a, b) for a, b in pieces):
            seen.append((i, d, bearing))
        if occludes[i]:
            covered.extend(pieces)
    return seen


def _split_wrapped(lo: float, hi: float) -> list[tuple[float, float]]:
    if hi - lo >= TWO_PI:
        return [(-math.pi, math.pi)]
    if lo < -math.pi:
        return [(-math.pi, hi), (lo + TWO_PI, math.pi)]
    if hi > math.pi:
        return [(lo, math.pi), (-math.pi, hi - TWO_PI)]
    return [(lo, hi)]


class CameraNoise:
    """Measurement noise and misses of the "camera" mode (see the module docstring).

    Args:
        range_sigma_m: constant part of the range noise std (m).
        range_sigma_frac: range noise std per metre of range.
        bearing_sigma_rad: bearing noise std (rad).
        radius_sigma_frac: relative std of the radius estimate.
        miss_prob: probability of missing a seen obstacle.
    """

    def __init__(
        self,
        range_sigma_m: float,
        range_sigma_frac: float,
        bearing_sigma_rad: float,
        radius_sigma_frac: float,
        miss_prob: float,
    ) -> None:
        self.range_sigma_m = range_sigma_m
        self.range_sigma_frac = range_sigma_frac
        self.bearing_sigma_rad = bearing_sigma_rad
        self.radius_sigma_frac = radius_sigma_frac
        self.miss_prob = miss_prob

    def measure(
        self,
        rng: np.random.Generator,
        seen: list[tuple[int, float, float]],
        radii: np.ndarray,
    ) -> list[tuple[int, float, float, float]]:
        """Noisy (index, range_m, bearing_rad, radius_m) of the obstacles not missed."""
        if not seen:
            return []
        n = len(seen)
        u = rng.random(n)
        z = rng.standard_normal((n, 3))
        out = []
        for k, (i, d, bearing) in enumerate(seen):
            if u[k] < self.miss_prob:
                continue
            r_true = float(radii[i])
            surface = max(0.0, d - r_true)
            surface += (self.range_sigma_m + self.range_sigma_frac * surface) * z[k, 0]
            b = wrap_angle(bearing + self.bearing_sigma_rad * z[k, 1])
            r = max(0.01, r_true * (1.0 + self.radius_sigma_frac * z[k, 2]))
            out.append((i, max(0.0, surface) + r, b, r))
        return out
