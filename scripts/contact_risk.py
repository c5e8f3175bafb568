"""How often would the rover disc touch an obstacle it had seen? A tail estimate on tuning seeds.

A contact with an obstacle the camera has seen happens when the memory puts the obstacle's
surface farther from the rover than it is by more than the clearance the rover keeps to the
remembered surface. Such contacts are rare (6 in the 10 500 episodes of the 500-map camera
table with the one-sigma size margin), so counting them would take about 10 000 episodes
per candidate margin. This script estimates their rate from every close pass instead:

* each camera episode is replayed with its own policy (bit for bit, from its seed); at
  every step, for every remembered disc within 0.5 m, the rover disc's clearance to the
  *true* obstacle nearest to the remembered centre is taken; a *pass* is one episode and
  one true obstacle, and its clearance is the smallest over the episode;
* the event counted is a **disc touch**: the rover's circumscribed disc (0.20 m, what the
  planners and the safety layer keep clear) reaching a seen obstacle. It is necessary for
  a contact (the footprint's legs stop at 0.16 m) and about five times as frequent (at the
  one-sigma margin: 31 estimated disc touches per 10 500 episodes here, against the 6
  contacts the evaluation table had);
* its probability per pass is a peaks-over-threshold estimate: the ``k`` (30) smallest
  clearances of all passes, below the threshold ``u`` (the (k+1)-th smallest), are taken to
  have an exponential tail (the generalised Pareto law of shape 0; its maximum-likelihood
  scale is the mean excess), so ``P(clearance < 0) = (k / N) exp(-u / scale)`` (``N``
  passes); times the passes per episode, times 10 500, it is the expected number of disc
  touches in a table of the evaluation's size. A 90 % interval comes from resampling the
  episodes (bootstrap, 400 draws).

A first model, with the memory's error toward the rover normal in units of the size
model's sigma (fitted on the passes within 0.10 m), predicted about 150 contacts per 10 500
episodes at the one-sigma margin: the size model's sigma is a bound over directions, and the
error's tail is not that of the bulk. The empirical tail above does not rely on either.

Only tuning seeds (1 100 000+) are used; the evaluation seeds (0-499) only report.

    python scripts/contact_risk.py --size-p 0.16 --maps 40 --jobs 2 --out runs/contact-risk
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
import time
from pathlib import Path

import numpy as np

POLICIES = ("apf", "rvf", "crbapf_star", "rapf", "a_star", "d_star_lite", "field_d_star")
#: Smallest pass clearances that make the tail (peaks over threshold).
TAIL_K = 30
#: Remembered discs within this clearance of the rover disc are followed (m).
NEAR_M = 0.5


def replay(task: tuple[str, str, int, float, float]) -> dict:
    """One camera episode: its outcome and its close passes."""
    from agents.bench.evaluation import EpisodeSettings
    from agents.policies import make_policy
    from agents.rollout import rollout
    from lunar_nav_env.rover import ROVER_RADIUS_M

    scenario, policy, seed, size_p, slip = task
    settings = EpisodeSettings.build(sensor="camera", slip=slip)
    env = settings.make_env(scenario)
    env.reset(seed=seed)
    extra = {} if size_p is None else {"size_p": size_p}
    pol = make_policy(policy, env, **settings.policy_kwargs(policy), **extra)
    truth = env.unwrapped.field.obstacles
    passes: dict[int, float] = {}  # true obstacle index -> smallest rover-disc clearance (m)

    def note(event) -> None:
        ep = pol.episode(0)
        n = len(ep.memory)
        if not n or event.step == 0:
            return
        x, y = event.info["pose"][0], event.info["pose"][1]
        discs = ep.memory.discs
        g = np.hypot(discs[:, 0] - x, discs[:, 1] - y) - discs[:, 2] - ROVER_RADIUS_M
        near = np.flatnonzero(g < NEAR_M)
        if not near.size:
            return
        d = np.hypot(discs[near, 0:1] - truth[:, 0], discs[near, 1:2] - truth[:, 1])
        idx = np.argmin(d, axis=1)
        g_true = np.hypot(truth[idx, 0] - x, truth[idx, 1] - y) - truth[idx, 2] - ROVER_RADIUS_M
        for i, gt in zip(idx.tolist(), g_true.tolist(), strict=True):
            if gt < passes.get(i, math.inf):
                passes[i] = gt

    t0 = time.perf_counter()
    result = rollout(env, pol, seed=seed, callback=note)
    env.close()
    info = result.info
    contacts = list(info.get("contacts", []))
    return {
        "scenario": scenario,
        "policy": policy,
        "seed": seed,
        "size_p": size_p,
        "status": result.status,
        "success": info.get("status") == "reached",
        "contacts": contacts,
        "distance_m": float(info.get("distance_m", math.nan)),
        "passes": [[i, c] for i, c in sorted(passes.items())],
        "seen_contact": any(c in passes for c in contacts),
        "wall_s": time.perf_counter() - t0,
    }


def touches_in(clearances: list[np.ndarray], k: int = TAIL_K, n_table: int = 10_500) -> float:
    """Expected disc touches in `n_table` episodes, from each episode's pass clearances (m)."""
    allc = np.sort(np.concatenate(clearances)) if clearances else np.zeros(0)
    n = allc.size
    if n <= k:
        return math.nan
    u = float(allc[k])
    if u <= 0.0:  # more than k touches: the empirical rate needs no tail model
        p = float((allc < 0.0).mean())
    else:
        scale = float(np.mean(u - allc[:k]))  # MLE of the exponential tail (GPD, shape 0)
        p = (k / n) * math.exp(-u / scale) if scale > 0.0 else 0.0  # (k equal clearances)
    return n_table * p * n / len(clearances)


