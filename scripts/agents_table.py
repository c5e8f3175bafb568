"""The README's table of planners and learned agents: one row per policy, per field and
scenario its reachability, SPL, walked length over the optimum and time per step.

Reads benchmark stores (`agents.bench.load`; each store one field: ``paper`` or ``full``
from its ``obstacle_region``) and prints markdown. Time per step is T_c / steps: the
planning time of a planner, the decision time (encoding + forward pass) of an agent.
Several stores may hold the same field (say the shielded agents, run later): their rows
are joined on (field, scenario, seed). A policy in two stores of one field counts once, with
the first store's episodes: list a store of retrained models before the store it updates.
Where the two stores' parameters of that policy differ (another model zip: its digest is
part of an agent's parameters), a note on stderr says which store's episodes are used.
Rows are ordered planners, agents, shielded agents, each in the order first seen.

A second table pairs every policy with RAPF on the same maps: the exact McNemar test
(`agents.bench.stats.mcnemar_exact`), ``b / c, p`` with b the maps that only RAPF reached
and c those that only the policy reached.

    python scripts/agents_table.py runs/final-agents-paper runs/final-agents-full
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    import agents.bench
    from agents.bench.paper import display_name
    from agents.bench.store import ResultStore

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("stores", nargs="+", type=Path)
    args = ap.parse_args(argv)
    frames, params = [], []
    for d in args.stores:
        store = ResultStore.read(d)
        region = store.config.settings.env_kwargs_dict.get("obstacle_region", "paper")
        params.append((str(d), region, json.loads(store.config.policy_params)))
        store.close()
        df = agents.bench.load(d)
        df["field"] = region
        frames.append(df)
    import pandas as pd

    # A policy run in two stores of one field counts once (the first store's episodes).
    df = pd.concat(frames).drop_duplicates(["policy", "field", "scenario", "seed"])
    for note in superseded(params):
        print(note, file=sys.stderr)
    df["ms_per_step"] = 1e3 * df.planning_time_s / df.steps.clip(lower=1)
    df["over_opt"] = df.path_length_m / df.optimal_length_m
    cols = [(f, s) for f in df.field.unique() for s in sorted(df.scenario.unique())]
    head = ["policy"] + [f"{f} {s}: reached % / SPL / walked÷opt" for f, s in cols]
    head += ["ms per step (median)"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for pol in row_order(df.policy):
        cells = [_name(pol, display_name)]
        for f, s in cols:
            g = df[(df.policy == pol) & (df.field == f) & (df.scenario == s)]
            if not len(g):
                cells.append("–")
                continue
            ok = g[g.success]
            ratio = f"{ok.over_opt.mean():.3f}" if len(ok) else "–"
            cells.append(f"{100 * g.success.mean():.1f} / {g.spl.mean():.3f} / {ratio}")
        cells.append(f"{df[df.policy == pol].ms_per_step.median():.2f}")
        print("| " + " | ".join(cells) + " |")
    if "rapf" in set(df.policy):
        print()
        print(mcnemar_table(df, cols, display_name))
    return 0


def row_order(policies) -> list[str]:
    """Planners, then agents (``sb3:``), then shielded policies (``safe:``), each kind in
    the order first seen."""
    seen = list(dict.fromkeys(policies))
    kind = {p: 2 if p.startswith("safe:") else 1 if ":" in p else 0 for p in seen}
    return sorted(seen, key=lambda p: kind[p])  # stable: first-seen order within a kind


def superseded(params: list[tuple[str, str, dict]]) -> list[str]:
    """Notes for every policy whose parameters differ between two stores of one field.

    Args:
        params: per store, in the order given: (store, field, policy -> parameters).
    """
    first: dict[tuple[str, str], tuple[str, dict]] = {}
    notes = []
    for store, field, pols in params:
        for pol, p in pols.items():
            if (field, pol) not in first:
                first[(field, pol)] = (store, p)
            elif first[(field, pol)][1] != p:
                used = first[(field, pol)][0]
                notes.append(
                    f"note: {pol} on the {field} field has other parameters in {store} than "
                    f"in {used}; the episodes of {used} are used"
                )
    return notes


def _name(policy: str, display_name) -> str:
    return f"`{policy}`" if ":" in policy else display_name(policy)


def mcnemar_table(df, cols, display_name) -> str:
    """Markdown: each policy against RAPF on the maps both ran, per field and scenario."""
    from agents.bench.stats import mcnemar_exact

    head = ["policy vs RAPF"] + [f"{f} {s}: b / c, p" for f, s in cols]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]

    def successes(policy: str, f: str, s: str):
        g = df[(df.policy == policy) & (df.field == f) & (df.scenario == s)]
        return g.set_index("seed").success

    for pol in row_order(df.policy):
        if pol == "rapf":
            continue
        cells = [_name(pol, display_name)]
        for f, s in cols:
            ref, mine = successes("rapf", f, s), successes(pol, f, s)
            both = ref.index.intersection(mine.index)
            if not len(both):
                cells.append("–")
                continue
            r = mcnemar_exact(ref.loc[both].tolist(), mine.loc[both].tolist())
            cells.append(f"{r.only_x} / {r.only_y}, {r.p_value:.2g}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    raise SystemExit(main())
