"""Terrain generators: the lunar rock/crater size model and the scenario maps.

Source: Manteaux, Rodríguez-Martínez, Rajan, "RAPF: Efficient path planning for lunar
microrovers" (``/work/shared/paper``), sections "Virtual environment" (eqs. 16-17,
Table II) and "Field validation".

Size model (Golombek 1997, paper eqs. 16-17)
--------------------------------------------
The fraction of the surface covered by rocks of diameter larger than ``D`` is

    F(D) = k exp(-q D)                                   (eq. 16)

with ``k = 0.02`` and ``q = 1.6 /m`` for the LZ landing site. Its area density is
``-dF/dD = k q exp(-q D)``; dividing by the area of one rock, ``pi D^2 / 4``, gives the
number density ``n(D) = (4 k q / pi) exp(-q D) / D^2`` and the cumulative number

    N(D) = (4 k q / pi) [exp(-q D) / D - q E1(q D)]       (eq. 17)

(see `cumulative_number_per_m2` for the sign of the exponential integral). Rocks with
``D >= D_CRIT_M = 0.065 m`` are obstacles for the rover (paper: 35 mm high). Note that
``F(D_CRIT_M) = 0.02 exp(-0.104) = 1.80 %``, the rock coverage the paper uses, while the
untruncated law puts ``N(D_CRIT_M) * 400 m^2 ~ 179`` obstacle rocks in the 20 x 20 m
placement square, more than any scenario of Table II.

Scenarios A, B, C (paper Table II)
----------------------------------
30 x 30 m map, bounds ``(0, 0, 30, 30)``; obstacles fully inside ``[5, 25]^2``; rocks +
craters 42 + 38 (A), 88 + 32 (B), 137 + 24 (C). Rocks cover exactly 1.8 % and craters
exactly 11 % of the 400 m^2 placement square in every map. (The paper first says craters
cover 15 %, then, a few lines later, ``A_crater = 11 %``; 11 % is used here.) Start ``(2, 2)`` facing ``pi/4``, goal disc centre ``(28, 28)``, radius
0.5 m.

Counts and coverages together are not one Golombek law (the law gives ~179 rocks for
1.8 %), so each scenario and kind gets its own law of the same shape:

1. *Law.* Number density ``n(D) ∝ exp(-q D) / D^2`` on ``[d_min, d_max]``: rocks
   ``[0.065, 3.0] m`` (``d_min = D_CRIT_M``), craters ``[0.3, 5.0] m``.
2. *Shape parameter.* ``q`` is solved (regula falsi, once per law, cached) so that
   ``count * E[pi D^2 / 4]`` equals the coverage area. Resulting ``q`` [1/m]: rocks
   A -0.086, B 0.566, C 1.121; craters A 0.010, B -0.086, C -0.236. A negative ``q``
   means the count is small for the coverage; every value satisfies ``q > -2 / d_max``,
   so the number density still decreases with ``D`` over the whole range.
3. *Draw.* Inverse CDF in ``u = 1 / D``, where the density is ``∝ exp(-q / u)``, from a
   2049-node table built at import (``E[D^2]`` of step 2 is exact for this table).
4. *Exact coverage.* All diameters of one kind are multiplied by one factor ``s``;
   diameters that would leave ``[d_min, d_max]`` are clamped to the bound, and ``s`` is
   solved on the clamped set, so that ``sum(pi d^2 / 4)`` equals the coverage area to
   rounding (~1e-15 relative) and every rock stays ``>= 0.065 m``. ``s`` is stored in
   ``Field.meta``.
5. *Placement.* Largest disc first, by rejection sampling: 16 uniform candidates per disc,
   vectorised, the first that overlaps no placed disc is kept. Obstacles never overlap,
   so the coverage is the truly covered area. A scenario C map takes ~2 ms.

Solvability: the 5 m band between ``[5, 25]^2`` and the map edge holds no obstacle and
contains start and goal, so the path (2, 2) -> (2, 28) -> (28, 28) is clear for any rover
narrower than 4 m, in every map.

Field testbed ("field", paper section "Field validation")
---------------------------------------------------------
A 3 x 4 m sandy field, bounds ``(0, 0, 3, 4)``, origin at its bottom-left corner. Between
8 and 16 obstacles (uniform integer draw, or fixed by ``n_obstacles_range`` / ``n_rocks``
and ``n_craters``), ``round(n / 4)`` of them craters. Sizes come from the paper's law
(``q = 1.6 /m``) truncated to rock radii 0.05-0.20 m and crater radii 0.15-0.35 m. Start
``(0.5, 0.5)`` facing the goal, goal ``(2.5, 3.5)`` with radius 0.25 m.

Reachability guarantee: every obstacle keeps at least ``min_gap_m = 0.45 m`` of free
ground to every other obstacle and to every wall, and at least ``clear_radius_m = 0.6 m``
to the start and goal points. The rover centre (radius 0.20 m) may go anywhere in the map
shrunk by 0.20 m outside the obstacles grown by 0.20 m. The grown discs are pairwise
disjoint (>= 0.05 m apart) and lie strictly inside the shrunk map (>= 0.25 m from its
edges), and a rectangle minus such discs is connected; start and goal are in it (0.6 m >
0.20 m from obstacles, 0.5 m from the walls). So a 0.20 m rover can always drive from start
to goal (also checked by a flood fill in the tests).

Placement: random centres, then projection of all violated constraints (over-relaxed
Jacobi sweeps, vectorised). With the law's sizes 16 such obstacles rarely fit in 3 x 4 m
(their gap-inflated discs would fill ~75 % of the usable area), so when an attempt fails
the radii are shrunk toward the low end of their range (``r_min + lam (r - r_min)``,
``lam`` = 1, 0.75, 0.5, 0.25, 0; stored as ``meta["size_shrink"]``) and placement is
retried. Layouts with 8-10 obstacles almost always keep the drawn sizes.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, Literal

import numpy as np

from lunar_nav_env.field import CRATER, KINDS, ROCK, Field, validate_field_arrays

__all__ = [
    "D_CRIT_M",
    "GOLOMBEK_K",
    "GOLOMBEK_Q_PER_M",
    "SCENARIOS",
    "ScenarioSpec",
    "SizeLaw",
    "cumulative_area_fraction",
    "cumulative_number_per_m2",
    "exp1",
    "field_from_options",
    "make_field",
]

GOLOMBEK_K = 0.02
"""Rock abundance k of eq. 16 for the LZ site (paper)."""
GOLOMBEK_Q_PER_M = 1.6
"""Coefficient q of eq. 16 for the LZ site [1/m] (paper)."""
D_CRIT_M = 0.065
"""Smallest rock diameter that is an obstacle for the rover [m] (paper: 6.5 cm)."""

_EULER_GAMMA = 0.57721566490153286061
_TABLE_NODES = 2049
_PLACEMENT_BATCH = 16
_PLACEMENT_MAX_BATCHES = 2000
_GAP_MARGIN_M = 1e-6  # spaced layouts keep every gap >= the nominal gap + this margin


# --------------------------------------------------------------------------- size model


def exp1(z: float | np.ndarray) -> float | np.ndarray:
    """Exponential integral ``E1(z) = ∫_z^∞ exp(-t) / t dt`` for real ``z > 0``.

    Power series ``-γ - ln z - Σ (-z)^k / (k k!)`` for ``z <= 1``, and the continued
    fraction of Numerical Recipes (``expint``, evaluated by the modified Lentz method) for
    ``z > 1``; relative error ~2e-14 on ``[1e-4, 50]`` (against ``scipy.special.exp1``).
    ``E1(z) = -Ei(-z)``.

    Args:
        z: positive real argument(s).

    Returns:
        E1(z), a float for scalar input, else an array of z's shape.

    Raises:
        ValueError: if any ``z`` is not a finite positive number.
    """
    za = np.asarray(z, dtype=np.float64)
    if not np.all(np.isfinite(za)) or np.any(za <= 0):
        raise ValueError(f"exp1 needs finite z > 0, got {z!r}")
    flat = za.reshape(-1)
    out = np.empty_like(flat)
    small = flat <= 1.0
    if np.any(small):
        zs = flat[small]
        term = -zs
        acc = term.copy()
        for k in range(2, 30):
            term = term * (-zs / k)
            acc += term / k
        out[small] = -_EULER_GAMMA - np.log(zs) - acc
    if not np.all(small):
        zl = flat[~small]
        tiny = 1e-300
        b = zl + 1.0
        c = np.full_like(zl, 1.0 / tiny)
        d = 1.0 / b
        h = d.copy()
        for i in range(1, 80):
            an = -float(i * i)
            b = b + 2.0
            d = 1.0 / (an * d + b)
            c = b + an / c
            h *= c * d
        out[~small] = h * np.exp(-zl)
    if za.ndim == 0:
        return float(out[0])
    return out.reshape(za.shape)


def cumulative_area_fraction(
    d_m: float | np.ndarray, k: float = GOLOMBEK_K, q_per_m: float = GOLOMBEK_Q_PER_M
) -> float | np.ndarray:
    """Fraction of the surface covered by rocks wider than ``d_m``: ``F(D) = k exp(-q D)``.

    Paper eq. 16 (Golombek 1997).

    Args:
        d_m: rock diameter(s) D [m], >= 0.
        k: rock abundance (fraction of area covered by all rocks).
        q_per_m: decay coefficient q [1/m].

    Returns:
        F(D), dimensionless, same shape as ``d_m``.
    """
    d = np.asarray(d_m, dtype=np.float64)
    out = k * np.exp(-q_per_m * d)
    return float(out) if out.ndim == 0 else out


def cumulative_number_per_m2(
    d_m: float | np.ndarray, k: float = GOLOMBEK_K, q_per_m: float = GOLOMBEK_Q_PER_M
) -> float | np.ndarray:
    """Number of rocks wider than ``d_m`` per square metre, N(D) (paper eq. 17).

    Derived from eq. 16: the rocks with diameters in ``[x, x + dx]`` cover
    ``-dF = n(x) (pi x^2 / 4) dx``, so ``n(x) = (4 k q / pi) exp(-q x) / x^2`` and

        N(D) = ∫_D^∞ n(x) dx = (4 k q / pi) [exp(-q D) / D - q E1(q D)],

    with ``E1(z) = -Ei(-z)``. The paper prints ``... - q Ei(-q D)``; with the standard
    ``Ei`` (``scipy.special.expi``) that sign is wrong: the correct form is
    ``+ q Ei(-q D)`` (the printed one is not ``-∫ n`` and does not vanish as D -> ∞).

    Args:
        d_m: rock diameter(s) D [m], > 0.
        k: rock abundance of eq. 16.
        q_per_m: coefficient q of eq. 16 [1/m], > 0.

    Returns:
        N(D) [1/m^2], same shape as ``d_m``.

    Raises:
        ValueError: if ``d_m <= 0`` or ``q_per_m <= 0``.
    """
    d = np.asarray(d_m, dtype=np.float64)
    if not np.all(np.isfinite(d)) or np.any(d <= 0):
        raise ValueError(f"d_m must be finite and > 0, got {d_m!r}")
    if not q_per_m > 0:
        raise ValueError(f"q_per_m must be > 0, got {q_per_m!r}")
    x = q_per_m * d
    out = (4.0 * k * q_per_m / math.pi) * (np.exp(-x) / d - q_per_m * np.asarray(exp1(x)))
    return float(out) if out.ndim == 0 else out


def _build_table(d_min_m: float, d_max_m: float, q_per_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Inverse-CDF table of ``n(D) ∝ exp(-q D) / D^2`` on [d_min, d_max], in u = 1/D.

    In u the density is ``∝ exp(-q / u)`` (because ``dD / D^2 = -du``). The CDF is the
    cumulative trapezoid rule on a uniform u grid; sampling interpolates it linearly, i.e.
    the sampled density is piecewise constant in u.

    Returns:
        (u_grid [1/m], cdf), read-only arrays of ``_TABLE_NODES`` entries.
    """
    u = np.linspace(1.0 / d_max_m, 1.0 / d_min_m, _TABLE_NODES)
    expo = -q_per_m / u
    w = np.exp(expo - expo.max())
    cdf = np.concatenate(([0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(u))))
    cdf /= cdf[-1]
    u.setflags(write=False)
    cdf.setflags(write=False)
    return u, cdf


