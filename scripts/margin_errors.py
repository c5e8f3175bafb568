"""Why a camera episode touched an obstacle it had seen: the memory's error in sigma units.

For every episode of a camera benchmark store that ended in a contact with an obstacle
detected before the contact, the episode is replayed (episodes are bit-for-bit
reproducible from their seed) and, at the last step before the contact, the remembered
disc nearest to the touched obstacle is compared with the truth:

* ``err``: how much nearer the obstacle's surface really was to the rover than the
  remembered disc's surface (m; positive = the memory put it farther away);
* ``sigma``: the size model's std of that disc (`agents.policies.margins`: the size margin
  divided by ``z(p_size)``), so ``err / sigma`` says how far into the tail the error was;
* the size margin, the safety layer's threshold and the planning margin of that disc.

``--calibrate N`` also checks the size model on tuning seeds (RAPF, N maps of A and C from
seed 1 100 000): the z-score of every remembered radius, ``(r_memory - r_true) / (f r /
sqrt(n))`` for n sightings (f the camera's relative radius std, 0.10), whose mean should be near 0 and std near 1 if the model's
independent, unbiased sightings hold.

    python scripts/margin_errors.py runs/final-camera --calibrate 12
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np


def seen_contacts(store: Path) -> list[tuple[str, str, int]]:
    """(scenario, policy, seed) of the episodes that touched an obstacle seen before."""
    import agents.bench

    df = agents.bench.load(store)
    hit = df[df.env_status.isin(["collision", "crater"]) & ~df.undetected_contact.astype(bool)]
    return [(str(r.scenario), str(r.policy), int(r.seed)) for r in hit.itertuples()]


def replay(scenario: str, policy: str, seed: int, sensor: str, slip: float) -> dict:
    """The memory's error about the touched obstacle just before the contact."""
    from agents.bench.evaluation import EpisodeSettings
    from agents.rollout import rollout
    from lunar_nav_env.rover import ROVER_RADIUS_M

    settings = EpisodeSettings.build(sensor=sensor, slip=slip)
    env = settings.make_env(scenario)
    env.reset(seed=seed)
    pol = settings.make_policy(policy, env)
    states: list = []

    def note(event) -> None:
        ep = pol.episode(0)
        if not len(ep.memory):
            states.append(None)
            return
        size = pol.margins.size_from_var(ep.size_var[: len(ep.memory)], ep.memory.counts)
        states.append(
            (
                np.array(event.info["pose"]),
                ep.memory.discs.copy(),
                size,
                ep.memory.counts.copy(),
                pol._margins_m(ep, "threshold").copy(),
                pol._margins_m(ep, "full").copy(),
            )
        )

    result = rollout(env, pol, seed=seed, callback=note)
    env.close()
    fld = env.unwrapped.field
    touched = result.info["contacts"][0]
    ox, oy, orad = fld.obstacles[touched]
    for state in reversed(states[:-1]):  # the last pose still clear of the obstacle
        if (
            state is not None
            and math.hypot(state[0][0] - ox, state[0][1] - oy) - orad > ROVER_RADIUS_M
        ):
            break
    pose, discs, size, counts, threshold, full = state
    j = int(np.argmin(np.hypot(discs[:, 0] - ox, discs[:, 1] - oy)))
    true_gap = math.hypot(pose[0] - ox, pose[1] - oy) - orad
    mem_gap = math.hypot(pose[0] - discs[j, 0], pose[1] - discs[j, 1]) - discs[j, 2]
    sigma = float(size[j]) / pol.margins.z_size
    return {
        "episode": f"{scenario} {policy} {seed}",
        "kind": "crater" if fld.is_crater[touched] else "rock",
        "r_true_m": float(orad),
        "r_memory_m": float(discs[j, 2]),
        "sightings": int(counts[j]),
        "err_m": mem_gap - true_gap,
        "sigma_m": sigma,
        "err_sigma": (mem_gap - true_gap) / sigma,
        "size_margin_m": float(size[j]),
        "threshold_m": float(threshold[j]),
        "plan_margin_m": float(full[j]),
    }


