"""PPO training throughput (env steps/s) on this machine, side by side in one run.

Settings compared, each on the memory observation:

* ``ppo.yml, 2 threads``: agents/hyperparams/ppo.yml (8 envs, 256 steps, batch 512, 5
  epochs) on LunarNav-A-v0 with ``torch.set_num_threads(2)`` (``lunar-nav train --threads
  2``) and SB3's ``DummyVecEnv`` (``--processes 1``): the settings of the shipped
  ``ppo_memory_A``;
* ``..., 2 processes``: the same with the envs stepped in two processes
  (`agents.rl.vec_env.SplitVecEnv`, ``lunar-nav train``'s default on two or more CPUs,
  one torch thread during rollouts: `RolloutThreads`); the same weights, bit for bit;
* ``ppo.yml, 1 thread``: one thread, one process. On this configuration the two thread
  counts train other weights (the gradient sums are split differently);
* ``ppo.yml, 6 fields, 2 threads``: the same file on A, B and C x paper and closed fields
  (12 envs: 8 rounded up to a multiple of 6), started from ``bc_dagger_rapf``: the
  fine-tuning of the shipped ``bc_dagger_ppo``, whose weights are the same, bit for bit,
  with one thread or two, one process or two; the same with two processes; and with one
  thread and two processes, what ``bc_dagger_ppo``'s card command (no ``--threads``) runs;
* ``tuned, 2 threads``: agents/hyperparams/ppo_tuned.yml (the Optuna study's best: 512
  steps, batch 256, 3 epochs), the settings of ``ppo_tuned_memory_A``;
* ``sb3-default, 1 thread``: ppo.yml's envs with SB3's default batch 64 and 10 epochs.

Each is timed ``--repeats`` times for ``--timesteps`` steps (after a warm-up rollout); the
medians and their ratio are printed. The envs alone are timed too (``venv.step`` only):
on scenario A's paper field (8 envs) and on the six fields (12 envs) with random actions,
and on the six fields driven by ``bc_dagger_rapf`` (a policy that travels, so that the
obstacle memory each env's ray encoding reads fills as in the fine-tuning), in one
process and in two.

Every measurement runs in a fresh Python process, as ``lunar-nav train`` trains one model
per process, so that the envs and models of one measurement (and the heap the garbage
collector walks) do not weigh on the next. The machine's own speed drifts by more than
the differences measured (the same measurement gave 2 000-2 800 env steps/s within one
hour): compare the ratios of one run, not figures of runs made at different times.

    python scripts/bench_ppo_throughput.py [--timesteps 40960] [--repeats 3]
    python scripts/bench_ppo_throughput.py --split [--timesteps 9600]   # one env step's parts
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time

#: The six training configurations of ``bc_dagger_ppo`` after the first (A, paper).
SIX_FIELDS = [(e, {"obstacle_region": r}) for e in ("LunarNav-A-v0", "LunarNav-B-v0",
              "LunarNav-C-v0") for r in ("paper", "full")][1:]  # fmt: skip


def train_venv(n_envs: int, six: bool, processes: int = 1):
    """The training envs: scenario A's paper field, or `SIX_FIELDS` after it (``n_envs``
    rounded up to a multiple of 6 by `make_train_env`), stepped in `processes` processes."""
    from agents.rl.envs import make_train_env

    first = {"obstacle_region": "paper"} if six else None
    return make_train_env("LunarNav-A-v0", "memory", n_envs, 0, first,
                          also=SIX_FIELDS if six else (), processes=processes)  # fmt: skip


def cloned_model():
    """``bc_dagger_rapf``, the model ``bc_dagger_ppo``'s fine-tuning starts from."""
    from stable_baselines3 import PPO

    from agents.policies.sb3 import MODELS_DIR

    return PPO.load(str(MODELS_DIR / "bc_dagger_rapf.zip"), device="cpu")