_size_table = lru_cache(maxsize=64)(_build_table)


def _table_mean_d2(d_min_m: float, d_max_m: float, q_per_m: float, cached: bool = True) -> float:
    """E[D^2] under the sampling table: each u-cell is uniform, so E[1/u^2] = 1/(u_a u_b)."""
    u, cdf = (_size_table if cached else _build_table)(d_min_m, d_max_m, q_per_m)
    return float(np.sum(np.diff(cdf) / (u[1:] * u[:-1])))


@lru_cache(maxsize=64)
def _solve_q(d_min_m: float, d_max_m: float, mean_d2_m2: float) -> float:
    """The q whose truncated law has E[D^2] = ``mean_d2_m2``.

    E[D^2] falls monotonically with q; the root is bracketed, then found by the Illinois
    (modified regula falsi) method. Targets outside the reachable range give the bracket end
    (|q| = 1e4 /m); the exact rescaling of the drawn sizes absorbs the difference.
    """

    def f(q: float) -> float:
        return _table_mean_d2(d_min_m, d_max_m, q, cached=False) / mean_d2_m2 - 1.0

    a, b = -1.0, 1.0
    fa, fb = f(a), f(b)
    while fa < 0 and a > -1e4:
        a, b, fb = 4.0 * a, a, fa
        fa = f(a)
    while fb > 0 and b < 1e4:
        a, b, fa = b, 4.0 * b, fb
        fb = f(b)
    if fa <= 0:
        return a
    if fb >= 0:
        return b
    side = 0
    for _ in range(200):
        c = (a * fb - b * fa) / (fb - fa)
        fc = f(c)
        if abs(fc) < 1e-13 or b - a < 1e-12:
            return c
        if fc > 0:
            a, fa = c, fc
            if side == 1:
                fb *= 0.5
            side = 1
        else:
            b, fb = c, fc
            if side == -1:
                fa *= 0.5
            side = -1
    return c