def radius_z_scores(n_maps: int, first_seed: int) -> dict[str, np.ndarray]:
    """Every remembered obstacle of RAPF's camera episodes on `n_maps` maps of A and C.

    Returns arrays ``z`` (the z-score ``(r_memory - r_true) / (f r_true / sqrt(n))``, f the
    camera's relative radius std), ``r_true_m``, ``sightings`` and ``crater``.
    """
    from agents.bench.evaluation import EpisodeSettings
    from agents.rollout import rollout

    settings = EpisodeSettings.build(sensor="camera", slip=1.0)
    rows = []
    for seed in range(first_seed, first_seed + n_maps):
        for scenario in "AC":
            env = settings.make_env(scenario)
            env.reset(seed=seed)
            pol = settings.make_policy("rapf", env)
            rollout(env, pol, seed=seed)
            env.close()
            frac = env.unwrapped.config.camera_radius_sigma_frac
            fld, mem = env.unwrapped.field, pol.episode(0).memory
            for (x, y, r), n in zip(mem.discs, mem.counts, strict=True):
                i = int(np.argmin(np.hypot(fld.obstacles[:, 0] - x, fld.obstacles[:, 1] - y)))
                r_true = fld.obstacles[i, 2]
                z = (r - r_true) / (frac * r_true / np.sqrt(n))
                rows.append((z, r_true, n, bool(fld.is_crater[i])))
    z, r_true, n, crater = np.array(rows, dtype=np.float64).reshape(-1, 4).T
    return {"z": z, "r_true_m": r_true, "sightings": n, "crater": crater > 0}


def calibrate(n_maps: int, first_seed: int = 1_100_000) -> list[tuple[str, int, float, float]]:
    """(subset, count, mean z, std z) of the remembered radii's z-scores on tuning seeds."""
    s = radius_z_scores(n_maps, first_seed)
    z, r_true, n, crater = s["z"], s["r_true_m"], s["sightings"], s["crater"]
    out = []
    for name, m in (
        ("every remembered obstacle", n >= 1),
        ("seen 5+ times", n >= 5),
        ("r > 0.4 m, seen 5+ times", (r_true > 0.4) & (n >= 5)),
        ("craters seen 5+ times", crater & (n >= 5)),
    ):
        out.append((name, int(m.sum()), float(z[m].mean()), float(z[m].std())))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("store", type=Path, help="a camera benchmark store (lunar-nav benchmark --out)")
    ap.add_argument("--slip", type=float, default=1.0)
    ap.add_argument("--calibrate", type=int, default=0, metavar="N",
                    help="also check the size model on N tuning maps of A and C")  # fmt: skip
    args = ap.parse_args()
    print("| episode | obstacle | r true / remembered [m] | sightings | error [m] | sigma [m] "
          "| error / sigma | size margin [m] | threshold [m] | planning margin [m] |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|")
    for scenario, policy, seed in seen_contacts(args.store):
        e = replay(scenario, policy, seed, "camera", args.slip)
        print(f"| {e['episode']} | {e['kind']} | {e['r_true_m']:.3f} / {e['r_memory_m']:.3f} | "
              f"{e['sightings']} | {e['err_m']:.3f} | {e['sigma_m']:.3f} | {e['err_sigma']:.2f} | "
              f"{e['size_margin_m']:.3f} | {e['threshold_m']:.3f} | {e['plan_margin_m']:.3f} |")  # fmt: skip
    if args.calibrate:
        print("\n| remembered radii (RAPF, tuning seeds) | count | mean z | std z |")
        print("|---|---|---|---|")
        for name, count, mean, std in calibrate(args.calibrate):
            print(f"| {name} | {count} | {mean:+.2f} | {std:.2f} |")


if __name__ == "__main__":
    main()
