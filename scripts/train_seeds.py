"""Train several seeds of one configuration as independent tasks (local processes or Ray).

Each seed is one `lunar-nav train` run in ``OUT/seed_S`` (resumable, like the command);
the tasks go through the benchmark's backends (`agents.bench.backends.run_tasks`).

    python scripts/train_seeds.py --algo ppo --env LunarNav-A-v0 --timesteps 200000 \
        --seeds 0,1,2 --jobs 2 --out runs/rl/ppo-seeds
    python scripts/train_seeds.py ... --backend ray [--address HOST:PORT]
"""

from __future__ import annotations

import argparse
import functools
from pathlib import Path


def train_one(task: tuple, algo: str, env_id: str, obs: str | None, timesteps: int | None,
              out: str) -> tuple:  # fmt: skip
    from agents.rl.train import train

    seed = task[0]
    # one env process per task (`train`'s default; the command's is 2): the parallel tasks
    # already fill the cores, and a pool's daemonic workers may not start processes
    path = train(algo, env_id, Path(out) / f"seed_{seed}", obs=obs, timesteps=timesteps,
                 seed=seed, progress_bar=False, name=f"{algo}-seed{seed}", processes=1)  # fmt: skip
    return ("model", str(path))


def main(argv: list[str] | None = None) -> int:
    from agents.bench.backends import BACKENDS, run_tasks

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--algo", required=True, choices=("ppo", "sac", "recurrent_ppo"))
    ap.add_argument("--env", required=True, help="env id")
    ap.add_argument("--obs", choices=("flat", "memory"), default=None)
    ap.add_argument("--timesteps", type=int, default=None)
    ap.add_argument("--seeds", default="0,1,2", help="comma-separated run seeds")
    ap.add_argument("--jobs", type=int, default=2, help="parallel tasks")
    ap.add_argument("--backend", default="local", choices=BACKENDS)
    ap.add_argument("--address", default=None, help="Ray cluster address")
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    fn = functools.partial(train_one, algo=args.algo, env_id=args.env, obs=args.obs,
                           timesteps=args.timesteps, out=args.out)  # fmt: skip
    tasks = [(int(s),) for s in args.seeds.split(",")]
    failed = 0
    for kind, value in run_tasks(fn, tasks, args.jobs, args.backend, args.address):
        print(f"{kind}: {value}", flush=True)
        failed += kind == "error"
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
