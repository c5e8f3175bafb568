"""`PlannerPolicy`: any planner of `planners.PLANNERS` as a scripted policy for LunarNav.

This is the one place where a planner meets observations, and the loop around every planner
is the same. Each step, for each env of a batch, it

1. turns the current detections (range, bearing, radius relative to the believed pose)
   into world-frame discs and merges them into its obstacle memory
   (`lunar_nav_env.memory.ObstacleMemory`), and marks what the camera saw in its seen map
   (`agents.policies.safety.SeenMap`);
2. replans from the believed position when it has no path, when an obstacle was added to
   memory (the paper recomputes "every time an obstacle is detected"; ``replan="blocked"``
   replans only when the memory now blocks the remaining path; ``replan="every_step"``
   replans at every step, which makes the action a function of the memory and the
   believed pose alone: the rule of the DAgger expert, `agents.rl.imitation`), when a
   re-estimated obstacle now blocks the remaining path (a large crater grows as more of
   it is seen),
   when slip has pushed the rover more than ``max_deviation_m`` off the path, or when the
   safety layer had to stop a step;
3. follows the path with a walk-and-turn controller suited to the hexapod gait: pure
   pursuit on the first path vertex at least ``lookahead_m`` ahead, or on an earlier one
   where the straight chord to it would enter an obstacle as the planner saw it; if the
   heading error exceeds ``turn_in_place_rad`` it turns in place, otherwise it walks at
   full speed while steering;
4. runs the command through the safety layer (`agents.policies.safety`), the same for every
   planner. A step whose swept disc would enter ground the camera never looked at is first
   tried with less turn (turning while walking swings the disc's side outward), else
   becomes a *look*: a turn in place (always safe: the disc stays put) that brings the
   farthest unseen point on the nearer side ``LOOK_INSIDE_RAD`` inside the cone, continued
   over the next steps (at most ``MAX_LOOKS`` looks before the next step forward). A step
   that would bring the rover disc closer to a remembered obstacle than the safety
   threshold is slowed to 1/2 or 1/4, else becomes a *skirt* (turn in place until the
   obstacle lies ``SKIRT_RAD`` off the heading, then one straight step), else a turn in
   place toward the path, else a short step back, else a stop; after a turn, a step back
   or a stop the path is replanned. A rover stopped for ``max_blocked_steps`` steps in a
   row gives up with ``"timeout"`` (`EpisodeState.stop_cause`
   ``"blocked"``). Every response is counted in `EpisodeState.interventions`.

Margins (`agents.policies.margins`, derived there from the env's sensor and slip model, the
same for every planner): each remembered obstacle is inflated by its size margin (zero for
the perfect sensors) plus the slip margin; the map bounds are inset by the rover radius plus
the slip margin; the goal disc is shrunk by ``goal_inset_frac`` of its radius so that the
walked path really ends inside it. If a planning call fails, it is repeated once with the
slip margin lowered to the safety layer's threshold (a gap can be wide enough for the rover
and the one-step slip, but not for the full tracking allowance); both calls are logged.

Execution safeguard (the paper's): after each plan, the time to walk it is estimated from
the path length at full speed plus the turning time at the full turn rate, with a 100 %
margin (``time_margin`` 2); if the rover has not reached the goal by then, `error_flag`
becomes ``"timeout"``. A planner that fails sets `error_flag` to its status
(``"local_minimum"``, ``"no_path"``, ``"timeout"``) and the policy stops (zero action): it
never pretends.

Every planning call is recorded in `plan_log` (step, elapsed_s, n_potential_evals,
n_expansions, status, path length, path), from which the paper's planning time T_c (the sum
over calls) is computed.

SB3's contract: `predict(observation, state, episode_start, deterministic)` takes one
observation (a dict of unbatched arrays) or a batch from a VecEnv of any size (a dict of
arrays with a leading env axis), keeps a separate memory, path and seen map per env index,
and resets env ``i`` where ``episode_start[i]`` is true. The policy is deterministic, so
both values of ``deterministic`` give the same action. `plan_log`, `error_flag`, `gave_up`,
`memory`, `path`, `overlay()` and `planning_time_s` describe env 0 (the unbatched case);
`episode(i)` gives env ``i``'s state.

Adapter settings per planner (`ADAPTER_DEFAULTS`): the pure-pursuit lookahead, the
turn-in-place threshold and the deviation that triggers a replan are tuned per planner by
`scripts/tune_loop.py` (one Optuna study per planner, equal budgets; records under
``docs/tuning/``): APF's and CRBAPF*'s are their studies' best, RVF's and RAPF's studies kept
the shared values of `AdapterParams`; A*, D* Lite and Field D* (not tuned) use the shared
values. The margins, the safety layer, the replanning rule and the safeguards are
the same for every planner and not tuned.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from agents.policies.batching import per_env
from agents.policies.margins import P_SIZE, Margins
from agents.policies.safety import SafetyLayer, SeenMap
from lunar_nav_env.config import LunarNavConfig
from lunar_nav_env.memory import ObstacleMemory
from lunar_nav_env.rover import ROVER_RADIUS_M
from lunar_nav_env.sensing import wrap_angle
from planners import PLANNERS, PlanningProblem, PlanResult, make_planner
from planners.base import Planner
from planners.descent import ProgressMonitor
from planners.geometry import first_blocked_segment, point_segment_distance, segment_hits_circles
from planners.params import Params, param

REPLAN_RULES = ("new_obstacle", "blocked", "every_step")
SIZE_MARGIN_RULES = ("sensor", "fixed", "none")
#: The harness before the margins were derived: 0.05 m + 10 % of the radius for every
#: sensor, retried at half (kept for the ablation, ``size_margin="fixed"``).
FIXED_MARGIN_M = 0.05
FIXED_MARGIN_FRAC = 0.10
#: Obstacles within this distance (m, surface) of the rover may justify a re-measurement.
REMEASURE_RADIUS_M = 1.5
#: A remembered obstacle near the rover whose planning inflation shrank by more than this
#: since the plan (more sightings) triggers a replan (m).
SHRINK_REPLAN_M = 0.03
#: Gap (m) between the rover's disc and a remembered disc cut back to clear the rover's
#: position before planning (`PlannerPolicy._planning_obstacles`), and the radius of the
#: smallest disc a cut leaves.
CUT_GAP_M = 1e-3
#: The safety layer's responses (see the module docstring), counted per episode.
INTERVENTIONS = ("look", "ease", "slow", "skirt", "turn", "back", "stop")
#: A skirt turns the rover until the obstacle it closes on lies this far off its heading.
SKIRT_RAD = math.radians(95.0)
#: Looks (turns in place toward unseen ground) allowed before the next step forward.
MAX_LOOKS = 6
#: A look brings the unseen point this far inside the edge of the camera cone (rad).
LOOK_INSIDE_RAD = math.radians(15.0)


@dataclass(frozen=True)
class AdapterParams(Params):
    """Settings of the loop around a planner (frozen, validated; SI units).

    Attributes:
        replan: ``"new_obstacle"`` (the paper's rule), ``"blocked"`` or ``"every_step"``
            (the DAgger expert's: a plan from the current pose at every step).
        lookahead_m: pure-pursuit lookahead distance (m).
        turn_in_place_rad: heading error above which the rover turns in place (rad).
        max_deviation_m: distance from the path that triggers a replan (m).
        time_margin: multiplier of the walking-time estimate (2.0 = the paper's 100 %).
        merge_radius_m: base distance for merging repeated sightings (m).
        goal_inset_frac: planning aims at the goal disc shrunk by this fraction of its
            radius (0.3: 0.15 m for the paper's 0.5 m disc, 1.5 cm for a 5 cm target).
        size_margin: ``"sensor"`` (derived from the sensor noise, `agents.policies.margins`),
            ``"fixed"`` (the old 0.05 m + 10 % of the radius for every sensor, retried at half;
            replaces the slip margin too) or ``"none"``.
        size_p: exceedance probability of the size margin per obstacle and direction
            (`agents.policies.margins.P_SIZE`, 0.02: chosen on tuning seeds there).
        slip_margin: add the slip margin derived from the slip model.
        safety_layer: run every command through the safety layer.
        max_blocked_steps: consecutive steps stopped by the safety layer before giving up.
        remeasure_steps: with a noisy sensor, failed plans answered by standing still to
            measure again before the failure counts (see `_worth_remeasuring`).
        stall_steps, stall_progress_m: the rover gives up (``"timeout"``, stop cause
            ``"stalled"``) when the safety layer has replaced the follower's command on
            ``stall_steps`` steps since its distance to the goal last dropped by
            ``stall_progress_m`` (a rover that the layer keeps turning away); steps that
            follow the plan do not count (the paper's walking deadline governs them).
    """

    replan: str = param("new_obstacle", choices=REPLAN_RULES)
    lookahead_m: float = param(0.30, positive=True)
    turn_in_place_rad: float = param(0.5, positive=True, high=math.pi)
    max_deviation_m: float = param(0.30, positive=True)
    time_margin: float = param(2.0, positive=True)
    merge_radius_m: float = param(0.10, nonnegative=True)
    goal_inset_frac: float = param(0.30, nonnegative=True, high=0.9)
    size_margin: str = param("sensor", choices=SIZE_MARGIN_RULES)
    size_p: float = param(P_SIZE, positive=True, high=0.5)
    slip_margin: bool = param(True, choices=(True, False))
    safety_layer: bool = param(True, choices=(True, False))
    max_blocked_steps: int = param(40, integer=True, low=1)
    remeasure_steps: int = param(8, integer=True, nonnegative=True)
    stall_steps: int = param(100, integer=True, low=1)
    stall_progress_m: float = param(0.5, positive=True)


#: Adapter settings per planner key (the tuned values; see `AdapterParams`).
ADAPTER_DEFAULTS: dict[str, AdapterParams] = {
    # The in-loop Optuna studies (`scripts/tune_loop.py`, records in docs/tuning/), rounded
    # to 4 significant digits; RVF's best trial was its trial 0, the shared defaults.
    "apf": AdapterParams(lookahead_m=0.3367, turn_in_place_rad=0.7836, max_deviation_m=0.3657),
    "rvf": AdapterParams(),
    "crbapf_star": AdapterParams(
        lookahead_m=0.5995, turn_in_place_rad=0.3494, max_deviation_m=0.5407
    ),
    "rapf": AdapterParams(),
    "a_star": AdapterParams(),
    "d_star_lite": AdapterParams(),
    "field_d_star": AdapterParams(),
    "visibility": AdapterParams(),
}


@dataclass
class PlanRecord:
    """One planning call made during an episode."""

    step: int
    elapsed_s: float
    n_potential_evals: int
    n_expansions: int
    status: str
    path_length_m: float
    n_obstacles_known: int
    path: np.ndarray = field(repr=False)


class EpisodeState:
    """What the policy keeps about one env's current episode (reset at its start)."""

    def __init__(self, policy: PlannerPolicy) -> None:
        self.memory = ObstacleMemory(policy.adapter.merge_radius_m)
        self.seen = (
            SeenMap(
                policy.env_config.camera_range,
                policy.env_config.camera_fov_rad,
                everything_seen=policy.env_config.sensor == "oracle",
            )
            if policy.adapter.safety_layer
            else None
        )
        self.reset(policy.planner, None)

    def reset(self, planner: Planner, start_pose: tuple[float, float, float] | None) -> None:
        self.memory.reset()
        if self.seen is not None:
            self.seen.reset(start_pose)
        self.planner = planner.for_episode()
        self.path: np.ndarray | None = None
        self.path_margin = "full"
        self.target_idx = 0
        self.plan_log: list[PlanRecord] = []
        self.error_flag: str | None = None
        self.stop_cause: str | None = None
        self.step_count = 0
        self.deadline_step: float = math.inf
        self.goal_xy = (math.nan, math.nan)
        self.force_replan = False
        self.cache: dict = {}  # per-step values (inflated obstacles, margins)
        self.blocked_steps = 0
        self.remeasures = 0
        self.size_var = np.zeros(0)  # per remembered obstacle: sum of its sightings' sigma^2
        self.plan_inflation = np.zeros(0)  # per obstacle: its planning inflation at the plan
        self.look_heading: float | None = None
        self.look_dir = 1.0
        self.skirt = False
        self.progress: ProgressMonitor | None = None
        self.last_intervened = False
        self.n_looks = 0
        #: How often the safety layer replaced the follower's command, by response.
        self.interventions = dict.fromkeys(INTERVENTIONS, 0)


class PlannerPolicy:
    """A planner driving the rover, with SB3's ``predict`` contract (one env or a VecEnv).

    Args:
        planner: a registry name (``"rapf"``, ``"a_star"``, ...) or a `Planner` instance.
        params: the adapter settings (kept as `adapter`); default `ADAPTER_DEFAULTS` of the
            planner's key.
        env_config: the env's configuration (sensor, slip, gait), from which the margins
            and the safety layer follow; default `LunarNavConfig()` (virtual, slip 1).
        goal_radius_m: radius of the goal disc (the observation gives only its centre).
        bounds: map bounds (x_min, y_min, x_max, y_max) in metres.
        planner_params: keyword arguments for `make_planner` when `planner` is a name.
        **overrides: `AdapterParams` fields to change (``replan="blocked"``, ...).
    """

    def __init__(
        self,
        planner: str | Planner = "rapf",
        params: AdapterParams | None = None,
        *,
        env_config: LunarNavConfig | None = None,
        goal_radius_m: float = 0.5,
        bounds: tuple[float, float, float, float] = (0.0, 0.0, 30.0, 30.0),
        planner_params: dict | None = None,
        **overrides: object,
    ) -> None:
        self.planner = (
            make_planner(planner, **(planner_params or {})) if isinstance(planner, str) else planner
        )
        self.key = planner if isinstance(planner, str) else _registry_key(self.planner)
        base = params if params is not None else ADAPTER_DEFAULTS.get(self.key, AdapterParams())
        self.adapter: AdapterParams = base.replace(**overrides) if overrides else base
        if not (math.isfinite(goal_radius_m) and goal_radius_m > 0):
            raise ValueError(f"goal_radius_m must be a positive number, got {goal_radius_m!r}")
        self.name = self.planner.name
        self.goal_radius_m = float(goal_radius_m)
        self.bounds = tuple(float(b) for b in bounds)
        self.env_config = env_config if env_config is not None else LunarNavConfig()
        cfg = self.env_config
        self.max_speed_mps = cfg.max_speed_mps
        self.max_turn_rate_radps = cfg.max_turn_rate_radps
        self.decision_period_s = cfg.decision_period_s
        self.margins = Margins.for_config(cfg, self.adapter.lookahead_m, self.adapter.size_p)
        self.safety = SafetyLayer(
            cfg.max_speed_mps,
            cfg.max_turn_rate_radps,
            cfg.decision_period_s,
            cfg.n_substeps,
            self.margins.step_slip_m,
        )
        self._episodes: list[EpisodeState] = [EpisodeState(self)]

    @classmethod
    def for_env(cls, env, planner: str | Planner = "rapf", **kwargs) -> PlannerPolicy:
        """Build a policy with the configuration, goal radius and bounds of `env`.

        The env must have been reset (its field gives the goal radius and bounds).
        """
        u = env.unwrapped
        if getattr(u, "field", None) is None:
            raise ValueError("reset the env before PlannerPolicy.for_env (it reads the field)")
        return cls(
            planner,
            env_config=u.config,
            goal_radius_m=u.field.goal_radius_m,
            bounds=u.field.bounds,
            **kwargs,
        )

    # ------------------------------------------------------------ episode state
    def episode(self, index: int = 0) -> EpisodeState:
        """The state of env `index`'s current episode."""
        while len(self._episodes) <= index:
            self._episodes.append(EpisodeState(self))
        return self._episodes[index]

    def reset(self, index: int | None = None) -> None:
        """Forget env `index`'s episode (every env's if None); done at ``episode_start``."""
        for i in range(len(self._episodes)) if index is None else (index,):
            self.episode(i).reset(self.planner, None)

    @property
    def replan(self) -> str:
        """The replanning rule (``adapter.replan``)."""
        return self.adapter.replan

    @property
    def plan_log(self) -> list[PlanRecord]:
        return self._episodes[0].plan_log

    @property
    def error_flag(self) -> str | None:
        return self._episodes[0].error_flag

    @property
    def gave_up(self) -> bool:
        return self._episodes[0].error_flag is not None

    @property
    def path(self) -> np.ndarray | None:
        return self._episodes[0].path

    @property
    def memory(self) -> np.ndarray:
        """(M, 3) remembered obstacle discs x_m, y_m, radius_m of env 0 (world, believed)."""
        return self._episodes[0].memory.discs

    @property
    def step_count(self) -> int:
        return self._episodes[0].step_count

    @property
    def goal_xy(self) -> tuple[float, float]:
        return self._episodes[0].goal_xy

    @property
    def planning_time_s(self) -> float:
        """T_c of env 0: total planning time of the episode so far."""
        return float(sum(r.elapsed_s for r in self.plan_log))

    @property
    def n_potential_evals(self) -> int:
        return int(sum(r.n_potential_evals for r in self.plan_log))

    def overlay(self) -> dict[str, np.ndarray]:
        """Polylines for `LunarNavEnv.set_render_overlay` (env 0)."""
        return {} if self.path is None else {"planned": self.path}

    # ------------------------------------------------------------------ predict
    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: object = None,
        episode_start: np.ndarray | bool | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, object]:
        """Return ``(action, state)`` for one observation or a VecEnv batch (see above)."""
        batched, items = per_env(observation, episode_start)
        actions = [self._act(i, obs, start) for i, obs, start in items]
        return (np.stack(actions) if batched else actions[0]), state

    # ---------------------------------------------------------------- internals
    def _act(self, index: int, observation: dict[str, np.ndarray], start: bool) -> np.ndarray:
        ep = self.episode(index)
        ep.cache.clear()
        x, y, th = (float(v) for v in observation["pose"])
        if start:
            ep.reset(self.planner, (x, y, th))
        elif ep.step_count == 0 and ep.seen is not None and ep.seen.start_xy is None:
            ep.seen.reset((x, y, th))  # first call without episode_start: this is the start
        gd, gb = (float(v) for v in observation["goal"])
        ep.goal_xy = (x + gd * math.cos(th + gb), y + gd * math.sin(th + gb))
        added, moved = ep.memory.update(observation)
        if not self.margins.perfect_sensor:
            self._record_sightings(ep, observation, x, y, th)
        if ep.seen is not None:
            ep.seen.update((x, y, th))
        stop = np.zeros(2, np.float32)
        if ep.error_flag is None and ep.step_count > ep.deadline_step:
            ep.error_flag = "timeout"
            ep.stop_cause = "deadline"
        goal_dist = float(observation["goal"][0])
        if ep.progress is None:
            ep.progress = ProgressMonitor(
                goal_dist, self.adapter.stall_steps, self.adapter.stall_progress_m
            )
        elif ep.error_flag is None and ep.last_intervened:
            # Only steps whose command the safety layer replaced count towards a stall: a
            # rover following its plan, however roundabout, is governed by the deadline.
            if ep.progress.update(goal_dist):
                ep.error_flag = "timeout"
                ep.stop_cause = "stalled"
        elif goal_dist <= ep.progress.ref - ep.progress.progress_m:
            ep.progress.update(goal_dist)
        ep.last_intervened = False
        if ep.error_flag is None and (ep.force_replan or self._needs_plan(ep, added, moved, x, y)):
            ep.force_replan = False
            self._plan(ep, x, y, th)
        if ep.error_flag is not None or ep.path is None:  # gave up, or re-measuring
            ep.step_count += 1
            return stop
        action = self._follow(ep, x, y, th)
        if self.adapter.safety_layer:
            guarded = self._guard(ep, (x, y, th), action)
            ep.last_intervened = guarded is not action
            action = guarded
        ep.step_count += 1
        return action

    def _record_sightings(
        self, ep: EpisodeState, observation: dict, x: float, y: float, th: float
    ) -> None:
        """Add each detection's variance to the remembered obstacle it was merged into."""
        n = len(ep.memory)
        if ep.size_var.shape[0] < n:
            ep.size_var = np.concatenate([ep.size_var, np.zeros(n - ep.size_var.shape[0])])
        mask = np.asarray(observation["detection_mask"]) > 0.5
        if not mask.any():
            return
        rng = np.asarray(observation["detection_range_m"], dtype=np.float64)[mask]
        ang = th + np.asarray(observation["detection_bearing_rad"], dtype=np.float64)[mask]
        rad = np.asarray(observation["detection_radius_m"], dtype=np.float64)[mask]
        mem = ep.memory.discs
        d = np.hypot(
            (x + rng * np.cos(ang))[:, None] - mem[:, 0],
            (y + rng * np.sin(ang))[:, None] - mem[:, 1],
        )
        var = self.margins.sighting_var_m2(rad, np.maximum(rng - rad, 0.0))
        np.add.at(ep.size_var, np.argmin(d, axis=1), var)

    def _margins_m(self, ep: EpisodeState, level: str) -> np.ndarray:
        """Per-obstacle inflation: ``"full"`` for planning, ``"fallback"`` for the retry,
        ``"threshold"`` for the safety layer (see the module docstring); cached per step."""
        key = ("margin", level)
        hit = ep.cache.get(key)
        if hit is None:
            hit = ep.cache[key] = self._compute_margins_m(ep, level)
        return hit

    def _compute_margins_m(self, ep: EpisodeState, level: str) -> np.ndarray:
        mem = ep.memory
        r = mem.discs[:, 2]
        p = self.adapter
        if p.size_margin == "fixed":
            # The old rule: 0.05 m + 10 % of the radius, retried at half; no other margin.
            full = FIXED_MARGIN_M + FIXED_MARGIN_FRAC * r
            if level == "full":
                return full
            return 0.5 * full if level == "fallback" else np.zeros_like(r)
        size = (
            self.margins.size_from_var(ep.size_var, mem.counts)
            if p.size_margin == "sensor" and not self.margins.perfect_sensor
            else np.zeros_like(r)
        )
        step = self.margins.step_slip_m if p.slip_margin else 0.0
        slip = self.margins.slip_m if p.slip_margin else 0.0
        return size + (slip if level == "full" else step)

    def _planning_obstacles(
        self, ep: EpisodeState, x: float | None = None, y: float | None = None, level: str = "full"
    ) -> np.ndarray:
        """Remembered discs inflated by their margin (see `_margins_m`).

        Given the rover position, an obstacle is cut back where it would put the rover's
        own disc inside it (slip or a noisy sighting can bring the rover closer than the
        margin); a planner would otherwise see its start in collision and report no path
        while the rover is in fact clear. Cached per step.
        """
        key = ("obstacles", level, x is None)
        hit = ep.cache.get(key)
        if hit is not None:
            return hit
        obs = ep.memory.discs.copy()
        obs[:, 2] += self._margins_m(ep, level)
        if x is not None and obs.shape[0]:
            # The rover stands here without touching anything, so no obstacle can reach its
            # disc: a remembered disc that does is a measurement error and is cut back.
            dx, dy = obs[:, 0] - x, obs[:, 1] - y
            dist = np.hypot(dx, dy)
            room = dist - ROVER_RADIUS_M - CUT_GAP_M
            obs[:, 2] = np.where(room < obs[:, 2], np.maximum(room, CUT_GAP_M), obs[:, 2])
            # A sighting whose centre fell inside the rover's own disc (a noisy range and
            # bearing plus a localisation error: the field study's Path 2, camera,
            # repetition 7) cannot be cut back to a positive radius around that centre.
            # It becomes the smallest disc on the same bearing just outside the rover's
            # disc, so the planner still keeps off that side and its start is free.
            inside = np.flatnonzero(room < 0.0)
            if inside.size:
                d = np.maximum(dist[inside], 1e-9)
                ux = np.where(dist[inside] > 1e-9, dx[inside] / d, 1.0)
                uy = np.where(dist[inside] > 1e-9, dy[inside] / d, 0.0)
                out = ROVER_RADIUS_M + 3.0 * CUT_GAP_M
                obs[inside, 0] = x + ux * out
                obs[inside, 1] = y + uy * out
                obs[inside, 2] = CUT_GAP_M
        ep.cache[key] = obs
        return obs

    def _bounds_inset_m(self, level: str) -> float:
        p = self.adapter
        if p.size_margin == "fixed":
            return FIXED_MARGIN_M * (1.0 if level == "full" else 0.5)
        if not p.slip_margin:
            return 0.0
        return self.margins.slip_m if level == "full" else self.margins.step_slip_m

    def _planning_bounds(self, level: str) -> tuple[float, float, float, float]:
        # The planners keep the rover *centre* inside their bounds; the map edge is for the
        # whole footprint, so plan inside bounds inset by the rover radius and the margin.
        inset = ROVER_RADIUS_M + self._bounds_inset_m(level)
        x0, y0, x1, y1 = self.bounds
        return (x0 + inset, y0 + inset, x1 - inset, y1 - inset)

    def _needs_plan(self, ep: EpisodeState, added: bool, moved: bool, x: float, y: float) -> bool:
        if ep.path is None or self.adapter.replan == "every_step":
            return True
        if added and self.adapter.replan == "new_obstacle":
            return True
        if added or moved:
            remaining = np.vstack([(x, y), ep.path[ep.target_idx :]])
            obstacles = self._planning_obstacles(ep, level=ep.path_margin)
            if first_blocked_segment(remaining, obstacles, ROVER_RADIUS_M) >= 0:
                return True
        k = ep.plan_inflation.shape[0]
        if k and not self.margins.perfect_sensor:
            # Sightings shrank the margin of an obstacle near the rover: a shorter path may
            # have opened (the noisy camera's first sightings carry large margins).
            shrunk = ep.plan_inflation - self._margins_m(ep, ep.path_margin)[:k]
            mem = ep.memory.discs[:k]
            near = np.hypot(mem[:, 0] - x, mem[:, 1] - y) - mem[:, 2] <= REMEASURE_RADIUS_M
            cand = np.flatnonzero(near & (shrunk > SHRINK_REPLAN_M))
            if cand.size:
                # ... if the path was bent by it: it passes within the shrinkage of the
                # obstacle as planned (a path that kept well clear would not change).
                was = mem[cand] + np.column_stack(
                    [np.zeros((cand.size, 2)), ep.plan_inflation[cand] + ROVER_RADIUS_M]
                )
                remaining = np.vstack([(x, y), ep.path[ep.target_idx :]])
                d = point_segment_distance(was[:, :2], remaining[:-1], remaining[1:])
                if remaining.shape[0] > 1 and np.any(d.min(axis=0) - was[:, 2] < shrunk[cand]):
                    return True
        i = ep.target_idx
        if i >= 1:
            # Distance from the rover to the segment it is following (scalar: every step).
            (ax, ay), (bx, by) = ep.path[i - 1], ep.path[i]
            dx, dy = bx - ax, by - ay
            den = dx * dx + dy * dy
            t = 0.0 if den == 0 else min(1.0, max(0.0, ((x - ax) * dx + (y - ay) * dy) / den))
            if math.hypot(x - ax - t * dx, y - ay - t * dy) > self.adapter.max_deviation_m:
                return True
        return False

    def _plan(self, ep: EpisodeState, x: float, y: float, th: float) -> None:
        # With the full margin first; if that closes every passage, once more with the
        # fallback (the narrowest gap the safety layer lets the rover walk through).
        for level in ("full", "fallback"):
            result = self._plan_once(ep, x, y, level)
            if result.success:
                break
        if not result.success:
            ep.path = None
            if self._worth_remeasuring(ep, x, y):
                # Sightings average out: stand and look again before concluding.
                ep.remeasures += 1
                ep.force_replan = True
                return
            ep.error_flag = result.status
            ep.stop_cause = "planner"
            return
        ep.remeasures = 0
        ep.plan_inflation = self._margins_m(ep, level).copy()
        ep.path = np.asarray(result.path, dtype=np.float64)
        ep.path_margin = level
        ep.target_idx = 1 if ep.path.shape[0] > 1 else 0
        ep.deadline_step = ep.step_count + self.adapter.time_margin * self._walk_time_steps(ep, th)

    def _worth_remeasuring(self, ep: EpisodeState, x: float, y: float) -> bool:
        """True if a failed plan may be due to a noisy obstacle that more sightings shrink.

        With a noisy sensor, an obstacle seen few times carries a large size margin
        (1/sqrt(n)); a passage it closes may open after a few more looks. Up to
        ``remeasure_steps`` consecutive failed plans are answered by standing still (the
        camera keeps looking ahead) and planning again, while some obstacle within
        ``REMEASURE_RADIUS_M`` still has a size margin above the one-step slip bound.
        """
        if (
            self.margins.perfect_sensor
            or self.adapter.size_margin != "sensor"
            or ep.remeasures >= self.adapter.remeasure_steps
            or not len(ep.memory)
        ):
            return False
        mem = ep.memory.discs
        near = np.hypot(mem[:, 0] - x, mem[:, 1] - y) - mem[:, 2] <= REMEASURE_RADIUS_M
        size = self.margins.size_from_var(ep.size_var, ep.memory.counts)
        return bool(np.any(near & (size > self.margins.step_slip_m)))

    def _plan_once(self, ep: EpisodeState, x: float, y: float, level: str) -> PlanResult:
        gx, gy = ep.goal_xy
        problem = PlanningProblem(
            start=(x, y),
            goal=(gx, gy),
            goal_radius_m=self.goal_radius_m * (1.0 - self.adapter.goal_inset_frac),
            obstacles=self._planning_obstacles(ep, x, y, level),
            rover_radius_m=ROVER_RADIUS_M,
            bounds=self._planning_bounds(level),
            obstacle_ids=np.arange(len(ep.memory)),
        )
        result = ep.planner.plan(problem)
        ep.plan_log.append(
            PlanRecord(
                step=ep.step_count,
                elapsed_s=result.elapsed_s,
                n_potential_evals=result.n_potential_evals,
                n_expansions=result.n_expansions,
                status=result.status,
                path_length_m=result.length_m,
                n_obstacles_known=len(ep.memory),
                path=result.path,
            )
        )
        return result

    def _walk_time_steps(self, ep: EpisodeState, heading: float) -> float:
        """Steps needed to walk the current path at full speed, turning in place at corners."""
        d = np.diff(ep.path, axis=0)
        lengths = np.hypot(d[:, 0], d[:, 1])
        keep = lengths > 1e-9
        angles = np.arctan2(d[keep, 1], d[keep, 0])
        turns = np.abs(np.angle(np.exp(1j * np.diff(np.concatenate([[heading], angles])))))
        seconds = lengths.sum() / self.max_speed_mps + turns.sum() / self.max_turn_rate_radps
        return seconds / self.decision_period_s + 1.0

    def _follow(self, ep: EpisodeState, x: float, y: float, th: float) -> np.ndarray:
        path = ep.path
        n = path.shape[0]
        look = self.adapter.lookahead_m
        # Advance the target past vertices already within the lookahead distance.
        while (
            ep.target_idx < n - 1
            and math.hypot(path[ep.target_idx, 0] - x, path[ep.target_idx, 1] - y) < look
        ):
            ep.target_idx += 1
        # Pure pursuit cuts corners; where the chord to the lookahead vertex would enter an
        # obstacle as the planner saw it (remembered and inflated), aim at an earlier vertex
        # (at worst the previous one, a few centimetres ahead on the path) instead.
        aim = ep.target_idx
        if aim > 0 and len(ep.memory):
            mem = self._planning_obstacles(ep, x, y, ep.path_margin)
            near = mem[np.hypot(mem[:, 0] - x, mem[:, 1] - y) - mem[:, 2] <= look + 0.5]
            if near.shape[0]:
                circles = near + (0.0, 0.0, ROVER_RADIUS_M)
                lo = max(aim - 8, 0)
                if segment_hits_circles(np.array([(x, y)]), path[aim : aim + 1], circles)[0]:
                    js = np.arange(aim, lo - 1, -1)
                    hits = segment_hits_circles(
                        np.broadcast_to((x, y), (js.size, 2)), path[js], circles
                    )
                    clear = np.flatnonzero(~hits)
                    aim = int(js[clear[0]]) if clear.size else int(js[-1])
        tx, ty = path[aim]
        err = wrap_angle(math.atan2(ty - y, tx - x) - th)
        max_turn = self.max_turn_rate_radps * self.decision_period_s
        turn = max(-1.0, min(1.0, err / max_turn))
        if abs(err) > self.adapter.turn_in_place_rad:
            return np.array([0.0, turn], np.float32)
        dist = math.hypot(tx - x, ty - y)
        forward = min(1.0, dist / (self.max_speed_mps * self.decision_period_s) + 0.5)
        return np.array([forward, turn], np.float32)

    def _guard(
        self, ep: EpisodeState, pose: tuple[float, float, float], action: np.ndarray
    ) -> np.ndarray:
        """The safety layer's response to a command (see the module docstring)."""
        discs = ep.memory.discs
        thresholds = self._margins_m(ep, "threshold")
        x, y, th = pose
        max_turn = self.max_turn_rate_radps * self.decision_period_s

        def ok(cmd: tuple[float, float]) -> bool:
            a = np.array(cmd, np.float32)
            return self.safety.check(pose, a, discs, thresholds, ep.seen).ok

        def turn_toward(err: float) -> tuple[float, float]:
            return (0.0, max(-1.0, min(1.0, err / max_turn)))

        if ep.skirt:
            # The step after a skirt turn: walk straight on if that is clear.
            ep.skirt = False
            straight = (max(float(action[0]), 0.5), 0.0)
            if ok(straight):
                ep.interventions["skirt"] += 1
                return np.array(straight, np.float32)
        if ep.look_heading is not None:
            # A look in progress: keep turning, the way it started, to its heading.
            err = wrap_angle(ep.look_heading - th)
            if err * ep.look_dir < -0.02:
                err += ep.look_dir * 2.0 * math.pi
            ep.look_heading = None
            if abs(err) > 0.02 and ok(turn_toward(err)):
                if abs(err) > max_turn:
                    ep.look_heading = wrap_angle(th + err)
                ep.interventions["look"] += 1
                return np.array(turn_toward(err), np.float32)
        verdict = self.safety.check(pose, action, discs, thresholds, ep.seen)
        if verdict.ok:
            if action[0] != 0.0:
                ep.blocked_steps = 0
                ep.n_looks = 0
            return action
        f, t = float(action[0]), float(action[1])
        candidates: list[tuple[str, tuple[float, float]]] = []
        look_rot = None
        if verdict.reason == "unseen":
            if f != 0.0 and t != 0.0:
                # A turn while walking swings the rear of the footprint outward: first try
                # the step with less of it.
                candidates += [("ease", (f, 0.5 * t)), ("ease", (f, 0.0))]
            if ep.n_looks < MAX_LOOKS:
                # Turn so that the farthest unseen point on the nearer side comes
                # LOOK_INSIDE_RAD inside the edge of the cone (a turn in place is always
                # safe: the disc stays where it is).
                b = verdict.unseen_bearing_rad
                half = 0.5 * self.env_config.camera_fov_rad
                look_rot = b - math.copysign(max(0.0, half - LOOK_INSIDE_RAD), b)
                if abs(look_rot) < 0.05:
                    look_rot = math.copysign(0.05, b)
                candidates.append(("look", turn_toward(look_rot)))
            if f > 0.0:
                candidates += [("slow", (0.5 * f, t)), ("slow", (0.25 * f, t))]
        else:
            candidates += [("slow", (0.5 * f, t)), ("slow", (0.25 * f, t))]
            # Skirt: turn in place to the heading nearest the wanted one that no longer
            # closes on the obstacle (SKIRT_RAD from its bearing), then walk straight.
            b = verdict.obstacle_bearing_rad
            if abs(b) < SKIRT_RAD:
                want = t * max_turn
                rots = (b - SKIRT_RAD, b + SKIRT_RAD)
                rot = min(rots, key=lambda r: abs(wrap_angle(r - want)))
                candidates.append(("skirt", turn_toward(wrap_angle(rot))))
            if abs(t) > 1e-3:
                candidates.append(("turn", (0.0, t)))
            candidates.append(("back", (-0.5, 0.0)))
        if verdict.reason == "too_close":
            # The path no longer keeps its margin from the memory as it is now (slip, or a
            # re-estimated obstacle): plan again from here at the next step.
            ep.force_replan = True
        for kind, cmd in candidates:
            if not ok(cmd):
                continue
            if kind == "look":
                ep.n_looks += 1
                ep.look_dir = math.copysign(1.0, look_rot)
                if abs(look_rot) > max_turn:
                    ep.look_heading = wrap_angle(th + look_rot)
            elif kind in ("ease", "slow"):
                ep.blocked_steps = 0
                ep.n_looks = 0
            elif kind == "skirt":
                ep.skirt = True
            else:
                ep.force_replan = True
            ep.interventions[kind] += 1
            return np.array(cmd, np.float32)
        ep.interventions["stop"] += 1
        ep.force_replan = True
        ep.blocked_steps += 1
        if ep.blocked_steps >= self.adapter.max_blocked_steps:
            ep.error_flag = "timeout"
            ep.stop_cause = "blocked"
        return np.zeros(2, np.float32)


def _registry_key(planner: Planner) -> str:
    """The `planners.PLANNERS` key of a planner instance (its class), or ``""``."""
    for key, cls in PLANNERS.items():
        if type(planner) is cls:
            return key
    for key, cls in PLANNERS.items():
        if isinstance(planner, cls):
            return key
    return ""
