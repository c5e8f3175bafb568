"""PPO training throughput (env steps/s) on this machine, side by side in one run.

Settings compared, each on the memory observation of LunarNav-A-v0 with ``DummyVecEnv``
and ``torch.set_num_threads(1)`` unless said:

* ``shipped``: agents/hyperparams/ppo.yml (8 envs, 256 steps, batch 512, 5 epochs), the
  settings of the shipped PPO model;
* ``shipped, 2 threads``: the same hyperparameters with ``torch.set_num_threads(2)``
  (``lunar-nav train --threads 2``): faster gradient updates on 2 cores, other weights
  (another rounding), so not how the shipped models were trained;
* ``tuned, 2 threads``: agents/hyperparams/ppo_tuned.yml (the Optuna study's best: 512
  steps, batch 256, 3 epochs) with two threads, the settings of ``ppo_tuned_memory_A``;
* ``sb3-default``: the same envs with SB3's default batch 64 and 10 epochs.

Each is timed ``--repeats`` times for ``--timesteps`` steps (after a warm-up rollout); the
medians and their ratio are printed. The env alone (random actions) is timed too.

Every measurement runs in a fresh Python process, as ``lunar-nav train`` trains one model
per process, so that the envs and models of one measurement (and the heap the garbage
collector walks) do not weigh on the next. The machine's own speed drifts by more than
the differences measured (the same measurement gave 2 000-2 800 env steps/s within one
hour): compare the ratios of one run, not figures of runs made at different times.

    python scripts/bench_ppo_throughput.py [--timesteps 40960] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time


def env_only(steps: int) -> float:
    import numpy as np

    from agents.rl.envs import make_train_env

    venv = make_train_env("LunarNav-A-v0", "memory", 8, 0)
    venv.reset()
    rng = np.random.default_rng(0)
    t0 = time.perf_counter()
    for _ in range(steps // 8):
        venv.step(rng.uniform(-1, 1, (8, 2)).astype(np.float32))
    return steps / (time.perf_counter() - t0)


def ppo_rate(steps: int, overrides: dict, threads: int = 1, conf: str | None = None) -> float:
    import torch
    from stable_baselines3 import PPO

    from agents.rl import hyperparams
    from agents.rl.envs import make_train_env

    torch.set_num_threads(threads)
    path = hyperparams.HYPERPARAMS_DIR / conf if conf else None
    zoo, kwargs = hyperparams.load("ppo", "LunarNav-A-v0", path)
    kwargs.update(overrides)
    venv = make_train_env("LunarNav-A-v0", "memory", int(zoo["n_envs"]), 0)
    model = PPO(zoo["policy"], venv, device="cpu", seed=0, verbose=0, **kwargs)
    model.learn(kwargs["n_steps"] * zoo["n_envs"])  # warm-up: one rollout and update
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    return steps / (time.perf_counter() - t0)


#: name -> (hyperparameter overrides, torch threads, YAML file under agents/hyperparams)
SETTINGS = {
    "shipped": ({}, 1, None),
    "shipped, 2 threads": ({}, 2, None),
    "tuned, 2 threads": ({}, 2, "ppo_tuned.yml"),
    "sb3-default": ({"batch_size": 64, "n_epochs": 10}, 1, None),
}
ENV_ONLY = "env only (random actions)"


def measure(name: str, steps: int) -> float:
    """One measurement of `name` (a `SETTINGS` key or `ENV_ONLY`) in a fresh process."""
    out = subprocess.run(
        [sys.executable, __file__, "--one", name, "--timesteps", str(steps)],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return float(json.loads(out.strip().splitlines()[-1])["rate"])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--timesteps", type=int, default=40960)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--one", default=None, help=argparse.SUPPRESS)  # a child process
    args = ap.parse_args(argv)
    if args.one is not None:
        if args.one == ENV_ONLY:
            rate = env_only(args.timesteps)
        else:
            rate = ppo_rate(args.timesteps, *SETTINGS[args.one])
        print(json.dumps({"rate": rate}))
        return 0
    rates: dict[str, list[float]] = {k: [] for k in (*SETTINGS, ENV_ONLY)}
    for _ in range(args.repeats):  # interleaved, so that machine noise hits all alike
        for name in rates:
            rates[name].append(measure(name, args.timesteps))
    for name, r in rates.items():
        print(f"{name:28s} median {statistics.median(r):7.0f} env steps/s  "
              f"({', '.join(f'{v:.0f}' for v in r)})")  # fmt: skip
    med = {k: statistics.median(r) for k, r in rates.items()}
    print(f"shipped / sb3-default: {med['shipped'] / med['sb3-default']:.2f}x")
    print(f"shipped, 2 threads / shipped: {med['shipped, 2 threads'] / med['shipped']:.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