@dataclass(frozen=True)
class SizeLaw:
    """Golombek-shaped size law: number density ``∝ exp(-q D) / D^2`` on [d_min, d_max].

    With ``q = 1.6 /m`` it is the paper's law (eqs. 16-17) truncated to the range.

    Attributes:
        d_min_m: smallest diameter [m].
        d_max_m: largest diameter [m].
        q_per_m: shape coefficient q [1/m] (may be negative, see the module docstring).
    """

    d_min_m: float
    d_max_m: float
    q_per_m: float

    def __post_init__(self) -> None:
        if not (np.isfinite(self.d_max_m) and 0 < self.d_min_m < self.d_max_m):
            raise ValueError(f"need 0 < d_min_m < d_max_m, got {self.d_min_m}, {self.d_max_m}")
        if not np.isfinite(self.q_per_m):
            raise ValueError(f"q_per_m must be finite, got {self.q_per_m!r}")

    def mean_area_m2(self) -> float:
        """Expected area ``E[pi D^2 / 4]`` of one disc under the sampling table [m^2]."""
        return math.pi / 4.0 * _table_mean_d2(self.d_min_m, self.d_max_m, self.q_per_m)

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """Draw ``n`` diameters [m] by inverse CDF (``n`` uniforms from ``rng``)."""
        u, cdf = _size_table(self.d_min_m, self.d_max_m, self.q_per_m)
        d = 1.0 / np.interp(rng.random(n), cdf, u)
        return np.clip(d, self.d_min_m, self.d_max_m)


# --------------------------------------------------------------------------- scenarios


