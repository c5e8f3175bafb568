"""Are two benchmark stores the same episodes? Field by field and trail by trail, timing aside.

A change to the code behind the records (`agents.bench.store.CODE_PATHS`) gives stores a
new code digest, and a store made by other code is refused, never mixed in. When the
change cannot alter an episode (a policy added beside the others, a comment), run a small
benchmark with both versions and compare: every (scenario, policy, seed) of either store,
every recorded field but the wall-clock ones (planning times, wall time), every trail, and
every map's optimum.

    python scripts/compare_stores.py runs/benchmark runs/benchmark-new
    python scripts/compare_stores.py runs/final-camera runs/camera-check --common

Exit status 0 when they are the same, 1 otherwise (the first differences are printed).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path

import numpy as np

#: Fields measured with the wall clock: they differ between any two runs.
TIMING_FIELDS = ("planning_time_s", "plan_times_s", "wall_time_s", "optimal_time_s")


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True)
    return a == b


def compare(first: Path, second: Path, common: bool = False) -> list[str]:
    """Differences between two stores, as lines (empty when they hold the same episodes).

    With `common`, only the episodes and maps that both stores hold are compared (say a
    10-map run against the 500-map store of the same settings).
    """
    from agents.bench.store import ResultStore

    out: list[str] = []
    stores = [ResultStore.read(first), ResultStore.read(second)]
    try:
        eps = [{(e.scenario, e.policy, e.seed): e for e in s.episodes()} for s in stores]
        maps = [s.maps() for s in stores]
        for key in [] if common else sorted(set(eps[0]) ^ set(eps[1])):
            out.append(f"episode {key} is in one store only")
        for key in sorted(set(eps[0]) & set(eps[1])):
            a, b = eps[0][key], eps[1][key]
            for f in dataclasses.fields(a):
                if f.name in TIMING_FIELDS or f.name == "trail":
                    continue
                if not _same(getattr(a, f.name), getattr(b, f.name)):
                    out.append(f"episode {key}: {f.name} {getattr(a, f.name)!r} != "
                               f"{getattr(b, f.name)!r}")  # fmt: skip
            ta, tb = (s.trail(*key) for s in stores)
            if not _same(ta, tb):
                out.append(f"episode {key}: the trails differ")
        for key in sorted(set(maps[0]) & set(maps[1]) if common else set(maps[0]) | set(maps[1])):
            a, b = maps[0].get(key), maps[1].get(key)
            if a is None or b is None:
                out.append(f"map {key} is in one store only")
                continue
            for f in dataclasses.fields(a):
                if f.name not in TIMING_FIELDS and not _same(
                    getattr(a, f.name), getattr(b, f.name)
                ):
                    out.append(f"map {key}: {f.name} differs")
    finally:
        for s in stores:
            s.close()
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("first", type=Path)
    ap.add_argument("second", type=Path)
    ap.add_argument("--common", action="store_true",
                    help="compare only the episodes and maps both stores hold")  # fmt: skip
    args = ap.parse_args(argv)
    from agents.bench.store import ResultStore

    digests = []
    for d in (args.first, args.second):
        s = ResultStore.read(d)
        digests.append(s.meta()["code_digest"])
        n = len(s.episode_keys())
        s.close()
        print(f"{d}: {n} episodes, code digest {digests[-1]}")
    diffs = compare(args.first, args.second, common=args.common)
    for line in diffs[:20]:
        print(line)
    print(f"{len(diffs)} differences (timing fields {', '.join(TIMING_FIELDS)} not compared)")
    return 0 if not diffs else 1


if __name__ == "__main__":
    raise SystemExit(main())
