"""The learning-curve figure: validation success and SPL against env steps for every run,
with RAPF's and A*'s values on the same validation maps as horizontal lines.

Each run folder (``lunar-nav train --out``) holds ``curve.csv`` and ``config.json``; the
runs are grouped by the maps they were validated on (one row of panels per group: a single
env id and region, or BC + DAgger's mean over its env ids x regions). The planners' values
come from a benchmark of ``rapf`` and ``a_star`` on the same validation seeds, stored in
``--reference`` (resumable like any benchmark) and averaged the same way.

    python scripts/learning_curves.py runs/rl/* --out docs/rl/learning-curves.png
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def run_group(run: Path) -> tuple[tuple[str, ...], tuple[str, ...], int, dict]:
    """(scenarios, regions, validation maps, base env kwargs) of a run folder."""
    from agents.envs import SCENARIOS, env_id

    ids = {env_id(s): s for s in SCENARIOS}
    cfg = json.loads((run / "config.json").read_text())
    kwargs = dict(cfg.get("env_kwargs", {}))
    if cfg["algo"] == "bc_dagger":
        scen = tuple(ids[e] for e in cfg["env_ids"])
        regions = tuple(cfg["obstacle_regions"])
        maps = int(cfg["settings"]["eval_maps"])
    else:
        scen = (ids.get(cfg["env_id"], "A"),)
        regions = (kwargs.pop("obstacle_region", "paper"),)
        maps = int(cfg["eval_maps"])
    kwargs.pop("obstacle_region", None)
    return scen, regions, maps, kwargs


def init_steps(cfg: dict) -> int:
    """Env steps behind the model a run started from (``--init-from``: its card's
    ``timesteps``, expert-labelled steps for BC + DAgger), 0 for a run from scratch; the
    run's curve is drawn that far right, so that the x axis counts every env step."""
    if not cfg.get("init_from"):
        return 0
    from agents.rl.cards import read_card

    card = Path(cfg["init_from"]).with_suffix(".json")
    if not card.exists():
        print(f"warning: no card {card}: the steps before this run are not counted",
              file=sys.stderr)  # fmt: skip
        return 0
    return int(read_card(card)["timesteps"])


def reference(scen, regions, maps, kwargs, root: Path) -> dict[str, tuple[float, float]]:
    """Mean success and SPL of rapf and a_star over every (scenario, region)."""
    import agents.bench
    from agents.bench.config import make_config
    from agents.bench.runner import run_benchmark
    from agents.rl.seeds import VALIDATION

    out: dict[str, list[tuple[float, float]]] = {"rapf": [], "a_star": []}
    sensor, slip = kwargs.pop("sensor", "virtual"), kwargs.pop("slip", 1.0)
    for region in regions:
        d = root / f"{'-'.join(scen)}-{region}-{maps}-{sensor}-{slip}"
        cfg = make_config(scenarios=list(scen), policies=["rapf", "a_star"], maps=maps,
                          first_seed=VALIDATION.start, sensor=sensor, slip=slip,
                          env_kwargs={**kwargs, "obstacle_region": region})  # fmt: skip
        run_benchmark(cfg, d, jobs=2, progress=False)
        df = agents.bench.load(d)
        for pol in out:
            for _, g in df[df.policy == pol].groupby("scenario"):
                out[pol].append((float(g.success.mean()), float(g.spl.mean())))
    return {
        p: (sum(v[0] for v in vals) / len(vals), sum(v[1] for v in vals) / len(vals))
        for p, vals in out.items()
    }


def main(argv: list[str] | None = None) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from agents.rl.validation import read_curve

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("runs", nargs="+", type=Path, help="run folders")
    ap.add_argument("--reference", type=Path, default=Path("runs/rl/reference"))
    ap.add_argument("--out", type=Path, default=Path("docs/rl/learning-curves.png"))
    args = ap.parse_args(argv)
    groups: dict[tuple, list[Path]] = {}
    for run in args.runs:
        if (run / "curve.csv").exists() and (run / "config.json").exists():
            scen, regions, maps, kwargs = run_group(run)
            key = (scen, regions, maps, json.dumps(kwargs, sort_keys=True))
            groups.setdefault(key, []).append(run)
    if not groups:
        raise SystemExit("no run folder with curve.csv and config.json given")
    fig, axes = plt.subplots(len(groups), 2, figsize=(11, 3.6 * len(groups)), squeeze=False)
    for row, ((scen, regions, maps, kw), runs) in enumerate(sorted(groups.items())):
        ref = reference(scen, regions, maps, json.loads(kw), args.reference)
        title = f"validation: {', '.join(scen)} x {', '.join(regions)} ({maps} maps each)"
        for col, metric in enumerate(("success_rate", "spl")):
            ax = axes[row][col]
            for run in runs:
                curve = read_curve(run / "curve.csv")
                cfg = json.loads((run / "config.json").read_text())
                label = f"{cfg['algo']} ({cfg.get('obs', 'memory')}): {run.name}"
                start = init_steps(cfg)
                if start:
                    label += f" (from {Path(cfg['init_from']).stem}: {start:,} steps before)"
                ax.plot([start + r["timesteps"] for r in curve], [r[metric] for r in curve],
                        marker="o", ms=3, label=label)  # fmt: skip
            for pol, style in (("rapf", "--"), ("a_star", ":")):
                ax.axhline(ref[pol][col], ls=style, color="k",
                           label=f"{'RAPF' if pol == 'rapf' else 'A*'} (planner)")  # fmt: skip
            ax.set_xlabel("env steps (expert steps included)")
            ax.ticklabel_format(axis="x", style="sci", scilimits=(0, 0))
            ax.set_ylabel("success rate" if col == 0 else "SPL")
            ax.set_ylim(-0.02, 1.02)
            ax.set_title(title, fontsize=9)
            ax.grid(alpha=0.3)
        axes[row][1].legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