@dataclass(frozen=True)
class ScenarioSpec:
    """Everything that defines a family of generated maps.

    Attributes:
        name: scenario key ("A", "B", "C", "field").
        layout: ``"coverage"`` (fixed counts, exact coverage, non-overlapping discs) or
            ``"spaced"`` (field testbed: drawn count, minimum gaps, clear start/goal).
        n_rocks: number of rocks; ``None`` in a spaced layout means drawn.
        n_craters: number of craters; ``None`` in a spaced layout means drawn.
        rock_coverage: fraction of the placement area covered by rocks (coverage layout).
        crater_coverage: fraction of the placement area covered by craters.
        placement_area: (x_min, y_min, x_max, y_max) [m]; every disc lies fully inside.
        bounds: (x_min, y_min, x_max, y_max) of the map [m].
        start: (x_m, y_m, heading_rad) of the rover at reset.
        goal: (x_m, y_m) centre of the goal disc.
        goal_radius_m: radius of the goal disc [m].
        rock_d_min_m: smallest rock diameter [m].
        rock_d_max_m: largest rock diameter [m].
        crater_d_min_m: smallest crater diameter [m].
        crater_d_max_m: largest crater diameter [m].
        rock_q_per_m: q of the rock size law [1/m]; ``None``: solved from count/coverage.
        crater_q_per_m: q of the crater size law [1/m]; ``None``: solved.
        n_obstacles_range: (min, max) total count drawn uniformly (spaced layout).
        crater_fraction: share of craters in a drawn total (spaced layout).
        min_gap_m: free ground kept between obstacles and to the walls (spaced layout).
        clear_radius_m: free ground kept around the start and goal points (spaced layout).
    """

    name: str
    layout: Literal["coverage", "spaced"]
    n_rocks: int | None
    n_craters: int | None
    rock_coverage: float | None
    crater_coverage: float | None
    placement_area: tuple[float, float, float, float]
    bounds: tuple[float, float, float, float]
    start: tuple[float, float, float]
    goal: tuple[float, float]
    goal_radius_m: float
    rock_d_min_m: float
    rock_d_max_m: float
    crater_d_min_m: float
    crater_d_max_m: float
    rock_q_per_m: float | None = None
    crater_q_per_m: float | None = None
    n_obstacles_range: tuple[int, int] | None = None
    crater_fraction: float = 0.25
    min_gap_m: float = 0.0
    clear_radius_m: float = 0.0

    def __post_init__(self) -> None:
        for key, length in (("placement_area", 4), ("bounds", 4), ("start", 3), ("goal", 2)):
            value = _float_tuple(getattr(self, key), key)
            if key == "start" and len(value) == 2:
                value = (*value, 0.0)
            if len(value) != length:
                raise ValueError(f"{key} must have {length} entries, got {value}")
            object.__setattr__(self, key, value)
        if self.n_obstacles_range is not None:
            rng_ = tuple(self.n_obstacles_range)
            if len(rng_) != 2 or not all(_is_int(v) for v in rng_):
                raise ValueError(f"n_obstacles_range must be two ints, got {rng_}")
            object.__setattr__(self, "n_obstacles_range", (int(rng_[0]), int(rng_[1])))
        self._validate()

    @property
    def placement_area_m2(self) -> float:
        x0, y0, x1, y1 = self.placement_area
        return (x1 - x0) * (y1 - y0)

    def size_law(self, kind: str) -> SizeLaw:
        """The size law of ``kind`` ("rock" or "crater"); solves q when it is ``None``."""
        if kind == ROCK:
            d_min, d_max, q = self.rock_d_min_m, self.rock_d_max_m, self.rock_q_per_m
            n, cov = self.n_rocks, self.rock_coverage
        elif kind == CRATER:
            d_min, d_max, q = self.crater_d_min_m, self.crater_d_max_m, self.crater_q_per_m
            n, cov = self.n_craters, self.crater_coverage
        else:
            raise ValueError(f"unknown obstacle kind {kind!r}; use 'rock' or 'crater'")
        if q is None:
            if not n or cov is None:
                raise ValueError(f"{kind}_q_per_m is None and there is no count/coverage")
            q = _solve_q(
                float(d_min), float(d_max), float(cov * self.placement_area_m2 / n * 4 / math.pi)
            )
        return SizeLaw(float(d_min), float(d_max), float(q))

    def _validate(self) -> None:
        if self.layout not in ("coverage", "spaced"):
            raise ValueError(f"layout must be 'coverage' or 'spaced', got {self.layout!r}")
        for key in ("rock", "crater"):
            lo, hi = getattr(self, f"{key}_d_min_m"), getattr(self, f"{key}_d_max_m")
            if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo < hi):
                raise ValueError(f"need 0 < {key}_d_min_m < {key}_d_max_m, got {lo}, {hi}")
            q = getattr(self, f"{key}_q_per_m")
            if q is not None and not np.isfinite(q):
                raise ValueError(f"{key}_q_per_m must be finite or None, got {q!r}")
        px0, py0, px1, py1 = self.placement_area
        bx0, by0, bx1, by1 = self.bounds
        if not (px1 > px0 and py1 > py0):
            raise ValueError(f"placement_area must have positive extent, got {self.placement_area}")
        if not (bx0 <= px0 and by0 <= py0 and px1 <= bx1 and py1 <= by1):
            raise ValueError(
                f"placement_area {self.placement_area} must lie inside bounds {self.bounds}"
            )
        if not (np.isfinite(self.goal_radius_m) and self.goal_radius_m > 0):
            raise ValueError(f"goal_radius_m must be > 0, got {self.goal_radius_m!r}")
        for key in ("min_gap_m", "clear_radius_m"):
            v = getattr(self, key)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"{key} must be >= 0, got {v!r}")
        if not (0.0 <= self.crater_fraction <= 1.0):
            raise ValueError(f"crater_fraction must be in [0, 1], got {self.crater_fraction!r}")
        counts = {"n_rocks": self.n_rocks, "n_craters": self.n_craters}
        for key, v in counts.items():
            if v is not None and not (_is_int(v) and v >= 0):
                raise ValueError(f"{key} must be a non-negative int, got {v!r}")
        extent = min(px1 - px0, py1 - py0)
        if self.layout == "coverage":
            for kind in ("rock", "crater"):
                n = counts[f"n_{kind}s"]
                cov = getattr(self, f"{kind}_coverage")
                if n is None or cov is None:
                    raise ValueError(f"coverage layout needs n_{kind}s and {kind}_coverage")
                if not (np.isfinite(cov) and 0.0 <= cov < 1.0):
                    raise ValueError(f"{kind}_coverage must be in [0, 1), got {cov!r}")
                d_min, d_max = getattr(self, f"{kind}_d_min_m"), getattr(self, f"{kind}_d_max_m")
                area = cov * self.placement_area_m2
                lo_area, hi_area = n * math.pi / 4 * d_min**2, n * math.pi / 4 * d_max**2
                if n == 0 and cov != 0:
                    raise ValueError(f"{kind}_coverage={cov} needs n_{kind}s > 0")
                if n > 0 and not (lo_area < area < hi_area):
                    raise ValueError(
                        f"{kind}_coverage={cov} ({area:.4g} m^2) is unreachable with "
                        f"n_{kind}s={n} discs of diameter in [{d_min}, {d_max}] m "
                        f"({lo_area:.4g} to {hi_area:.4g} m^2)"
                    )
                if d_max >= extent:
                    raise ValueError(f"{kind}_d_max_m={d_max} does not fit the placement area")
        else:
            if (self.n_rocks is None) != (self.n_craters is None):
                raise ValueError("spaced layout: give both n_rocks and n_craters, or neither")
            if self.n_rocks is None:
                if self.n_obstacles_range is None:
                    raise ValueError("spaced layout needs n_obstacles_range or n_rocks/n_craters")
                lo, hi = self.n_obstacles_range
                if not 0 <= lo <= hi:
                    raise ValueError(f"n_obstacles_range must be 0 <= min <= max, got {(lo, hi)}")
            for kind in ("rock", "crater"):
                if getattr(self, f"{kind}_q_per_m") is None:
                    raise ValueError(f"spaced layout needs a {kind}_q_per_m")
            biggest = max(self.rock_d_max_m, self.crater_d_max_m) + 2 * self.min_gap_m
            if biggest >= extent:
                raise ValueError(
                    f"the largest disc plus two gaps ({biggest} m) does not fit the placement area"
                )


