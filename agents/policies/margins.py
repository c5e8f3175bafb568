"""Planning and execution margins derived from the sensor and the slip model.

`PlannerPolicy` inflates every remembered obstacle before it plans, and its safety layer
(`agents.policies.safety`) refuses a step that would come too close to one. Both numbers
follow from the env's configuration (`lunar_nav_env.config.LunarNavConfig`), the same for
every planner, by the derivation below. Symbols: ``z(p) = Phi^-1(1 - p)``, the one-sided
standard normal quantile; ``L = max_speed_mps * decision_period_s`` (0.10 m), the travel of
one full-speed step; ``s`` the slip scale.

Size margin (per obstacle, from the camera noise)
--------------------------------------------------
`lunar_nav_env.sensing.CameraNoise` measures the surface range ``S`` with an error of std
``sigma_S = range_sigma_m + range_sigma_frac * S``, the bearing with ``sigma_b`` and the radius
with a relative error ``sigma_r = radius_sigma_frac * r``; the reported centre lies at the
measured surface range plus the estimated radius. For a boundary point of the true disc in
direction ``w`` from its centre (angle ``phi`` from the line of sight), the amount by which it
lies outside the estimated disc is, to first order, ``-(e_S + e_r) cos(phi) - (S + r) e_b
sin(phi) - e_r`` (``e_S, e_r, e_b`` the three errors), of variance

* far side (``phi = 0``): ``sigma_S^2 + 4 sigma_r^2``;
* flanks (``phi = +-90 deg``): ``sigma_r^2 + ((S + r) sigma_b)^2``;
* near side (``phi = 180 deg``): ``sigma_S^2`` (the near edge is located by the range alone).

A localisation error of the believed pose (``localization_noise_m`` per axis,
``localization_noise_rad``) moves the whole detection: it adds ``sigma_loc^2 + ((S + r)
sigma_th)^2`` in every direction. The per-direction std is bounded by ``sigma_1 = sqrt(max(far,
flank) + loc)``, evaluated at the detection range ``S = range_m`` (an obstacle is first seen
near the edge of the cone, and the policy plans at once). `lunar_nav_env.memory.ObstacleMemory`
averages the ``n`` sightings of an obstacle (independent draws), so the margin of an obstacle
seen ``n`` times is ``z(p_size) * sigma_1 / sqrt(n)`` (`Margins.size_m`). The policy tracks
each sighting's own range and uses the exact variance of that mean, ``z(p_size) *
sqrt(sum_i sigma_1(S_i)^2) / n`` (`Margins.size_from_var`): an obstacle approached from the
edge of the cone is known better than its first sighting.

``p_size`` = 0.02 (``z`` = 2.05), the third choice, made on tuning seeds by the rate of
rover-disc touches with seen obstacles (``scripts/contact_risk.py``; record
docs/tuning/margins/contact-risk.json, account in docs/tuning/size-margin.md). Each candidate ran
the seven planners on 40 maps of A, B and C from tuning seed 1 100 000 (840 camera
episodes); the smallest clearance of every pass of a remembered obstacle gave, by a
peaks-over-threshold tail, the expected number of touches of the rover disc with a seen
obstacle in a table of the evaluation's size (10 500 episodes). The rule, fixed before the
runs: the largest candidate with at most one. p = 0.16, 0.05, 0.02, 0.01 gave 31, 6.8,
0.38, 0.40 touches (mean reachability 86.8, 83.7, 81.2, 80.1 %). The history:

* 1e-3 (``z`` = 3.09), the first: a bound on one sighting's error (on 12 camera episodes
  the boundary error of every remembered obstacle within 0.5 m of the rover stayed below
  2.8 times the model's sigma), but applied from the first sighting on, at 0.8 m, it closed
  the gaps the planners would take (0.19-0.36 m): APF, RVF, CRBAPF* and RAPF lost 2-30
  points of camera reachability to it without a single collision to show for it.
* 0.16 (``z`` = 0.99), the second: the largest reachability with no collision with a
  detected obstacle in a sweep of 1 800 tuning episodes (``scripts/ablation.py --sensor
  camera --maps 30 --first-seed 1100000 --variants ...``: p = 1e-3, 0.01, 0.05, 0.16, 0.31
  gave 67.0, 72.0, 77.0, 80.7, 83.3 %; 0.31 let RVF hit 2 detected rocks). The 500-map
  camera table then had 6 contacts with seen obstacles in 10 500 episodes (0.06 %), a rate
  that budget could not see; replayed, they were 1.6-3.1 sigma errors of the memory at a
  close pass, the tail a one-sigma margin allows (the size model itself is unbiased,
  ``scripts/margin_errors.py --calibrate``). Counting contacts on tuning seeds would have
  needed about 10 000 episodes per candidate; the tail estimate needs 840.

The safety layer's threshold adds the same size term, so a rover following its plan still
never meets the threshold.
With the ``virtual``, ``wide`` and ``oracle`` sensors and no localisation noise it is zero:
they report the obstacles exactly. (The 10 % of the radius used before was meant for the
camera's size error and was applied to the perfect sensors too.)

Slip margin (the same for every obstacle, from the slip model)
--------------------------------------------------------------
`lunar_nav_env.rover.SlipModel` draws per step a travel loss ``lam >= 0`` (the rover never
walks further than commanded), a lateral drift of std ``s a_lat L`` and a heading error of
std ``s sqrt((a_h L)^2 + (a_t dtheta)^2)``, applied as a constant extra turn rate over the
period, so it displaces the end of the step sideways by ``L e_th / 2``. One step therefore
leaves the rover off its commanded arc by (the *step sigma*)::

    sigma_step(L, dtheta) = s sqrt((a_lat L)^2 + (L / 2)^2 ((a_h L)^2 + (a_t dtheta)^2))

(5.2 mm at s = 1, L = 0.1 m, dtheta = 0.5 rad). The policy sees its pose at every step
(there is no dead reckoning to drift), so errors do not accumulate: the pure-pursuit follower
with lookahead ``l`` steers the cross-track error ``e`` back as ``e' = (1 - L / l) e + w``,
an AR(1) process of stationary std ``sigma_e = sigma_step / sqrt(1 - (1 - L / l)^2)`` (6.9 mm
at l = 0.3 m). Localisation noise adds ``sigma_loc`` (the believed pose is what is tracked) and
drives the controller (``(L / l) sigma_loc`` per step). Until the next replan, a planned path
is walked for ``D`` metres (``N = D / L`` steps); the margin that the tracking error exceeds
with probability at most ``p_slip`` on any of those steps is, by the union bound,
``z(p_slip / N) * sigma_e``. ``D`` = the detection range plus 1.2 m (the stretch from
first seeing an obstacle to being past it, for the largest rocks; 2.0 m for the 0.8 m
camera); ``p_slip`` = 1e-3, so ``z`` = 3.8 and the slip margin is 26 mm at slip 1 (26.2 mm). The
bound depends on ``D`` only through a logarithm: 40 m (a whole traverse) would give 32 mm.

Safety threshold (the executor)
-------------------------------
The safety layer checks the swept disc of the *next* step only; slip can move it by
``z(p_step) sigma_step`` with ``p_step`` = 1e-4 (3.7 sigma, 19 mm). A step is refused when it
would bring the rover disc closer to a remembered obstacle than that plus the obstacle's size
margin. The slip margin exceeds the step threshold by the tracking allowance, so a rover that
follows its plan never meets the threshold; it only triggers when slip has pushed it off.
The planner adapter retries a failed plan once with the margin lowered to the threshold
itself: the narrowest gap the executor will let the rover walk through.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from statistics import NormalDist

import numpy as np

from lunar_nav_env.config import LunarNavConfig
from lunar_nav_env.rover import SlipModel

#: Exceedance probability of the size margin per obstacle and direction (z = 2.05; chosen on
#: tuning seeds by the rate of disc touches with seen obstacles, see the module docstring).
P_SIZE = 0.02
#: Exceedance probability of the slip margin over one replanning horizon.
P_SLIP = 1e-3
#: Exceedance probability of the one-step slip bound used by the safety layer.
P_STEP = 1e-4
#: Distance walked past a first sighting before the obstacle is behind the rover (m).
PASS_DISTANCE_M = 1.2


def z_quantile(p: float) -> float:
    """One-sided standard normal quantile ``Phi^-1(1 - p)``."""
    if not 0.0 < p < 1.0:
        raise ValueError(f"p must be in (0, 1), got {p!r}")
    return NormalDist().inv_cdf(1.0 - p)


def step_sigma_m(slip: SlipModel, travel_m: float, turn_rad: float = 0.0) -> float:
    """Std of the rover's sideways displacement from its commanded arc after one step (m).

    Args:
        slip: the env's slip model.
        travel_m: commanded travel of the step (m).
        turn_rad: commanded turn of the step (rad).
    """
    s, L = slip.scale, abs(travel_m)
    heading = math.hypot(slip.heading_per_m * L, slip.heading_per_rad * turn_rad)
    return s * math.hypot(slip.lateral_per_m * L, 0.5 * L * heading)


def tracking_sigma_m(
    slip: SlipModel,
    step_m: float,
    lookahead_m: float,
    turn_rad: float = 0.0,
    localization_m: float = 0.0,
    localization_rad: float = 0.0,
) -> float:
    """Stationary std of the pure-pursuit cross-track error under slip (m).

    Args:
        slip: the env's slip model.
        step_m: travel of one full-speed step (m).
        lookahead_m: the follower's lookahead distance (m), larger than `step_m`.
        turn_rad: typical commanded turn per step while walking (rad).
        localization_m: std of the believed position per axis (m).
        localization_rad: std of the believed heading (rad).
    """
    if not lookahead_m > step_m > 0:
        raise ValueError(
            f"lookahead_m ({lookahead_m}) must exceed the step ({step_m}) for a stable follower"
        )
    gain = step_m / lookahead_m
    sig_step = math.hypot(step_sigma_m(slip, step_m, turn_rad), step_m * localization_rad)
    driven = math.hypot(sig_step, gain * localization_m)
    return math.hypot(driven / math.sqrt(1.0 - (1.0 - gain) ** 2), localization_m)


def slip_margin_m(
    slip: SlipModel,
    step_m: float,
    lookahead_m: float,
    horizon_m: float,
    turn_rad: float = 0.0,
    localization_m: float = 0.0,
    localization_rad: float = 0.0,
    p: float = P_SLIP,
) -> float:
    """The slip margin: ``z(p / N) * sigma_e`` over ``N = horizon_m / step_m`` steps (m)."""
    sigma = tracking_sigma_m(slip, step_m, lookahead_m, turn_rad, localization_m, localization_rad)
    if sigma == 0.0:
        return 0.0
    n_steps = max(1.0, horizon_m / step_m)
    return z_quantile(p / n_steps) * sigma


def size_sigma_m(
    radius_m: np.ndarray,
    range_m: float,
    range_sigma_m: float,
    range_sigma_frac: float,
    bearing_sigma_rad: float,
    radius_sigma_frac: float,
    localization_m: float = 0.0,
    localization_rad: float = 0.0,
) -> np.ndarray:
    """Per-direction std bound of one sighting's boundary error, ``sigma_1`` (m).

    Args:
        radius_m: (N,) obstacle radii (m).
        range_m: surface range of the sighting (m).
        range_sigma_m, range_sigma_frac, bearing_sigma_rad, radius_sigma_frac: the camera
            noise (`lunar_nav_env.sensing.CameraNoise`); zeros for a perfect sensor.
        localization_m, localization_rad: believed-pose noise.
    """
    r = np.asarray(radius_m, dtype=np.float64)
    sig_s = range_sigma_m + range_sigma_frac * range_m
    sig_r = radius_sigma_frac * r
    far = sig_s**2 + 4.0 * sig_r**2
    flank = sig_r**2 + ((range_m + r) * bearing_sigma_rad) ** 2
    loc = localization_m**2 + ((range_m + r) * localization_rad) ** 2
    return np.sqrt(np.maximum(far, flank) + loc)


@dataclass(frozen=True)
class Margins:
    """The margins of one env configuration (see the module docstring).

    Attributes:
        slip_m: the slip margin added to every obstacle for planning (m).
        step_slip_m: the one-step slip bound of the safety layer (m).
        camera: (range_m, range_sigma_m, range_sigma_frac, bearing_sigma_rad,
            radius_sigma_frac); all noise terms 0 for a perfect sensor.
        localization: (localization_m, localization_rad).
        z_size: ``z(P_SIZE)``.
    """

    slip_m: float
    step_slip_m: float
    camera: tuple[float, float, float, float, float]
    localization: tuple[float, float] = (0.0, 0.0)
    z_size: float = z_quantile(P_SIZE)

    @property
    def perfect_sensor(self) -> bool:
        """True when sightings carry no error (size margin identically zero)."""
        _, a, b, c, d = self.camera
        return a == b == c == d == 0.0 and self.localization == (0.0, 0.0)

    def size_m(self, radius_m: np.ndarray, n_sightings: np.ndarray) -> np.ndarray:
        """Size margin of each obstacle: ``z(P_SIZE) * sigma_1(r) / sqrt(n)`` (m)."""
        r = np.asarray(radius_m, dtype=np.float64)
        if self.perfect_sensor:
            return np.zeros_like(r)
        n = np.maximum(np.asarray(n_sightings, dtype=np.float64), 1.0)
        return self.z_size * size_sigma_m(r, *self.camera, *self.localization) / np.sqrt(n)

    def sighting_var_m2(self, radius_m: np.ndarray, surface_range_m: np.ndarray) -> np.ndarray:
        """``sigma_1^2`` of single sightings of obstacles of `radius_m` at `surface_range_m`."""
        if self.perfect_sensor:
            return np.zeros_like(np.asarray(radius_m, dtype=np.float64))
        _, *noise = self.camera
        return size_sigma_m(radius_m, np.asarray(surface_range_m), *noise, *self.localization) ** 2

    def size_from_var(self, var_sum_m2: np.ndarray, n_sightings: np.ndarray) -> np.ndarray:
        """Size margin of the mean of ``n`` sightings whose variances sum to `var_sum_m2`.

        `lunar_nav_env.memory.ObstacleMemory` keeps the plain mean of the sightings, whose
        variance is ``sum(sigma_i^2) / n^2``: the margin is ``z(P_SIZE) sqrt(sum) / n``. With
        every sighting at the detection range this is `size_m`.
        """
        n = np.maximum(np.asarray(n_sightings, dtype=np.float64), 1.0)
        return self.z_size * np.sqrt(np.asarray(var_sum_m2, dtype=np.float64)) / n

    @classmethod
    def for_config(
        cls, config: LunarNavConfig, lookahead_m: float = 0.30, p_size: float = P_SIZE
    ) -> Margins:
        """The margins of an env configuration for a follower with `lookahead_m`.

        Args:
            config: the env's configuration.
            lookahead_m: the follower's lookahead (m), for the tracking error.
            p_size: exceedance probability of the size margin per obstacle and direction.
        """
        slip = SlipModel(scale=config.slip)
        step = config.max_speed_mps * config.decision_period_s
        turn = config.max_turn_rate_radps * config.decision_period_s
        loc = (config.localization_noise_m, config.localization_noise_rad)
        range_m = config.camera_range
        horizon = (range_m if math.isfinite(range_m) else 0.0) + PASS_DISTANCE_M
        if config.sensor == "camera":
            camera = (
                float(range_m),
                config.camera_range_sigma_m,
                config.camera_range_sigma_frac,
                math.radians(config.camera_bearing_sigma_deg),
                config.camera_radius_sigma_frac,
            )
        else:
            # The perfect sensors: only the localisation noise (if any) moves a detection;
            # the oracle's infinite range is replaced by the map scale for its lever arm.
            lever = float(range_m) if math.isfinite(range_m) else 8.0
            camera = (lever, 0.0, 0.0, 0.0, 0.0)
        slip_m = slip_margin_m(slip, step, lookahead_m, horizon, 0.0, *loc)
        step_slip = z_quantile(P_STEP) * math.hypot(step_sigma_m(slip, step, turn), step * loc[1])
        return cls(
            slip_m=slip_m,
            step_slip_m=step_slip,
            camera=camera,
            localization=loc,
            z_size=z_quantile(p_size),
        )
