"""Typed, validated configuration of `LunarNavEnv`.

Every keyword argument of ``gym.make("LunarNav-v0", ...)`` is a field of `LunarNavConfig`
(JSON primitives only, so that `EnvSpec.to_json()` works). Unknown keys and out-of-range
values raise `ValueError` naming the key, at construction. The config is frozen: there is
no way to half-apply a change between resets.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

SCENARIO_NAMES = ("A", "B", "C", "field")
SENSOR_MODES = ("virtual", "camera", "oracle", "wide")
ACTION_TYPES = ("continuous", "discrete")

#: Sensor presets: (range_m, field of view in degrees). "virtual" and "camera" are the
#: Lunar Zebro camera of the paper's field tests (0.8 m, 62 deg); "wide" is a wide-sensor
#: preset for experiments that need one; "oracle" knows every obstacle of the map.
SENSOR_PRESETS = {
    "virtual": (0.8, 62.0),
    "camera": (0.8, 62.0),
    "wide": (8.0, 360.0),
    "oracle": (math.inf, 360.0),
}


@dataclass(frozen=True)
class LunarNavConfig:
    """All parameters of a LunarNav environment (SI units; angles as named).

    Attributes:
        scenario: "A", "B", "C" (the paper's 30 x 30 m Monte Carlo maps) or "field"
            (the 3 x 4 m testbed).
        sensor: "virtual" (perfect detection inside the camera cone), "camera" (noisy
            range, bearing and size, missed detections), "oracle" (every obstacle known),
            "wide" (perfect detection, 8 m, 360 deg).
        camera_range_m: override of the preset detection range (m); None keeps the preset.
        camera_fov_deg: override of the preset field of view (deg, 0 < fov <= 360).
        max_detections: number of detection slots in the observation (nearest first).
        slip: scale of the slip noise; 0 gives exact kinematics, 1 the documented default
            distributions (see `lunar_nav_env.rover.SlipModel`).
        localization_noise_m: std of the believed position error per axis (m), redrawn
            every step (a 5 Hz fused estimate, as on the real rover).
        localization_noise_rad: std of the believed heading error (rad).
        camera_range_sigma_m: "camera" mode: constant part of the range noise std (m).
        camera_range_sigma_frac: "camera" mode: range noise std per metre of range.
        camera_bearing_sigma_deg: "camera" mode: bearing noise std (deg).
        camera_radius_sigma_frac: "camera" mode: relative std of the size estimate.
        camera_miss_prob: "camera" mode: probability that a visible obstacle is missed.
        max_speed_mps: forward speed at action +1 (m/s); -1 walks backwards as fast.
        max_turn_rate_radps: turn rate at action +1 (rad/s, counter-clockwise positive).
        decision_period_s: simulated time per `step` (s).
        n_substeps: pymunk steps per decision period (contacts checked after each).
        action_type: "continuous" (Box(-1, 1, (2,))) or "discrete" (walk / turn steps).
        discrete_turn_deg: turn of one discrete turn step (deg).
        reward_progress_per_m: reward per metre of progress toward the goal.
        reward_goal: reward on reaching the goal.
        reward_failure: reward (negative) on collision, crater or leaving the map.
        reward_time_per_step: reward (negative) added every step.
    """

    scenario: str = "A"
    sensor: str = "virtual"
    camera_range_m: float | None = None
    camera_fov_deg: float | None = None
    max_detections: int = 8
    slip: float = 1.0
    localization_noise_m: float = 0.0
    localization_noise_rad: float = 0.0
    camera_range_sigma_m: float = 0.02
    camera_range_sigma_frac: float = 0.05
    camera_bearing_sigma_deg: float = 2.0
    camera_radius_sigma_frac: float = 0.10
    camera_miss_prob: float = 0.10
    max_speed_mps: float = 0.10
    max_turn_rate_radps: float = 0.5
    decision_period_s: float = 1.0
    n_substeps: int = 4
    action_type: str = "continuous"
    discrete_turn_deg: float = 15.0
    reward_progress_per_m: float = 1.0
    reward_goal: float = 100.0
    reward_failure: float = -100.0
    reward_time_per_step: float = -0.01

    @classmethod
    def from_kwargs(cls, **kwargs: object) -> LunarNavConfig:
        """Build a config from keyword arguments; unknown keys raise ValueError."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(kwargs) - known)
        if unknown:
            raise ValueError(
                f"unknown LunarNav argument(s) {unknown}; valid arguments: {sorted(known)}"
            )
        return cls(**kwargs)  # type: ignore[arg-type]

    def __post_init__(self) -> None:
        _choice("scenario", self.scenario, SCENARIO_NAMES)
        _choice("sensor", self.sensor, SENSOR_MODES)
        _choice("action_type", self.action_type, ACTION_TYPES)
        if self.camera_range_m is not None:
            _number("camera_range_m", self.camera_range_m, low=0.0, low_open=True)
        if self.camera_fov_deg is not None:
            _number("camera_fov_deg", self.camera_fov_deg, low=0.0, high=360.0, low_open=True)
        _integer("max_detections", self.max_detections, low=1, high=256)
        _number("slip", self.slip, low=0.0, high=10.0)
        _number("localization_noise_m", self.localization_noise_m, low=0.0, high=5.0)
        _number("localization_noise_rad", self.localization_noise_rad, low=0.0, high=math.pi)
        _number("camera_range_sigma_m", self.camera_range_sigma_m, low=0.0, high=1.0)
        _number("camera_range_sigma_frac", self.camera_range_sigma_frac, low=0.0, high=1.0)
        _number("camera_bearing_sigma_deg", self.camera_bearing_sigma_deg, low=0.0, high=45.0)
        _number("camera_radius_sigma_frac", self.camera_radius_sigma_frac, low=0.0, high=1.0)
        _number("camera_miss_prob", self.camera_miss_prob, low=0.0, high=1.0)
        _number("max_speed_mps", self.max_speed_mps, low=0.0, high=2.0, low_open=True)
        _number("max_turn_rate_radps", self.max_turn_rate_radps, low=0.0, high=10.0, low_open=True)
        _number("decision_period_s", self.decision_period_s, low=0.0, high=10.0, low_open=True)
        _integer("n_substeps", self.n_substeps, low=1, high=100)
        _number("discrete_turn_deg", self.discrete_turn_deg, low=0.0, high=180.0, low_open=True)
        for name in ("reward_progress_per_m", "reward_goal", "reward_failure"):
            _number(name, getattr(self, name))
        _number("reward_time_per_step", self.reward_time_per_step)
        # A decision period must not carry the footprint further than it is long, or a
        # contact could be stepped over between substeps (see rover.py for the argument).
        travel_per_substep_m = self.max_speed_mps * self.decision_period_s / self.n_substeps
        if travel_per_substep_m > 0.05:
            raise ValueError(
                f"max_speed_mps * decision_period_s / n_substeps = {travel_per_substep_m:.3f} m "
                "per substep exceeds 0.05 m; increase n_substeps"
            )

    @property
    def camera_range(self) -> float:
        """Effective detection range in metres (inf for the oracle)."""
        return (
            SENSOR_PRESETS[self.sensor][0] if self.camera_range_m is None else self.camera_range_m
        )

    @property
    def camera_fov_rad(self) -> float:
        """Effective field of view in radians."""
        fov = SENSOR_PRESETS[self.sensor][1] if self.camera_fov_deg is None else self.camera_fov_deg
        return math.radians(fov)

    def to_dict(self) -> dict:
        return asdict(self)


def _choice(name: str, value: object, options: tuple[str, ...]) -> None:
    if value not in options:
        raise ValueError(f"{name} must be one of {list(options)}, got {value!r}")


def _number(
    name: str,
    value: object,
    low: float = -math.inf,
    high: float = math.inf,
    low_open: bool = False,
) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if value < low or value > high or (low_open and value == low):
        lo = "(" if low_open else "["
        raise ValueError(f"{name} must be in {lo}{low}, {high}], got {value!r}")


def _integer(name: str, value: object, low: int, high: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    if not low <= value <= high:
        raise ValueError(f"{name} must be in [{low}, {high}], got {value!r}")