def _is_int(v: Any) -> bool:
    return isinstance(v, (int, np.integer)) and not isinstance(v, bool)


def _float_tuple(value: Any, key: str) -> tuple[float, ...]:
    try:
        arr = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{key} must be a sequence of numbers, got {value!r}") from exc
    return tuple(float(v) for v in arr)


_SIM_COMMON: dict[str, Any] = {
    "layout": "coverage",
    "rock_coverage": 0.018,
    "crater_coverage": 0.11,
    "placement_area": (5.0, 5.0, 25.0, 25.0),
    "bounds": (0.0, 0.0, 30.0, 30.0),
    "start": (2.0, 2.0, math.pi / 4),
    "goal": (28.0, 28.0),
    "goal_radius_m": 0.5,
    "rock_d_min_m": D_CRIT_M,
    "rock_d_max_m": 3.0,
    "crater_d_min_m": 0.3,
    "crater_d_max_m": 5.0,
}

SCENARIOS: dict[str, ScenarioSpec] = {
    "A": ScenarioSpec(name="A", n_rocks=42, n_craters=38, **_SIM_COMMON),
    "B": ScenarioSpec(name="B", n_rocks=88, n_craters=32, **_SIM_COMMON),
    "C": ScenarioSpec(name="C", n_rocks=137, n_craters=24, **_SIM_COMMON),
    "field": ScenarioSpec(
        name="field",
        layout="spaced",
        n_rocks=None,
        n_craters=None,
        rock_coverage=None,
        crater_coverage=None,
        placement_area=(0.0, 0.0, 3.0, 4.0),
        bounds=(0.0, 0.0, 3.0, 4.0),
        start=(0.5, 0.5, math.atan2(3.0, 2.0)),
        goal=(2.5, 3.5),
        goal_radius_m=0.25,
        rock_d_min_m=0.10,
        rock_d_max_m=0.40,
        crater_d_min_m=0.30,
        crater_d_max_m=0.70,
        rock_q_per_m=GOLOMBEK_Q_PER_M,
        crater_q_per_m=GOLOMBEK_Q_PER_M,
        n_obstacles_range=(8, 16),
        crater_fraction=0.25,
        min_gap_m=0.45,
        clear_radius_m=0.6,
    ),
}
"""The paper's scenarios A, B, C (Table II) and the field testbed."""

