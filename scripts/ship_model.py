"""Ship a trained model: copy a run's ``model.zip`` and card into ``agents/models/NAME``.

The card gains ``name`` and, with ``--evaluation DIR``, the model's rows of a benchmark
store (success rate and SPL per scenario; its ``safe:sb3:NAME`` rows too, under a key
ending in ``/safe``). ``python scripts/ship_model.py agents/models NAME --evaluation DIR``
adds evaluations to a shipped card. ``--select best`` ships ``best_model.zip``
instead of the final model: the model of the validation with the highest mean reward
(SB3's ``EvalCallback``, on validation maps only), noted on the card as ``selected``.

    python scripts/ship_model.py runs/rl/bc_dagger_rapf bc_dagger_rapf \
        --evaluation runs/final-virtual-agents --evaluation runs/final-full
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from agents.policies.sb3 import MODELS_DIR
from agents.rl.cards import read_card, write_card


def evaluation_rows(store: Path, name: str) -> dict:
    import agents.bench
    from agents.bench.store import ResultStore

    df = agents.bench.load(store)
    cfg = ResultStore.read(store).config
    s = cfg.settings
    key = f"{s.sensor}/slip{s.slip:g}/{s.env_kwargs_dict.get('obstacle_region', 'paper')}"
    out = {}
    # The model as it is, and shielded (`safe:sb3:NAME`, the planners' safety layer).
    for policy, suffix in ((f"sb3:{name}", ""), (f"safe:sb3:{name}", "/safe")):
        rows = df[df.policy == policy]
        if len(rows):
            out[key + suffix] = {
                scen: {
                    "maps": int(len(g)),
                    "first_seed": int(g.seed.min()),
                    "success_rate": float(g.success.mean()),
                    "spl": float(g.spl.mean()),
                }
                for scen, g in rows.groupby("scenario")
            }
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("name")
    ap.add_argument("--evaluation", type=Path, action="append", default=[])
    ap.add_argument("--select", choices=("final", "best"), default="final")
    args = ap.parse_args(argv)
    MODELS_DIR.mkdir(exist_ok=True)
    dest = MODELS_DIR / f"{args.name}.zip"
    if args.run.resolve() != MODELS_DIR.resolve():
        card = read_card(args.run / "model.json")
        if args.select == "best":
            import numpy as np

            ev = np.load(args.run / "evaluations.npz")
            i = int(np.argmax(ev["results"].mean(axis=1)))
            shutil.copyfile(args.run / "best_model.zip", dest)
            card["selected"] = {
                "rule": "best_model.zip of EvalCallback: highest mean validation reward",
                "timesteps": int(ev["timesteps"][i]),
                "mean_reward": float(ev["results"][i].mean()),
                "trained_timesteps": card["timesteps"],
            }
            from agents.rl.validation import read_curve

            rows = [r for r in read_curve(args.run / "curve.csv")
                    if int(r["timesteps"]) == int(ev["timesteps"][i])]  # fmt: skip
            card["validation"]["selected"] = rows[0] if rows else None
        else:
            shutil.copyfile(args.run / "model.zip", dest)
    else:
        card = read_card(dest)
    card["name"] = args.name
    for store in args.evaluation:
        card.setdefault("evaluation", {}).update(evaluation_rows(store, args.name))
    print(f"shipped {dest} ({dest.stat().st_size / 1024:.0f} KiB), card {write_card(dest, card)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
