"""The harness ablation: each loop choice switched off, one at a time, per planner.

Runs `agents.tuning.ablation.VARIANTS` (default: all) for APF, RVF, CRBAPF*, RAPF and A* on
``--maps`` maps of each scenario (default 200 of A and C, seeds from 2 200 000: neither the
benchmark's 0-499 nor the tuning seeds, and nothing is chosen on them), plus every
planner's offline success on the same maps, storing each episode under ``--out`` as it
finishes (rerun to resume), then prints the markdown table (and writes it with ``--table``).

Examples::

    nice python scripts/ablation.py --jobs 2                        # the README's table
    python scripts/ablation.py --maps 3 --out runs/ablation-smoke   # cost estimate
    python scripts/ablation.py --table-only --table docs/ablation.md
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from pathlib import Path

from agents.tuning.ablation import (
    ABLATION_PLANNERS,
    TUNING_VARIANTS,
    VARIANTS,
    AblationStore,
    run,
    table,
    tasks,
)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--variants", default=",".join(VARIANTS))
    ap.add_argument("--planners", default=",".join(ABLATION_PLANNERS))
    ap.add_argument("--scenarios", default="A,C")
    ap.add_argument("--maps", type=int, default=200)
    ap.add_argument("--first-seed", type=int, default=2_200_000)
    ap.add_argument("--sensor", default="virtual")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", type=Path, default=Path("runs/ablation"))
    ap.add_argument("--table", type=Path, default=None, help="also write the table here")
    ap.add_argument("--table-only", action="store_true", help="print the table, run nothing")
    args = ap.parse_args(argv)
    if args.first_seed < 500:
        ap.error("--first-seed must leave the benchmark's evaluation seeds 0-499 alone")
    variants = args.variants.split(",")
    unknown = sorted(set(variants) - set(VARIANTS) - set(TUNING_VARIANTS))
    if unknown:
        ap.error(f"unknown variant(s) {unknown}; choose from {[*VARIANTS, *TUNING_VARIANTS]}")
    planners, scenarios = args.planners.split(","), args.scenarios.split(",")
    seeds = range(args.first_seed, args.first_seed + args.maps)
    t0 = time.perf_counter()
    if args.table_only:
        store = AblationStore(args.out / "ablation.sqlite")
    else:
        store = run(args.out, variants, planners, scenarios, seeds, args.sensor, args.jobs)
    text = table(store, args.sensor)
    print(text)
    if args.table is not None:
        args.table.parent.mkdir(parents=True, exist_ok=True)
        args.table.write_text(text)
    # Cost: CPU seconds per task kind, and the total for the full default run.
    cost: dict[str, list[float]] = defaultdict(list)
    for variant, planner, _, cpu in store.rows(args.sensor):
        cost["offline" if variant == "offline" else planner].append(cpu)
    per = {k: sum(v) / len(v) for k, v in cost.items()}
    full = tasks(list(VARIANTS), list(ABLATION_PLANNERS), ["A", "C"], range(200))
    est = sum(per.get("offline" if t[0] == "offline" else t[1], 0.0) for t in full)
    print(
        f"mean CPU seconds per task: { {k: round(v, 3) for k, v in sorted(per.items())} }; "
        f"full run ({len(full)} tasks) ~ {est / 60:.0f} core-minutes; "
        f"this call {time.perf_counter() - t0:.0f} s"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