# Build the size tables of the built-in scenarios once, at import (a few milliseconds).
for _spec in SCENARIOS.values():
    _spec.size_law(ROCK)
    _spec.size_law(CRATER)
del _spec


# --------------------------------------------------------------------------- generation


def make_field(scenario: str, rng: np.random.Generator, **overrides: Any) -> Field:
    """Generate one map of ``scenario``, drawing everything from ``rng``.

    Args:
        scenario: a key of `SCENARIOS` ("A", "B", "C", "field").
        rng: the only source of randomness; the same state gives the same field bit for bit.
        **overrides: `ScenarioSpec` fields to change (e.g. ``n_rocks=10``), except ``name``
            and ``layout``.

    Returns:
        A `Field` named ``scenario``; ``meta`` holds the counts, coverages, size-law
        parameters and the rescale (coverage layout) or shrink (spaced layout) factors.

    Raises:
        ValueError: unknown scenario, unknown or invalid override.
        RuntimeError: the obstacles could not be placed (only with extreme overrides).
    """
    if scenario not in SCENARIOS:
        raise ValueError(f"unknown scenario {scenario!r}; choose from {sorted(SCENARIOS)}")
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    spec = SCENARIOS[scenario]
    if overrides:
        allowed = {f.name for f in dataclasses.fields(ScenarioSpec)} - {"name", "layout"}
        unknown = sorted(set(overrides) - allowed)
        if unknown:
            raise ValueError(f"unknown override(s) {unknown} for scenario {scenario!r}")
        spec = dataclasses.replace(spec, **overrides)
    if spec.layout == "coverage":
        return _make_coverage_field(spec, rng)
    return _make_spaced_field(spec, rng)


def _exact_coverage_diameters(
    d: np.ndarray, target_sum_d2: float, d_min: float, d_max: float
) -> tuple[np.ndarray, float]:
    """Scale ``d`` by one factor s, clamping to [d_min, d_max], so that sum(d^2) is exact.

    ``g(s) = sum(clip(s d, d_min, d_max)^2)`` is continuous and non-decreasing; it is
    evaluated at its breakpoints ``d_min / d_i`` and ``d_max / d_i``, the bracketing
    interval fixes which diameters are clamped, and s is solved on the rest.

    Returns:
        (diameters in the input order, s).
    """
    n = d.size
    ds = np.sort(d)
    cs = np.concatenate(([0.0], np.cumsum(ds * ds)))
    b = np.sort(np.concatenate((d_min / ds, d_max / ds)))
    n_lo = np.searchsorted(ds, d_min / b, side="left")  # s d_i < d_min
    n_mid_end = np.searchsorted(ds, d_max / b, side="right")  # s d_i <= d_max
    g = n_lo * d_min**2 + (n - n_mid_end) * d_max**2 + b * b * (cs[n_mid_end] - cs[n_lo])
    j = int(np.searchsorted(g, target_sum_d2, side="right")) - 1
    j = min(max(j, 0), b.size - 2)
    s_test = 0.5 * (b[j] + b[j + 1])
    lo_mask = s_test * d < d_min
    hi_mask = s_test * d > d_max
    mid = ~(lo_mask | hi_mask)
    rest = target_sum_d2 - lo_mask.sum() * d_min**2 - hi_mask.sum() * d_max**2
    s = math.sqrt(rest / float(np.sum(d[mid] ** 2)))
    out = np.where(lo_mask, d_min, np.where(hi_mask, d_max, np.clip(s * d, d_min, d_max)))
    return out, s


def _place_disjoint(
    rng: np.random.Generator, radii_desc: np.ndarray, area: tuple[float, float, float, float]
) -> np.ndarray:
    """Centres for discs (radii sorted decreasing), each inside ``area``, none overlapping.

    Random sequential placement: per disc a batch of uniform candidates is drawn and the
    first that clears every placed disc is kept (uniform over the free region).
    """
    n = radii_desc.size
    x0, y0, x1, y1 = area
    span_x = (x1 - x0) - 2.0 * radii_desc
    span_y = (y1 - y0) - 2.0 * radii_desc
    u = rng.random((2, n, _PLACEMENT_BATCH))
    cand = (x0 + radii_desc[:, None] + u[0] * span_x[:, None]) + 1j * (
        y0 + radii_desc[:, None] + u[1] * span_y[:, None]
    )
    placed = np.empty(n, dtype=np.complex128)
    for k in range(n):
        c = cand[k]
        need = radii_desc[k] + radii_desc[:k]
        for _ in range(_PLACEMENT_MAX_BATCHES):
            ok = (np.abs(c[:, None] - placed[:k]) >= need).all(axis=1)
            j = int(ok.argmax())
            if ok[j]:
                placed[k] = c[j]
                break
            v = rng.random((2, _PLACEMENT_BATCH))
            c = (x0 + radii_desc[k] + v[0] * span_x[k]) + 1j * (
                y0 + radii_desc[k] + v[1] * span_y[k]
            )
        else:
            raise RuntimeError(
                f"could not place disc {k} (radius {radii_desc[k]:.3f} m) without overlap; "
                "the requested coverage is too dense"
            )
    return np.column_stack((placed.real, placed.imag, radii_desc))


