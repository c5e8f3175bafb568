"""`LunarNavEnv`: a lunar micro-rover in a pymunk field of rocks and craters."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
import pymunk
from gymnasium import spaces

from lunar_nav_env.config import LunarNavConfig
from lunar_nav_env.field import CRATER, ROCK, Field
from lunar_nav_env.rover import FOOTPRINT_POLYGONS, ROVER_RADIUS_M, SlipModel, make_rover_body
from lunar_nav_env.sensing import CameraNoise, visible_obstacles, wrap_angle
from lunar_nav_env.terrain import SCENARIOS, field_from_options, make_field

#: Shape-filter categories. Obstacles keep pymunk's default filter (all categories), the
#: rover is in its own category, and queries for obstacles mask it out.
_OBSTACLE_CATEGORY = 0b01
_ROVER_CATEGORY = 0b10
_ROVER_FILTER = pymunk.ShapeFilter(categories=_ROVER_CATEGORY, mask=_OBSTACLE_CATEGORY)
_QUERY_OBSTACLES = pymunk.ShapeFilter(mask=_OBSTACLE_CATEGORY)

#: Upper bound on any obstacle radius in the observation (m); larger values are clipped.
MAX_OBSTACLE_RADIUS_M = 5.0
#: Margin around the map in which the believed pose may lie (m).
POSE_MARGIN_M = 1.0

FOOTPRINT_VERTICES = tuple(v for poly in FOOTPRINT_POLYGONS for v in poly)

STATUSES = ("running", "reached", "collision", "crater", "out_of_bounds")
RESET_OPTION_KEYS = ("field", "obstacles", "kinds", "start", "goal", "goal_radius", "bounds")

# Discrete actions: (forward fraction of max speed, turn sign).
DISCRETE_ACTIONS = ((1.0, 0), (0.0, 1), (0.0, -1), (0.0, 0))
DISCRETE_ACTION_NAMES = ("walk", "turn_left", "turn_right", "wait")


class LunarNavEnv(gym.Env):
    """
    ## Description
    A Lunar Zebro micro-rover (an A4-sized hexapod, 0.20 m circumscribed radius) walks from a
    start pose to a goal disc across a 2D lunar field of rocks and craters, seeing obstacles
    only through its camera (0.8 m, 62 deg by default). The world is a pymunk space rebuilt at
    every reset: rocks are solid static discs, craters are sensor discs, the rover is a
    kinematic body with a hexapod footprint (see `lunar_nav_env.rover`). Maps follow the
    paper "RAPF: efficient path planning for lunar microrovers": scenarios A, B, C (30 x 30 m,
    80/120/161 obstacles) and the 3 x 4 m field testbed; any field can be supplied at reset.

    ## Action Space
    ``action_type="continuous"``: ``Box(-1, 1, (2,), float32)``: ``[forward, turn]`` scaled to
    ``forward * max_speed_mps`` (default 0.10 m/s, negative walks backwards) and
    ``turn * max_turn_rate_radps`` (default 0.5 rad/s, counter-clockwise positive), held for
    ``decision_period_s`` (1 s). NaN or infinite actions raise ValueError; finite actions are
    clipped to [-1, 1]. ``action_type="discrete"``: ``Discrete(4)``: 0 walk one step at full
    speed, 1 turn left ``discrete_turn_deg``, 2 turn right, 3 wait.

    ## Observation Space
    A ``Dict`` of float32 boxes (what the rover believes, never the true state):

    | key | shape | content | units, bounds |
    |---|---|---|---|
    | ``goal`` | (2,) | distance to the goal centre, bearing from the heading | m in [0, D]; rad in [-pi, pi] |
    | ``pose`` | (3,) | believed x, y, heading | m within the map +-1 m; rad in [-pi, pi] |
    | ``detection_range_m`` | (K,) | range to the centre of each current detection, nearest surface first, zero-padded | m in [0, R] |
    | ``detection_bearing_rad`` | (K,) | bearing of each detection from the heading (CCW +) | rad in [-pi, pi] |
    | ``detection_radius_m`` | (K,) | estimated radius of each detection | m in [0, 5] |
    | ``detection_mask`` | (K,) | 1 for a filled slot, 0 for padding | {0, 1} |

    The detections are split into three 1-D arrays (rather than one (K, 3) array) because
    SB3 warns on observations that are neither vectors nor images.

    D is the map diagonal + 1 m, K is ``max_detections`` (8), R is the detection range + 5 m
    (map diagonal + 5 m for the oracle). Values are clipped into these bounds. Use
    `lunar_nav_env.wrappers.FlattenLunarNav` for SB3's ``MlpPolicy``.

    ## Rewards
    Per step: ``reward_progress_per_m`` (1.0) per metre of progress toward the goal centre,
    plus ``reward_time_per_step`` (-0.01); ``reward_goal`` (+100) on reaching the goal;
    ``reward_failure`` (-100) on a collision, a crater or leaving the map. Each term is in
    ``info["reward_terms"]``.

    ## Starting State
    The field's start pose (scenarios A/B/C: (2, 2) m facing the goal, pi/4 rad), every
    obstacle placed by `lunar_nav_env.terrain.make_field` from the episode's random stream.

    ## Episode End
    ``terminated`` when the rover centre is in the goal disc ("reached"), the footprint
    touches a rock ("collision") or overlaps a crater ("crater"), or the footprint leaves the
    map ("out_of_bounds"). ``truncated`` by the registered time limit. ``info["status"]``
    is one of ``"running"``, ``"reached"``, ``"collision"``, ``"crater"``, ``"out_of_bounds"``.

    ## Info
    ``status``; ``pose`` (true x, y, heading); ``believed_pose``; ``detections`` ((M, 3) world
    x, y, radius of the current detections, as the rover estimates them); ``detected_ids``
    (their indices in the field); ``distance_m`` (walked so far); ``goal_distance_m``;
    ``reward_terms``; ``slip`` (longitudinal ratio, lateral m, heading rad of this step);
    ``contacts`` (indices of obstacles touched); ``steps``.

    ## Arguments
    See `lunar_nav_env.config.LunarNavConfig` (every keyword argument, with units), plus
    ``render_mode`` ("human" or "rgb_array"). ``reset(seed=..., options=...)`` accepts
    ``{"obstacles": (N, 3) x, y, radius m, "kinds": ["rock"|"crater", ...], "start":
    (x, y[, heading_rad]), "goal": (x, y), "goal_radius": r, "bounds": (x0, y0, x1, y1)}``
    or ``{"field": Field}``.

    ## Version History
    * v0: initial version.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, "
                f"got {render_mode!r}"
            )
        self.config = cfg = LunarNavConfig.from_kwargs(**kwargs)
        self.render_mode = render_mode
        self.scenario = SCENARIOS[cfg.scenario]
        self.rover_radius_m = ROVER_RADIUS_M
        self._range_m = cfg.camera_range
        self._fov_rad = cfg.camera_fov_rad
        self._oracle = cfg.sensor == "oracle"
        self._noise = (
            CameraNoise(
                cfg.camera_range_sigma_m,
                cfg.camera_range_sigma_frac,
                math.radians(cfg.camera_bearing_sigma_deg),
                cfg.camera_radius_sigma_frac,
                cfg.camera_miss_prob,
            )
            if cfg.sensor == "camera"
            else None
        )
        self._slip = SlipModel(scale=cfg.slip)
        self._dt_sub = cfg.decision_period_s / cfg.n_substeps

        x0, y0, x1, y1 = self.scenario.bounds
        self._map_bounds = (x0, y0, x1, y1)
        diag = math.hypot(x1 - x0, y1 - y0)
        self._goal_dist_max = diag + POSE_MARGIN_M
        self._range_max = (diag if self._oracle else self._range_m) + MAX_OBSTACLE_RADIUS_M
        k = cfg.max_detections
        pi = np.float32(np.pi)
        self._pose_low = (x0 - POSE_MARGIN_M, y0 - POSE_MARGIN_M)
        self._pose_high = (x1 + POSE_MARGIN_M, y1 + POSE_MARGIN_M)
        self.observation_space = spaces.Dict(
            {
                "goal": spaces.Box(
                    np.array([0.0, -pi], np.float32),
                    np.array([self._goal_dist_max, pi], np.float32),
                    dtype=np.float32,
                ),
                "pose": spaces.Box(
                    np.array([*self._pose_low, -pi], np.float32),
                    np.array([*self._pose_high, pi], np.float32),
                    dtype=np.float32,
                ),
                "detection_range_m": spaces.Box(0.0, self._range_max, (k,), dtype=np.float32),
                "detection_bearing_rad": spaces.Box(-pi, pi, (k,), dtype=np.float32),
                "detection_radius_m": spaces.Box(
                    0.0, MAX_OBSTACLE_RADIUS_M, (k,), dtype=np.float32
                ),
                "detection_mask": spaces.Box(0.0, 1.0, (k,), dtype=np.float32),
            }
        )
        if cfg.action_type == "continuous":
            self.action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        else:
            self.action_space = spaces.Discrete(len(DISCRETE_ACTIONS))

        self.field: Field | None = None
        self.space: pymunk.Space | None = None
        self._renderer = None
        self._overlay: dict[str, np.ndarray] = {}

    # ------------------------------------------------------------------ reset
    def reset(
        self, *, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        self.field = self._make_field(options)
        self._build_world(self.field)
        self._status = "running"
        self._steps = 0
        self._distance_m = 0.0
        self._contacts: list[int] = []
        x, y, th = self.field.start
        self._pose = (x, y, wrap_angle(th))
        self._trail = [(x, y)]
        self._goal_dist = math.hypot(self.field.goal[0] - x, self.field.goal[1] - y)
        self._overlay = {}
        self._sense()
        obs = self._observation()
        info = self._info({}, None)
        if self.render_mode == "human":
            self.render()
        return obs, info

    def _make_field(self, options: Mapping[str, Any] | None) -> Field:
        options = dict(options or {})
        unknown = sorted(set(options) - set(RESET_OPTION_KEYS))
        if unknown:
            raise ValueError(
                f"unknown reset option(s) {unknown}; valid options: {list(RESET_OPTION_KEYS)}"
            )
        given = options.pop("field", None)
        if given is not None:
            if not isinstance(given, Field):
                raise ValueError(f"options['field'] must be a Field, got {type(given).__name__}")
            base = given
        elif "obstacles" in options:
            # A user field: nothing is drawn, so do not consume the random stream for it.
            spec = self.scenario
            base = Field(
                np.zeros((0, 3)), np.zeros(0, "<U6"), spec.bounds, spec.start, spec.goal,
                spec.goal_radius_m, name="custom",
            )  # fmt: skip
        else:
            base = make_field(self.config.scenario, self.np_random)
        field = field_from_options(options, base, self.rover_radius_m) if options else base
        if given is not None and not options:
            field.validate(self.rover_radius_m)
        x0, y0, x1, y1 = field.bounds
        mx0, my0, mx1, my1 = self._map_bounds
        if x0 < mx0 or y0 < my0 or x1 > mx1 or y1 > my1:
            raise ValueError(
                f"field bounds {field.bounds} exceed this env's map {self._map_bounds} "
                f"(scenario {self.config.scenario!r}); make the env with a larger scenario"
            )
        return field

    def _build_world(self, field: Field) -> None:
        space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        static = space.static_body
        # Shapes are added in obstacle order (pymunk results depend on insertion order).
        # Attribute writes on pymunk shapes are slow, so only craters get one (sensor) and
        # the obstacle index is kept in a dict rather than on the shape.
        shapes = [pymunk.Circle(static, r, (ox, oy)) for ox, oy, r in field.obstacles.tolist()]
        for shape, kind in zip(shapes, field.kinds.tolist(), strict=True):
            if kind == CRATER:
                shape.sensor = True
        space.add(*shapes)
        self._shape_index = {shape: i for i, shape in enumerate(shapes)}
        self._body, self._rover_shapes = make_rover_body(space, field.start, _ROVER_FILTER)
        self.space = space
        self._obstacles = field.obstacles
        self._occludes = field.kinds == ROCK
        self._is_crater = field.kinds == CRATER
        self._obstacle_list = field.obstacles.tolist()
        gx, gy = field.goal
        self._goal = (gx, gy)
        self._goal_r = field.goal_radius_m
        bx0, by0, bx1, by1 = field.bounds
        r = self.rover_radius_m
        self._inner_bounds = (bx0 + r, by0 + r, bx1 - r, by1 - r)

    # ------------------------------------------------------------------- step
    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        if self.field is None:
            raise RuntimeError("call reset() before step()")
        if self._status != "running":
            raise RuntimeError(
                f"step() called after the episode ended with status {self._status!r}; call reset()"
            )
        forward, turn = self._parse_action(action)
        cfg = self.config
        period = cfg.decision_period_s
        travel_cmd = forward * cfg.max_speed_mps * period
        turn_cmd = turn * cfg.max_turn_rate_radps * period
        slip = self._slip.sample(self.np_random, travel_cmd, turn_cmd)
        v_body = travel_cmd * (1.0 - slip.longitudinal_ratio) / period
        v_lat = slip.lateral_m / period
        omega = (turn_cmd + slip.heading_rad) / period

        body = self._body
        space = self.space
        dt = self._dt_sub
        # Kinematic body: pymunk integrates p += v dt, a += w dt, with the velocity re-aimed
        # along the current heading at every substep (a piecewise-straight arc). The same
        # arithmetic is mirrored here for the cheap per-substep checks (pymunk's attribute
        # access is slow). Broad phase once per step: if no obstacle lies within the
        # circumscribed radius plus this step's travel, no substep can touch one, so the
        # substeps are integrated here and the body is placed once at the end; otherwise
        # pymunk steps the body and the footprint is queried after every substep.
        heading = body.angle
        x, y = body.position
        step_heading = omega * dt
        speed_m = math.hypot(v_body, v_lat) * dt
        gx, gy = self._goal
        goal_r = self._goal_r
        ix0, iy0, ix1, iy1 = self._inner_bounds
        reach_m = self.rover_radius_m + speed_m * cfg.n_substeps + 1e-6
        near = bool(space.point_query((x, y), reach_m, _QUERY_OBSTACLES))
        if near:
            body.angular_velocity = omega
        status = "running"
        substeps = 0
        for _ in range(cfg.n_substeps):
            c, s = math.cos(heading), math.sin(heading)
            vx, vy = v_body * c - v_lat * s, v_body * s + v_lat * c
            if near:
                body.velocity = (vx, vy)
                space.step(dt)
            substeps += 1
            x += vx * dt
            y += vy * dt
            heading += step_heading
            if near:
                status = self._check_contacts()
                if status != "running":
                    break
            if not (ix0 <= x <= ix1 and iy0 <= y <= iy1) and self._outside_map(x, y, heading):
                status = "out_of_bounds"
                break
            if math.hypot(gx - x, gy - y) <= goal_r:
                status = "reached"
                break
        self._distance_m += speed_m * substeps
        if near:
            x, y = body.position
            heading = body.angle
        else:
            body.position = (x, y)
            body.angle = heading
        self._pose = (x, y, wrap_angle(heading))
        self._trail.append((x, y))
        self._steps += 1
        self._status = status

        goal_dist = math.hypot(gx - x, gy - y)
        terms = {
            "progress": cfg.reward_progress_per_m * (self._goal_dist - goal_dist),
            "time": cfg.reward_time_per_step,
            "goal": cfg.reward_goal if status == "reached" else 0.0,
            "failure": cfg.reward_failure if status in ("collision", "crater", "out_of_bounds")
            else 0.0,
        }  # fmt: skip
        self._goal_dist = goal_dist
        reward = terms["progress"] + terms["time"] + terms["goal"] + terms["failure"]
        self._sense()
        obs = self._observation()
        info = self._info(terms, slip)
        if self.render_mode == "human":
            self.render()
        return obs, float(reward), status != "running", False, info

    def _parse_action(self, action: Any) -> tuple[float, float]:
        if self.config.action_type == "discrete":
            try:
                a = int(action)
            except (TypeError, ValueError):
                raise ValueError(
                    f"discrete action must be an integer in [0, 3], got {action!r}"
                ) from None
            if not 0 <= a < len(DISCRETE_ACTIONS) or a != action:
                raise ValueError(f"discrete action must be an integer in [0, 3], got {action!r}")
            fwd, sign = DISCRETE_ACTIONS[a]
            cfg = self.config
            turn_frac = min(
                1.0,
                math.radians(cfg.discrete_turn_deg)
                / (cfg.max_turn_rate_radps * cfg.decision_period_s),
            )
            return fwd, sign * turn_frac
        a = np.asarray(action)
        if a.shape != (2,):
            raise ValueError(f"action must have shape (2,) [forward, turn], got shape {a.shape}")
        f, t = (float(v) for v in a.tolist())
        if not (math.isfinite(f) and math.isfinite(t)):
            raise ValueError(f"action must be finite, got {a.tolist()}")
        return min(max(f, -1.0), 1.0), min(max(t, -1.0), 1.0)

    def _check_contacts(self) -> str:
        space = self.space
        crater = False
        for shape in self._rover_shapes:
            for hit in space.shape_query(shape):
                idx = self._shape_index[hit.shape]
                if idx not in self._contacts:
                    self._contacts.append(idx)
                if not self._is_crater[idx]:
                    return "collision"
                crater = True
        return "crater" if crater else "running"

    def _outside_map(self, x: float, y: float, heading: float) -> bool:
        """True if any footprint vertex lies outside the field bounds."""
        x0, y0, x1, y1 = self.field.bounds
        c, s = math.cos(heading), math.sin(heading)
        for px, py in FOOTPRINT_VERTICES:
            wx, wy = x + c * px - s * py, y + s * px + c * py
            if not (x0 <= wx <= x1 and y0 <= wy <= y1):
                return True
        return False

    # ---------------------------------------------------------------- sensing
    def _sense(self) -> None:
        """Update the believed pose and the current detections."""
        cfg = self.config
        rng = self.np_random
        x, y, th = self._pose
        if cfg.localization_noise_m > 0 or cfg.localization_noise_rad > 0:
            z = rng.standard_normal(3)
            bx = x + cfg.localization_noise_m * z[0]
            by = y + cfg.localization_noise_m * z[1]
            bth = wrap_angle(th + cfg.localization_noise_rad * z[2])
        else:
            bx, by, bth = x, y, th
        self._believed = (bx, by, bth)

        if self._oracle:
            obs = self._obstacles
            if obs.shape[0] == 0:
                self._meas = []
            else:
                dx, dy = obs[:, 0] - x, obs[:, 1] - y
                d = np.hypot(dx, dy)
                order = np.argsort(d - obs[:, 2], kind="stable")
                bearing = np.arctan2(dy, dx) - th
                bearing = (bearing + np.pi) % (2 * np.pi) - np.pi
                self._meas = list(
                    zip(order.tolist(), d[order].tolist(), bearing[order].tolist(),
                        obs[order, 2].tolist(), strict=True)
                )  # fmt: skip
            return
        index = self._shape_index
        candidates = [
            index[q.shape] for q in self.space.point_query((x, y), self._range_m, _QUERY_OBSTACLES)
        ]
        seen = visible_obstacles(
            self._obstacle_list, self._occludes, candidates, self._pose, self._range_m,
            self._fov_rad,
        )  # fmt: skip
        if self._noise is not None:
            self._meas = self._noise.measure(rng, seen, self._obstacles[:, 2])
        else:
            ol = self._obstacle_list
            self._meas = [(i, d, b, ol[i][2]) for i, d, b in seen]

    def _observation(self) -> dict[str, np.ndarray]:
        bx, by, bth = self._believed
        gx, gy = self._goal
        gd = math.hypot(gx - bx, gy - by)
        gb = wrap_angle(math.atan2(gy - by, gx - bx) - bth)
        k = self.config.max_detections
        det = np.zeros((3, k), np.float32)
        mask = np.zeros(k, np.float32)
        meas = self._meas[:k]
        if meas:
            n = len(meas)
            det[:, :n] = np.array([(d, b, r) for _, d, b, r in meas], np.float32).T
            mask[:n] = 1.0
            np.clip(det[0, :n], 0.0, self._range_max, out=det[0, :n])
            np.clip(det[2, :n], 0.0, MAX_OBSTACLE_RADIUS_M, out=det[2, :n])
        lx, ly = self._pose_low
        hx, hy = self._pose_high
        return {
            "goal": np.array([min(gd, self._goal_dist_max), gb], np.float32),
            "pose": np.array([min(max(bx, lx), hx), min(max(by, ly), hy), bth], np.float32),
            "detection_range_m": det[0],
            "detection_bearing_rad": det[1],
            "detection_radius_m": det[2],
            "detection_mask": mask,
        }

    def _info(self, terms: dict[str, float], slip: Any) -> dict[str, Any]:
        bx, by, bth = self._believed
        meas = self._meas
        if meas:
            arr = np.array([(d, b, r) for _, d, b, r in meas])
            ang = bth + arr[:, 1]
            world = np.column_stack(
                (bx + arr[:, 0] * np.cos(ang), by + arr[:, 0] * np.sin(ang), arr[:, 2])
            )
        else:
            world = np.zeros((0, 3))
        return {
            "status": self._status,
            "pose": np.array(self._pose),
            "believed_pose": np.array(self._believed),
            "detections": world,
            "detected_ids": np.array([m[0] for m in meas], dtype=np.int64),
            "distance_m": self._distance_m,
            "goal_distance_m": self._goal_dist,
            "reward_terms": terms,
            "slip": {
                "longitudinal_ratio": slip.longitudinal_ratio if slip else 0.0,
                "lateral_m": slip.lateral_m if slip else 0.0,
                "heading_rad": slip.heading_rad if slip else 0.0,
            },
            "contacts": list(self._contacts),
            "steps": self._steps,
        }

    # -------------------------------------------------------------- rendering
    def set_render_overlay(self, paths: Mapping[str, np.ndarray]) -> None:
        """Polylines (name -> (M, 2) world metres) drawn by `render`, e.g. planned paths."""
        self._overlay = {
            k: np.asarray(v, dtype=np.float64).reshape(-1, 2) for k, v in paths.items()
        }

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without a render_mode; make the env with "
                'render_mode="rgb_array" or "human"'
            )
            return None
        if self.field is None:
            raise RuntimeError("call reset() before render()")
        from lunar_nav_env.rendering import Renderer

        if self._renderer is None or self._renderer.field is not self.field:
            if self._renderer is not None:
                self._renderer.close()
            self._renderer = Renderer(self.field, human=self.render_mode == "human")
        frame = self._renderer.draw(
            pose=self._pose,
            trail=self._trail,
            detections=self._info({}, None)["detections"],
            camera_range_m=self._range_m,
            camera_fov_rad=self._fov_rad,
            overlay=self._overlay,
            status=self._status,
        )
        if self.render_mode == "human":
            self._renderer.show(self.metadata["render_fps"])
            return None
        return frame

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state

    # ------------------------------------------------------------- accessors
    @property
    def pose(self) -> tuple[float, float, float]:
        """True pose (x_m, y_m, heading_rad)."""
        return self._pose

    @property
    def status(self) -> str:
        return self._status

    @property
    def trail(self) -> np.ndarray:
        """(T, 2) true positions after reset and after every step."""
        return np.asarray(self._trail)
