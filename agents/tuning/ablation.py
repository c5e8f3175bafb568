"""The harness ablation: each choice of the loop switched off, one at a time.

`VARIANTS` lists the choices. ``"final"`` is the harness as shipped; every other variant
changes exactly one choice from it, for the planners the choice applies to:

* ``size_margin_fixed``: the old size rule, 0.05 m + 10 % of the radius for every sensor
  (retried at half), in place of the margins derived from the sensor and slip model;
* ``no_slip_margin``: no slip margin (obstacles inflated by the size margin only; the
  fallback and the safety threshold lose the one-step slip bound too);
* ``no_safety_layer``: commands go to the env unchecked;
* ``replan_blocked``: replan only when the memory blocks the path, not at every new obstacle
  (the paper's rule);
* ``rvf_no_sense_memory`` (RVF): rotation senses forgotten at every replan;
* ``crbapf_bacteria_radii`` (CRBAPF*): "changing radii" read as growing the bacteria circle
  instead of changing the potential radii;
* ``crbapf_walk_3_steps`` (CRBAPF*): the old random walk of 3 steps.

Each (variant, planner, scenario, seed) episode is stored in an SQLite file as it finishes
(``DIR/ablation.sqlite``); rerunning resumes. The offline success of every planner on the
same maps (every obstacle known, `agents.problems.offline_problem`) is stored as variant
``"offline"``, for the comparison of in-loop and offline reachability.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from statistics import NormalDist
from typing import Any

import numpy as np

from agents.tuning.loop import LoopOutcome, loop_episode, open_store

ABLATION_PLANNERS = ("apf", "rvf", "crbapf_star", "rapf", "a_star")


@dataclass(frozen=True)
class Variant:
    """One harness choice switched off.

    Attributes:
        name: short key.
        label: what it changes, for the table.
        adapter: `AdapterParams` changes.
        planner: planner keyword changes by planner key.
        planners: the planners it applies to (None: all).
    """

    name: str
    label: str
    adapter: dict[str, Any] = field(default_factory=dict)
    planner: dict[str, dict[str, Any]] = field(default_factory=dict)
    planners: tuple[str, ...] | None = None

    def applies_to(self, planner: str) -> bool:
        return self.planners is None or planner in self.planners


VARIANTS: dict[str, Variant] = {
    v.name: v
    for v in (
        Variant("final", "the harness as shipped"),
        Variant(
            "size_margin_fixed",
            "size margin: 0.05 m + 10 % of r for every sensor",
            adapter={"size_margin": "fixed"},
        ),
        Variant("no_slip_margin", "no slip margin", adapter={"slip_margin": False}),
        Variant("no_safety_layer", "no safety layer", adapter={"safety_layer": False}),
        Variant(
            "replan_blocked", "replan only when the path is blocked", adapter={"replan": "blocked"}
        ),
        Variant(
            "rvf_no_sense_memory",
            "RVF forgets its senses at every replan",
            planner={"rvf": {"sense_memory": False}},
            planners=("rvf",),
        ),
        Variant(
            "crbapf_bacteria_radii",
            "CRBAPF*: changing radii = growing the bacteria circle",
            planner={"crbapf_star": {"radii_mode": "bacteria"}},
            planners=("crbapf_star",),
        ),
        Variant(
            "crbapf_walk_3_steps",
            "CRBAPF*: random walk of 3 steps",
            planner={"crbapf_star": {"random_walk_m": 0.6}},
            planners=("crbapf_star",),
        ),
    )
}

#: Not switched-off choices but the candidates of one choice: the camera size margin's
#: exceedance probability ``size_p`` (`agents.policies.margins`), swept on tuning seeds by
#: ``scripts/ablation.py --sensor camera --variants size_p_...`` (docs/tuning/size-margin.md).
#: They are not part of the default ablation run.
TUNING_VARIANTS: dict[str, Variant] = {
    f"size_p_{p:g}": Variant(
        f"size_p_{p:g}",
        f"camera size margin at p = {p:g} (z = {NormalDist().inv_cdf(1 - p):.2f})",
        adapter={"size_p": p},
    )
    for p in (1e-3, 0.01, 0.05, 0.16, 0.31)
}


def variant(name: str) -> Variant:
    """The variant called `name` (`VARIANTS` or `TUNING_VARIANTS`)."""
    return VARIANTS[name] if name in VARIANTS else TUNING_VARIANTS[name]


class AblationStore:
    """The ablation's episodes in SQLite, one row per (variant, planner, scenario, seed)."""

    def __init__(self, path: Path) -> None:
        self.conn = open_store(
            path,
            "CREATE TABLE IF NOT EXISTS episodes (variant TEXT, planner TEXT, scenario TEXT, "
            "seed INTEGER, sensor TEXT, outcome TEXT, cpu_s REAL, "
            "PRIMARY KEY (variant, planner, scenario, seed, sensor))",
        )

    def done(self, sensor: str) -> set[tuple[str, str, str, int]]:
        rows = self.conn.execute(
            "SELECT variant, planner, scenario, seed FROM episodes WHERE sensor=?", (sensor,)
        )
        return {tuple(r) for r in rows}

    def put(self, variant: str, planner: str, sensor: str, outcome: dict, cpu_s: float) -> None:
        self.conn.execute(
            "INSERT OR REPLACE INTO episodes VALUES (?, ?, ?, ?, ?, ?, ?)",
            (
                variant,
                planner,
                outcome["scenario"],
                int(outcome["seed"]),
                sensor,
                json.dumps(outcome),
                cpu_s,
            ),
        )
        self.conn.commit()

    def rows(self, sensor: str) -> list[tuple[str, str, dict, float]]:
        cur = self.conn.execute(
            "SELECT variant, planner, outcome, cpu_s FROM episodes WHERE sensor=?", (sensor,)
        )
        return [(v, p, json.loads(o), w) for v, p, o, w in cur]


