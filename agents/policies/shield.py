"""`SafetyShield`: the planners' executor safety layer around any policy (``safe:NAME``).

Every planner of the benchmark drives through `PlannerPolicy`, whose safety layer
(`agents.policies.safety`) refuses a step that would bring the rover disc closer to a
remembered obstacle than its threshold, or sweep it over ground the camera never looked at,
and answers with a look, a slower step, a skirt, a turn, a step back or a stop. A learned
policy evaluated without it is judged on a harder task than the planners. ``safe:POLICY``
(say ``safe:sb3:bc_dagger_ppo``) runs POLICY's action through *the same code*: the
shield keeps its own obstacle memory and seen map, built like `PlannerPolicy`'s from the
observation alone (the believed pose, never the truth), and calls `PlannerPolicy._guard`,
the responses of the planners' executor, on every command. This is shielding in the sense
of Alshiekh et al. 2018 ("Safe Reinforcement Learning via Shielding"), used here at
evaluation time only: the wrapped policy never learns about the shield, and sees only the
observations that follow the shield's commands.

What differs from a planner:

* The remembered-obstacle check runs on every command, the unseen-ground check only on
  steps backwards (the camera looks ahead; a step back goes where it may never have
  looked, and the planners never command one). A planner that the unseen-ground check
  stops in front of ground it cannot look at (in the shadow of a remembered obstacle)
  replans and takes another way; a learned policy repeats its command from the same
  observation and ends up turning on the spot. The agents' contacts are with obstacles
  they had detected (nearly all of `sb3:bc_dagger_ppo`'s on the evaluation maps),
  which the remembered-obstacle check covers.
* Where every response of the planners' executor fails, a planner stops and replans; the
  shield steps the other way at half speed, else turns in place (always safe: the disc
  stays where it is), so that the next observation differs: a learned policy would
  repeat a stopped command forever (and may command a step backwards into an obstacle,
  which the planners' responses do not expect). Nothing but the env's time limit ends a
  shielded episode early. The shield's replan requests are ignored (there is no path).
* The wrapped policy's decision time (`decision_time_s`) is its own, without the shield's
  checks, as a planner's T_c is its planning calls without the safety layer.

These choices were made on validation maps (seeds 4 000 000-4 000 039 of A and C, paper
and closed fields: 160 episodes, `virtual` sensor, slip 1.0) with `sb3:bc_dagger_ppo`:
unshielded it reached 147 of them (9 contacts, 4 timeouts); with the unseen-ground check on every
command 70 (90 timeouts); with these rules 159 (one timeout). A first version without
the escapes stopped the rover for good on 21 of 30 test maps.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from agents.policies.batching import per_env


class SafetyShield:
    """`inner`'s actions through the planners' safety layer, with SB3's ``predict``.

    Args:
        inner: a policy with SB3's ``predict`` (one env or a VecEnv batch).
        env: the reset env it drives (the shield takes its gait, camera, slip and map).
        name: the wrapped policy's name (for `params`).
    """

    def __init__(self, inner: Any, env: Any, name: str) -> None:
        from agents.policies.planner_policy import PlannerPolicy

        self.inner, self.inner_name = inner, name
        # The host provides the executor: margins, safety layer, per-env memory and seen map,
        # and `_guard`. Its planner is never called.
        self._host = PlannerPolicy.for_env(env, "rapf")

    # ------------------------------------------------------------------ contract
    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """The wrapped policy's action for each env, made safe (one observation or a batch)."""
        action, state = self.inner.predict(observation, state, episode_start, deterministic)
        action = np.asarray(action, dtype=np.float32)
        batched, items = per_env(observation, episode_start)
        out = [
            self._shield(i, obs, action[i] if batched else action, start) for i, obs, start in items
        ]
        return (np.stack(out) if batched else out[0]), state

    def _shield(
        self, index: int, observation: dict[str, np.ndarray], action: np.ndarray, start: bool
    ) -> np.ndarray:
        host = self._host
        ep = host.episode(index)
        ep.cache.clear()
        x, y, th = (float(v) for v in observation["pose"])
        if start or ep.step_count == 0:
            ep.reset(host.planner, (x, y, th))
        ep.memory.update(observation)
        if not host.margins.perfect_sensor:
            host._record_sightings(ep, observation, x, y, th)
        if ep.seen is not None:
            ep.seen.update((x, y, th))
        ep.step_count += 1
        if ep.error_flag is not None:
            return np.zeros(2, np.float32)
        pose = (x, y, th)
        stops = ep.interventions["stop"]
        # The unseen-ground check for steps backwards only (see the module docstring).
        seen, backwards = ep.seen, float(action[0]) < 0.0
        if not backwards:
            ep.seen = None
        try:
            out = host._guard(ep, pose, action)
        finally:
            ep.seen = seen
        if ep.interventions["stop"] == stops:
            return out
        # The planners' responses all failed: a planner would replan, a learned policy would
        # repeat its command from the same observation. Step the other way at half speed
        # (the planners' responses assume a forward command; a learned one may back into
        # an obstacle), else turn in place (always safe: the disc stays where it is), so
        # that the next observation differs.
        f, t = float(action[0]), float(action[1])
        escapes = [("back", (-0.5 * np.sign(f), 0.0))] if f != 0.0 else []
        escapes.append(("turn", (0.0, float(np.copysign(1.0, t)) if abs(t) > 1e-3 else 1.0)))
        thresholds = host._margins_m(ep, "threshold")
        for kind, cmd in escapes:
            a = np.array(cmd, np.float32)
            if host.safety.check(pose, a, ep.memory.discs, thresholds, ep.seen).ok:
                ep.interventions["stop"] -= 1
                ep.blocked_steps -= 1
                ep.error_flag = ep.stop_cause = None
                ep.interventions[kind] += 1
                return a
        return out

    # ---------------------------------------------------------- what the loop reads
    def episode(self, index: int = 0) -> Any:
        """The shield's state of env `index` (memory, seen map, interventions, stop cause)."""
        return self._host.episode(index)

    @property
    def error_flag(self) -> str | None:
        return self._host.episode(0).error_flag

    @property
    def gave_up(self) -> bool:
        return self.error_flag is not None

    @property
    def interventions(self) -> dict[str, int]:
        """How often the shield replaced the wrapped policy's command in env 0, by response."""
        return dict(self._host.episode(0).interventions)

    @property
    def decision_time_s(self) -> float | None:
        """The wrapped policy's own decision time (see the module docstring)."""
        return getattr(self.inner, "decision_time_s", None)

    @property
    def decisions(self) -> int:
        return int(getattr(self.inner, "decisions", 0))

    def params(self) -> dict[str, Any]:
        """What identifies this policy in a benchmark store."""
        from agents.policies import policy_params

        host = self._host
        return {
            "shield": {
                "adapter": {
                    "max_blocked_steps": host.adapter.max_blocked_steps,
                    "size_margin": host.adapter.size_margin,
                    "size_p": host.adapter.size_p,
                    "slip_margin": host.adapter.slip_margin,
                },
                "step_slip_m": host.margins.step_slip_m,
            },
            "inner": {"name": self.inner_name, **policy_params(self.inner)},
        }


__all__ = ["SafetyShield"]