def _make_coverage_field(spec: ScenarioSpec, rng: np.random.Generator) -> Field:
    area_m2 = spec.placement_area_m2
    parts = []
    meta: dict[str, Any] = {"placement_area": spec.placement_area}
    for kind, n, cov in (
        (ROCK, spec.n_rocks, spec.rock_coverage),
        (CRATER, spec.n_craters, spec.crater_coverage),
    ):
        assert n is not None and cov is not None
        if n == 0:
            parts.append(np.empty(0))
            meta[f"{kind}_scale"] = 1.0
            continue
        law = spec.size_law(kind)
        d_raw = law.sample(rng, n)
        d, s = _exact_coverage_diameters(
            d_raw, 4.0 * cov * area_m2 / math.pi, law.d_min_m, law.d_max_m
        )
        parts.append(np.sort(d)[::-1] / 2.0)
        meta[f"{kind}_q_per_m"] = law.q_per_m
        meta[f"{kind}_scale"] = s
    radii = np.concatenate(parts)
    kinds = np.array([ROCK] * parts[0].size + [CRATER] * parts[1].size)
    order = np.argsort(-radii, kind="stable")
    discs = np.empty((radii.size, 3))
    discs[order] = _place_disjoint(rng, radii[order], spec.placement_area)
    for kind, mask in ((ROCK, kinds == ROCK), (CRATER, kinds == CRATER)):
        meta[f"{kind}_coverage"] = float(np.sum(math.pi * discs[mask, 2] ** 2) / area_m2)
        meta[f"n_{kind}s"] = int(mask.sum())
    field = Field(
        discs, kinds, spec.bounds, spec.start, spec.goal, spec.goal_radius_m, spec.name, meta
    )
    field.validate()
    return field


def _relax_spaced(
    rng: np.random.Generator,
    r: np.ndarray,
    area: tuple[float, float, float, float],
    gap: float,
    clear_pts: np.ndarray,
    clear: float,
    iters: int = 300,
    omega: float = 1.8,
) -> np.ndarray | None:
    """Random centres, then over-relaxed Jacobi projection of the spacing constraints.

    Returns the (N, 2) centres, or None if the constraints were not met in ``iters`` sweeps.
    """
    x0, y0, x1, y1 = area
    m = _GAP_MARGIN_M
    lo_x, hi_x = x0 + r + gap + m, x1 - r - gap - m
    lo_y, hi_y = y0 + r + gap + m, y1 - r - gap - m
    c = np.column_stack(
        (lo_x + rng.random(r.size) * (hi_x - lo_x), lo_y + rng.random(r.size) * (hi_y - lo_y))
    )
    need = r[:, None] + r[None, :] + (gap + 2 * m)
    np.fill_diagonal(need, 0.0)
    zneed = r[:, None] + (clear + 2 * m)
    for _ in range(iters):
        dif = c[:, None, :] - c[None, :, :]
        dist = np.maximum(np.sqrt(np.einsum("ijk,ijk->ij", dif, dif)), 1e-12)
        np.fill_diagonal(dist, 1.0)
        viol = np.maximum(need - dist, 0.0)
        zd = c[:, None, :] - clear_pts[None, :, :]
        zdist = np.sqrt(np.einsum("ijk,ijk->ij", zd, zd))
        zviol = np.maximum(zneed - zdist, 0.0)
        if viol.max(initial=0.0) <= m and zviol.max(initial=0.0) <= m:
            return c
        c = c + np.einsum("ij,ijk->ik", 0.5 * omega * viol / dist, dif)
        c = c + np.einsum("ij,ijk->ik", zviol / np.maximum(zdist, 1e-12), zd)
        np.clip(c[:, 0], lo_x, hi_x, out=c[:, 0])
        np.clip(c[:, 1], lo_y, hi_y, out=c[:, 1])
    return None


_SHRINK_SCHEDULE = (1.0,) * 4 + (0.75,) * 2 + (0.5,) * 2 + (0.25,) * 2 + (0.0,) * 10


def _make_spaced_field(spec: ScenarioSpec, rng: np.random.Generator) -> Field:
    if spec.n_rocks is None:
        assert spec.n_obstacles_range is not None
        lo, hi = spec.n_obstacles_range
        n = int(rng.integers(lo, hi + 1))
        n_craters = int(math.floor(n * spec.crater_fraction + 0.5))
        n_rocks = n - n_craters
    else:
        assert spec.n_craters is not None
        n_rocks, n_craters = int(spec.n_rocks), int(spec.n_craters)
    rock_law, crater_law = spec.size_law(ROCK), spec.size_law(CRATER)
    r0 = np.concatenate((rock_law.sample(rng, n_rocks), crater_law.sample(rng, n_craters))) / 2
    r_min = np.concatenate(
        (np.full(n_rocks, rock_law.d_min_m / 2), np.full(n_craters, crater_law.d_min_m / 2))
    )
    kinds = np.array([ROCK] * n_rocks + [CRATER] * n_craters)
    clear_pts = np.array([spec.start[:2], spec.goal])
    centres = None
    for attempt, lam in enumerate(_SHRINK_SCHEDULE):
        r = r_min + lam * (r0 - r_min)
        centres = _relax_spaced(
            rng, r, spec.placement_area, spec.min_gap_m, clear_pts, spec.clear_radius_m
        )
        n_attempts = attempt + 1
        if centres is not None:
            break
    if centres is None:
        raise RuntimeError(
            f"could not space {n_rocks + n_craters} obstacles {spec.min_gap_m} m apart in "
            f"{spec.placement_area}; lower the count or the sizes"
        )
    discs = np.column_stack((centres, r))
    meta = {
        "n_rocks": n_rocks,
        "n_craters": n_craters,
        "size_shrink": lam,
        "placement_attempts": n_attempts,
        "min_gap_m": spec.min_gap_m,
        "clear_radius_m": spec.clear_radius_m,
    }
    field = Field(
        discs, kinds, spec.bounds, spec.start, spec.goal, spec.goal_radius_m, spec.name, meta
    )
    field.validate()
    return field