def summarise(rows: list[dict], n_boot: int = 400, seed: int = 0) -> dict:
    """The tail estimate with its bootstrap interval, and the run's outcomes."""
    per_ep = [np.array([c for _, c in r["passes"]], dtype=np.float64) for r in rows]
    est = touches_in(per_ep)
    rng = np.random.default_rng(seed)
    boot = [
        touches_in([per_ep[i] for i in rng.integers(0, len(per_ep), len(per_ep))])
        for _ in range(n_boot)
    ]
    lo, hi = np.nanpercentile(boot, [5, 95]) if per_ep else (math.nan, math.nan)
    allc = np.concatenate(per_ep) if per_ep else np.zeros(0)
    policies = sorted({r["policy"] for r in rows})
    return {
        "episodes": len(rows),
        "passes": int(allc.size),
        "disc_touches_observed": int((allc < 0.0).sum()),
        "passes_within": {f"{t:g}_m": int((allc < t).sum()) for t in (0.01, 0.02, 0.03, 0.05)},
        "disc_touches_per_10500": est,
        "disc_touches_per_10500_90pct": [float(lo), float(hi)],
        "contacts": sum(bool(r["contacts"]) for r in rows),
        "seen_contacts": sum(bool(r["seen_contact"]) for r in rows),
        "reachability": float(np.mean([r["success"] for r in rows])),
        "reachability_by_policy": {
            p: float(np.mean([r["success"] for r in rows if r["policy"] == p])) for p in policies
        },
        "mean_walked_m_rapf": float(
            np.mean([r["distance_m"] for r in rows if r["policy"] == "rapf" and r["success"]])
        )
        if any(r["policy"] == "rapf" and r["success"] for r in rows)
        else math.nan,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size-p", type=float, default=None, help="size margin's p (default: P_SIZE)")
    ap.add_argument("--maps", type=int, default=40)
    ap.add_argument("--first-seed", type=int, default=1_100_000)
    ap.add_argument("--scenarios", default="A,B,C")
    ap.add_argument("--policies", default=",".join(POLICIES))
    ap.add_argument("--slip", type=float, default=1.0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", type=Path, required=True, help="folder of the JSON-lines store")
    ap.add_argument("--record", type=Path, default=None,
                    help="JSON file of every candidate's summary (this one's is added)")  # fmt: skip
    args = ap.parse_args()
    if args.first_seed < 1_000_000:
        raise SystemExit(f"--first-seed {args.first_seed}: use tuning seeds (1 000 000+)")
    args.out.mkdir(parents=True, exist_ok=True)
    from agents.policies.margins import P_SIZE

    size_p = P_SIZE if args.size_p is None else args.size_p
    store = args.out / f"p{size_p:g}.jsonl"  # one store per value, whatever the default is
    done = set()
    rows: list[dict] = []
    if store.exists():
        for line in store.read_text().splitlines():
            try:
                r = json.loads(line)
            except json.JSONDecodeError:
                continue  # a line cut by a kill
            rows.append(r)
            done.add((r["scenario"], r["policy"], r["seed"]))
    tasks = [
        (s, p, seed, size_p, args.slip)
        for seed in range(args.first_seed, args.first_seed + args.maps)
        for s in args.scenarios.split(",")
        for p in args.policies.split(",")
        if (s, p, seed) not in done
    ]
    with store.open("a") as fh, mp.get_context("forkserver").Pool(args.jobs) as pool:
        for r in pool.imap_unordered(replay, tasks):
            fh.write(json.dumps(r) + "\n")
            fh.flush()
            rows.append(r)
    rows.sort(key=lambda r: (r["scenario"], r["policy"], r["seed"]))
    summary = summarise(rows)
    print(json.dumps(summary, indent=2))
    if args.record is not None:
        record = json.loads(args.record.read_text()) if args.record.exists() else {}
        record[f"{size_p:g}"] = {
            "size_p": size_p,
            "maps": args.maps,
            "first_seed": args.first_seed,
            "scenarios": args.scenarios,
            "policies": args.policies,
            **summary,
        }
        args.record.write_text(json.dumps(dict(sorted(record.items())), indent=2) + "\n")


if __name__ == "__main__":
    main()