def drive(venv, steps: int, model=None, rng=None, obs=None):
    """Step `venv` for about `steps` env steps with `model`'s actions (its forward pass left
    out of the time) or random ones from `rng`, from observation `obs` (None: reset first);
    returns (seconds in ``venv.step``, env steps, the last observation)."""
    obs = venv.reset() if obs is None else obs
    n = venv.num_envs
    spent = 0.0
    for _ in range(max(steps // n, 1)):
        if model is not None:
            action, _ = model.predict(obs, deterministic=False)
        else:
            action = rng.uniform(-1, 1, (n, 2)).astype("float32")
        t0 = time.perf_counter()
        obs, *_ = venv.step(action)
        spent += time.perf_counter() - t0
    return spent, max(steps // n, 1) * n, obs


def env_only(steps: int, six: bool = False, cloned: bool = False, processes: int = 1) -> float:
    """Env steps/s of the training envs alone (in `processes` processes), with random
    actions or (`cloned`) driven by ``bc_dagger_rapf``'s policy, whose forward pass is left
    out of the time."""
    import numpy as np

    venv = train_venv(8, six, processes)
    model = None
    if cloned:
        import torch

        torch.set_num_threads(1)
        model = cloned_model()
    spent, n, _ = drive(venv, steps, model, np.random.default_rng(0))
    venv.close()
    return n / spent


def env_split(steps: int) -> dict[str, float]:
    """Microseconds per env step of the fine-tuning's 12 envs driven by ``bc_dagger_rapf``
    (after a 200-step warm-up): ``venv.step`` as a whole, and within it the env's own step
    (physics, sensing, reward), the memory encoding (`MemoryEncoder.encode`: the memory
    update and the ray casting, also given alone) and the deep copy of the infos that SB3's
    ``DummyVecEnv`` makes without `agents.rl.envs.FreshInfo` (timed on the last step's
    infos). Each part is timed by wrapping its method with a clock, not by a profiler,
    whose per-call cost inflates Python-heavy code such as ``copy.deepcopy``."""
    import copy
    import timeit

    import torch

    from lunar_nav_env.env import LunarNavEnv
    from lunar_nav_env.memory import ObstacleMemory
    from lunar_nav_env.wrappers import MemoryEncoder

    parts = {"env step": (LunarNavEnv, "step"), "encoding": (MemoryEncoder, "encode"),
             "memory update": (ObstacleMemory, "update"), "rays": (MemoryEncoder, "rays_m")}  # fmt: skip
    spent = dict.fromkeys(parts, 0.0)

    def clocked(key, f):
        def call(*a, **k):
            t0 = time.perf_counter()
            out = f(*a, **k)
            spent[key] += time.perf_counter() - t0
            return out

        return call

    originals = {k: getattr(c, m) for k, (c, m) in parts.items()}
    for k, (c, m) in parts.items():
        setattr(c, m, clocked(k, originals[k]))
    try:
        torch.set_num_threads(1)
        venv = train_venv(8, True)
        model = cloned_model()
        *_, obs = drive(venv, 200 * venv.num_envs, model)  # warm-up: the memories fill
        spent.update(dict.fromkeys(parts, 0.0))
        total, n, _ = drive(venv, steps, model, obs=obs)
        infos = [dict(i) for i in venv.buf_infos]
        copy_s = timeit.timeit(lambda: copy.deepcopy(infos), number=500) / 500
    finally:
        for k, (c, m) in parts.items():
            setattr(c, m, originals[k])
    out = {"venv.step": 1e6 * total / n, **{k: 1e6 * v / n for k, v in spent.items()}}
    out["info deepcopy"] = 1e6 * copy_s / venv.num_envs
    return out


def ppo_rate(
    steps: int,
    overrides: dict,
    threads: int = 1,
    conf: str | None = None,
    six: bool = False,
    processes: int = 1,
) -> float:
    """Env steps/s of PPO's ``learn`` with these settings, as ``lunar-nav train`` runs
    them (with several env processes and threads, `RolloutThreads`)."""
    import torch
    from stable_baselines3 import PPO

    from agents.rl import hyperparams
    from agents.rl.vec_env import RolloutThreads

    torch.set_num_threads(threads)
    path = hyperparams.HYPERPARAMS_DIR / conf if conf else None
    zoo, kwargs = hyperparams.load("ppo", "LunarNav-A-v0", path)
    kwargs.update(overrides)
    venv = train_venv(int(zoo["n_envs"]), six, processes)
    callback = RolloutThreads(1) if processes > 1 and threads > 1 else None
    model = PPO(zoo["policy"], venv, device="cpu", seed=0, verbose=0, **kwargs)
    if six:  # as `lunar-nav train --init-from agents/models/bc_dagger_rapf.zip`
        model.policy.load_state_dict(cloned_model().policy.state_dict())
    model.learn(kwargs["n_steps"] * venv.num_envs, callback=callback)  # warm-up: one round
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False, callback=callback)
    rate = steps / (time.perf_counter() - t0)
    venv.close()
    return rate


#: name -> (hyperparameter overrides, torch threads, YAML file under agents/hyperparams,
#: the six fields of bc_dagger_ppo, env processes)
FIRST, FIRST_SPLIT = "ppo.yml, 2 threads", "ppo.yml, 2 threads, 2 processes"
SIX, SIX_SPLIT = "ppo.yml, 6 fields, 2 threads", "ppo.yml, 6 fields, 2 threads, 2 processes"
SIX_CARD = "ppo.yml, 6 fields, 1 thread, 2 processes"
SETTINGS = {
    FIRST: ({}, 2, None, False, 1),
    FIRST_SPLIT: ({}, 2, None, False, 2),
    "ppo.yml, 1 thread": ({}, 1, None, False, 1),
    SIX: ({}, 2, None, True, 1),
    SIX_SPLIT: ({}, 2, None, True, 2),
    SIX_CARD: ({}, 1, None, True, 2),
    "tuned, 2 threads": ({}, 2, "ppo_tuned.yml", False, 1),
    "sb3-default, 1 thread": ({"batch_size": 64, "n_epochs": 10}, 1, None, False, 1),
}
ENV_ONLY = "env only (random actions)"
ENV_ONLY_SIX = "env only, 6 fields"
ENV_CLONED_SIX = "env only, 6 fields, cloned policy"
ENV_CLONED_SPLIT = "env only, 6 fields, cloned, 2 processes"
#: name -> (six fields, driven by bc_dagger_rapf, env processes)
ENV_SETTINGS = {
    ENV_ONLY: (False, False, 1),
    ENV_ONLY_SIX: (True, False, 1),
    ENV_CLONED_SIX: (True, True, 1),
    ENV_CLONED_SPLIT: (True, True, 2),
}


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
    ap.add_argument("--split", action="store_true",
                    help="only time the parts of an env step of the fine-tuning (env_split)")  # fmt: skip
    ap.add_argument("--only", default=None, metavar="NAMES",
                    help="';'-separated setting names to measure (default all)")  # fmt: skip
    args = ap.parse_args(argv)
    if args.split:
        for name, us in env_split(args.timesteps).items():
            print(f"{name:14s} {us:6.0f} us per env step")
        return 0
    if args.one is not None:
        if args.one in ENV_SETTINGS:
            rate = env_only(args.timesteps, *ENV_SETTINGS[args.one])
        else:
            rate = ppo_rate(args.timesteps, *SETTINGS[args.one])
        print(json.dumps({"rate": rate}))
        return 0
    names = [*SETTINGS, *ENV_SETTINGS]
    if args.only:
        names = [n.strip() for n in args.only.split(";")]
        unknown = [n for n in names if n not in SETTINGS and n not in ENV_SETTINGS]
        if unknown:
            ap.error(
                f"unknown setting {unknown[0]!r}; choose from {'; '.join((*SETTINGS, *ENV_SETTINGS))}"
            )
    rates: dict[str, list[float]] = {k: [] for k in names}
    for _ in range(args.repeats):  # interleaved, so that machine noise hits all alike
        for name in rates:
            rates[name].append(measure(name, args.timesteps))
    for name, r in rates.items():
        print(f"{name:40s} median {statistics.median(r):7.0f} env steps/s  "
              f"({', '.join(f'{v:.0f}' for v in r)})")  # fmt: skip
    med = {k: statistics.median(r) for k, r in rates.items()}
    for top, bottom in ((FIRST, "ppo.yml, 1 thread"), ("ppo.yml, 1 thread", "sb3-default, 1 thread"),
                        (FIRST_SPLIT, FIRST), (SIX_SPLIT, SIX), (SIX_CARD, SIX),
                        (ENV_CLONED_SPLIT, ENV_CLONED_SIX)):  # fmt: skip
        if top in med and bottom in med:
            print(f"{top} / {bottom}: {med[top] / med[bottom]:.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