# --------------------------------------------------------------------------- reset options

_OPTION_KEYS = ("obstacles", "kinds", "start", "goal", "goal_radius", "bounds")


def field_from_options(
    options: Mapping[str, Any] | None, base: Field, rover_radius_m: float
) -> Field:
    """Apply a Gymnasium ``reset(options=...)`` dict to ``base``.

    Keys (all optional):

    * ``"obstacles"``: (N, 3) array of x_m, y_m, radius_m; replaces base's obstacles.
    * ``"kinds"``: (N,) of ``"rock"`` / ``"crater"``; defaults to all rocks when
      obstacles are given; alone it must match base's obstacle count.
    * ``"start"``: (x, y) or (x, y, heading_rad); with (x, y) the rover faces the goal.
    * ``"goal"``: (x, y) centre of the goal disc.
    * ``"goal_radius"``: goal disc radius [m].
    * ``"bounds"``: (x_min, y_min, x_max, y_max) [m].

    Args:
        options: the options mapping; ``None`` or empty returns ``base`` unchanged.
        base: the field to modify.
        rover_radius_m: the start must keep a disc this wide clear of obstacles and walls.

    Returns:
        A new `Field` (named ``"custom"`` if obstacles were given, else base's name).

    Raises:
        ValueError: unknown key, or a value that fails `validate_field_arrays` (negative
            radius, NaN, start inside an obstacle, goal outside the map, ...), naming it.
    """
    if not options:
        return base
    if not isinstance(options, Mapping):
        raise ValueError(f"options must be a mapping, got {type(options).__name__}")
    unknown = sorted(str(k) for k in options if k not in _OPTION_KEYS)
    if unknown:
        raise ValueError(f"unknown reset option(s) {unknown}; allowed: {list(_OPTION_KEYS)}")

    obstacles = base.obstacles
    kinds = base.kinds
    if "obstacles" in options:
        obstacles = _option_array(options["obstacles"], "obstacles")
        if obstacles.size == 0:
            obstacles = np.empty((0, 3))
        if obstacles.ndim != 2 or obstacles.shape[1] != 3:
            raise ValueError(f"obstacles must have shape (N, 3), got {obstacles.shape}")
        kinds = np.full(obstacles.shape[0], ROCK)
    if "kinds" in options:
        kinds = np.asarray(options["kinds"]).reshape(-1)
        if kinds.shape[0] != obstacles.shape[0]:
            raise ValueError(
                f"kinds has {kinds.shape[0]} entries but there are {obstacles.shape[0]} obstacles"
            )
        unknown_kinds = sorted({str(k) for k in kinds.tolist()} - set(KINDS))
        if unknown_kinds:
            raise ValueError(f"kinds: unknown obstacle kind(s) {unknown_kinds}")
        kinds = kinds.astype("<U6")
    bounds = base.bounds
    if "bounds" in options:
        bounds = _option_array(options["bounds"], "bounds").reshape(-1)
        if bounds.size != 4:
            raise ValueError(f"bounds must be (x_min, y_min, x_max, y_max), got {bounds.tolist()}")
        bounds = tuple(float(v) for v in bounds)
    goal = base.goal
    if "goal" in options:
        g = _option_array(options["goal"], "goal").reshape(-1)
        if g.size != 2:
            raise ValueError(f"goal must be (x, y), got {g.tolist()}")
        goal = (float(g[0]), float(g[1]))
    goal_radius = base.goal_radius_m
    if "goal_radius" in options:
        goal_radius = _option_array(options["goal_radius"], "goal_radius").reshape(-1)
        if goal_radius.size != 1:
            raise ValueError(f"goal_radius must be one number, got {goal_radius.tolist()}")
        goal_radius = float(goal_radius[0])
    start = base.start
    if "start" in options:
        s = _option_array(options["start"], "start").reshape(-1)
        if s.size == 2:
            heading = math.atan2(goal[1] - s[1], goal[0] - s[0])
            s = np.array([s[0], s[1], heading])
        if s.size != 3:
            raise ValueError(f"start must be (x, y) or (x, y, heading_rad), got {s.tolist()}")
        start = (float(s[0]), float(s[1]), float(s[2]))

    validate_field_arrays(obstacles, kinds, bounds, start, goal, goal_radius, rover_radius_m)
    replaced = "obstacles" in options
    meta = {"base": base.name, "options": sorted(options)}
    if not replaced and "kinds" not in options:
        meta = {**base.meta, **meta}
    return Field(
        obstacles=np.array(obstacles, dtype=np.float64),
        kinds=np.array(kinds),
        bounds=bounds,
        start=start,
        goal=goal,
        goal_radius_m=goal_radius,
        name="custom" if replaced else base.name,
        meta=meta,
    )


def _option_array(value: Any, key: str) -> np.ndarray:
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{key} must be numeric, got {value!r}") from exc