def offline_outcome(planner: str, scenario: str, seed: int) -> dict[str, Any]:
    """The planner's offline result on map ``(scenario, seed)`` with every obstacle known."""
    from agents.problems import offline_problem
    from lunar_nav_env.terrain import make_field
    from planners import make_planner

    res = make_planner(planner).plan(
        offline_problem(make_field(scenario, np.random.default_rng(seed)))
    )
    return {
        "scenario": scenario,
        "seed": int(seed),
        "success": bool(res.success),
        "reason": None if res.success else res.status,
        "path_length_m": float(res.length_m),
    }


def tasks(
    variants: list[str], planners: list[str], scenarios: list[str], seeds: range
) -> list[tuple[str, str, str, int]]:
    """Every (variant, planner, scenario, seed) to run, offline results first."""
    out = [("offline", p, sc, s) for p in planners for sc in scenarios for s in seeds]
    for v in variants:
        for p in planners:
            if variant(v).applies_to(p):
                out += [(v, p, sc, s) for sc in scenarios for s in seeds]
    return out


def run_task(task: tuple[str, str, str, int], sensor: str) -> tuple[dict, float]:
    """Run one ablation task; returns (outcome dict, CPU seconds of the task)."""
    name, planner, scenario, seed = task
    t0 = time.process_time()
    if name == "offline":
        out = offline_outcome(planner, scenario, seed)
    else:
        v = variant(name)
        o: LoopOutcome = loop_episode(
            scenario, seed, planner, v.planner.get(planner), v.adapter, sensor=sensor
        )
        out = o.to_dict()
    return out, time.process_time() - t0


def run(
    out_dir: Path,
    variants: list[str],
    planners: list[str],
    scenarios: list[str],
    seeds: range,
    sensor: str = "virtual",
    jobs: int = 1,
    log: Callable[[str], None] = print,
) -> AblationStore:
    """Run every missing task (resumable) and return the store."""
    store = AblationStore(out_dir / "ablation.sqlite")
    todo = [t for t in tasks(variants, planners, scenarios, seeds) if t not in store.done(sensor)]
    log(f"{len(todo)} tasks to run")
    if jobs > 1:
        from joblib import Parallel, delayed

        results = Parallel(n_jobs=jobs, return_as="generator")(
            delayed(run_task)(t, sensor) for t in todo
        )
    else:
        results = (run_task(t, sensor) for t in todo)
    t_start = time.perf_counter()
    for i, (task, (outcome, cpu)) in enumerate(zip(todo, results, strict=True), 1):
        store.put(task[0], task[1], sensor, outcome, cpu)
        if i % 50 == 0 or i == len(todo):
            log(f"{i}/{len(todo)} tasks, {time.perf_counter() - t_start:.0f} s")
    return store


def table(store: AblationStore, sensor: str = "virtual") -> str:
    """Markdown: reachability [%], mean walked length [m] and collisions per variant,
    planner, scenario (``"2 (1 u.)"``: 2 collisions, 1 of them with an obstacle never
    detected before the contact)."""
    data: dict[tuple[str, str, str], list[dict]] = {}
    for name, planner, outcome, _ in store.rows(sensor):
        data.setdefault((name, planner, outcome["scenario"]), []).append(outcome)
    scenarios = sorted({k[2] for k in data})
    planners = [p for p in ABLATION_PLANNERS if any(k[1] == p for k in data)]
    known = [*VARIANTS, *TUNING_VARIANTS]
    variants = ["offline"] + [v for v in known if any(k[0] == v for k in data)]
    head = "| variant | planner | " + " | ".join(
        f"R [%] {sc} | L [m] {sc} | coll. {sc}" for sc in scenarios
    )
    lines = [head + " |", "|" + "---|" * (2 + 3 * len(scenarios))]
    for v in variants:
        label = "offline (every obstacle known)" if v == "offline" else variant(v).label
        for p in planners:
            cells = []
            for sc in scenarios:
                eps = data.get((v, p, sc))
                if not eps:
                    cells += ["", "", ""]
                    continue
                ok = [e for e in eps if e["success"]]
                n_coll = sum(e.get("reason") in ("collision", "crater") for e in eps)
                n_undet = sum(bool(e.get("undetected_contact")) for e in eps)
                length = np.mean([e["path_length_m"] for e in ok]) if ok else float("nan")
                cells += [
                    f"{100 * len(ok) / len(eps):.1f} (n={len(eps)})",
                    f"{length:.2f}",
                    "" if v == "offline" else f"{n_coll}" + (f" ({n_undet} u.)" if n_undet else ""),
                ]
            if any(cells):
                lines.append(f"| {label} | {p} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
