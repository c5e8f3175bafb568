"""``lunar-nav train``: train one agent into one folder (a rerun resumes).

    lunar-nav train --algo bc_dagger --env LunarNav-A-v0,LunarNav-B-v0,LunarNav-C-v0 \\
        --regions paper,full --out runs/rl/bc_dagger_rapf
    lunar-nav train --algo ppo --env LunarNav-A-v0 --obs memory --timesteps 1000000 \\
        --seed 0 --out runs/rl/ppo_memory_A

`add_parser` adds the subcommand to the ``lunar-nav`` parser (`agents.cli`, which prints
every error as one line); the torch / SB3 imports happen only when it runs.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

ALGOS = ("ppo", "sac", "recurrent_ppo", "bc_dagger")


def add_parser(subparsers: Any, env_kwargs_parser: Any) -> argparse.ArgumentParser:
    """Add ``train`` to a ``lunar-nav`` subparsers object."""
    p = subparsers.add_parser(
        "train",
        help="train an SB3 agent (ppo, sac, recurrent_ppo) or BC + DAgger from RAPF",
        description="Train one agent into DIR: checkpoints, the validation curve (success "
        "and SPL on validation maps 4,000,000+), TensorBoard logs, model.zip and its card "
        "model.json. Training maps are seeds 3,000,000-3,999,999. Rerunning the same "
        "command resumes from the last checkpoint (or DAgger round). Needs the rl extra.",
    )  # fmt: skip
    p.add_argument(
        "--algo",
        required=True,
        choices=ALGOS,
        help="ppo, sac, recurrent_ppo (sb3-contrib) or bc_dagger (behaviour "
        "cloning + DAgger with the RAPF planner policy as the expert)",
    )
    p.add_argument(
        "--env",
        required=True,
        metavar="ID[,ID...]",
        help="env id (LunarNav-A-v0, ...); bc_dagger takes a comma-separated list "
        "and trains one model on all of them",
    )
    p.add_argument(
        "--obs",
        choices=("flat", "memory"),
        default=None,
        help="observation: flat (memoryless control) or memory (obstacle memory "
        "as rays); default memory, flat for recurrent_ppo; bc_dagger: memory only",
    )
    p.add_argument(
        "--regions",
        default="paper",
        metavar="R[,R...]",
        help="obstacle_region(s): paper and/or full (closed field); bc_dagger "
        "trains on every env x region, the others on the first (default paper)",
    )
    p.add_argument(
        "--timesteps",
        type=int,
        default=None,
        help="env steps in all (default: n_timesteps of agents/hyperparams/ALGO.yml; "
        "bc_dagger: set by its rounds)",
    )
    p.add_argument(
        "--seed",
        type=int,
        default=0,
        help="run seed: network initialisation and the training map sequence (default 0)",
    )
    p.add_argument("--sensor", default="virtual", help="env sensor mode (default virtual)")
    p.add_argument("--slip", type=float, default=1.0, help="slip noise scale (default 1.0)")
    p.add_argument(
        "--env-kwarg",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="another env keyword argument (VALUE as JSON), repeatable",
    )
    p.add_argument(
        "--eval-maps",
        type=int,
        default=None,
        help="validation maps per evaluation (default 20; bc_dagger 10 per env)",
    )
    p.add_argument(
        "--eval-freq",
        type=int,
        default=50_000,
        help="env steps between validations (default %(default)s)",
    )
    d = _dagger_defaults()
    for flag, what in (
        ("--expert-episodes", "round-0 episodes per env x region, expert driving"),
        ("--rounds", "DAgger rounds after round 0"),
        ("--round-episodes", "episodes per env x region in each DAgger round"),
        ("--epochs", "passes over the aggregated data after each round"),
    ):
        key = flag[2:].replace("-", "_")
        p.add_argument(flag, type=int, default=None, help=f"bc_dagger: {what} (default {d[key]})")
    p.add_argument(
        "--init-from",
        default=None,
        metavar="ZIP",
        help="ppo: start from this model's policy (a bc_dagger model.zip: PPO "
        "fine-tuning); same network shape",
    )
    p.add_argument(
        "--conf-file",
        default=None,
        metavar="YAML",
        help="ppo, sac, recurrent_ppo: hyperparameters in RL Zoo format (default "
        "agents/hyperparams/ALGO.yml; agents/hyperparams/ppo_tuned.yml holds the Optuna "
        "study's best)",
    )
    p.add_argument(
        "--threads",
        type=int,
        default=1,
        help="torch threads (default 1; 2 is faster on 2 cores, as the shipped ppo_memory_A "
        "was trained, and may train other weights: the count is part of the run's settings)",
    )
    p.add_argument(
        "--processes",
        type=int,
        default=None,
        help="ppo, sac, recurrent_ppo: processes that step the training envs (default 2, or "
        "1 on a one-CPU machine; 1 is SB3's DummyVecEnv). The weights are the same for any "
        "count, bit for bit",
    )
    p.add_argument("--name", default=None, help="the model's name on its card (default: DIR)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--out", required=True, metavar="DIR", help="run folder")
    p.set_defaults(func=lambda args: run(args, env_kwargs_parser))
    return p


def _dagger_defaults() -> dict[str, Any]:
    """The `DaggerSettings` defaults the command exposes (imitation imports no torch)."""
    from agents.rl.imitation import DaggerSettings

    d = DaggerSettings()
    return {k: getattr(d, k) for k in ("expert_episodes", "rounds", "round_episodes", "epochs")}


def run(args: argparse.Namespace, env_kwargs_parser: Any) -> int:
    from agents.rl.cards import command_line

    env_ids = [e.strip() for e in args.env.split(",") if e.strip()]
    regions = tuple(r.strip() for r in args.regions.split(",") if r.strip())
    for r in regions:
        if r not in ("paper", "full"):
            raise ValueError(f"--regions: unknown obstacle region {r!r} (paper, full)")
    if not env_ids:
        raise ValueError("--env names no env id")
    kwargs = {"sensor": args.sensor, "slip": args.slip, **env_kwargs_parser(args.env_kwarg)}
    if "obstacle_region" in kwargs:
        raise ValueError("give the obstacle region with --regions, not --env-kwarg")
    command = command_line(sys.argv[1:] if sys.argv and "lunar-nav" in sys.argv[0] else None)
    try:
        import stable_baselines3  # noqa: F401
        import torch  # noqa: F401
    except ImportError as e:
        raise ValueError(
            f"lunar-nav train needs the rl extra (pip install 'lunar-nav-env[rl]'): {e}"
        ) from e
    if args.algo == "bc_dagger":
        from agents.rl.imitation import DaggerSettings, train_bc_dagger

        if args.obs not in (None, "memory"):
            raise ValueError("bc_dagger learns on the memory observation only (--obs memory)")
        if args.timesteps is not None:
            raise ValueError("bc_dagger's env steps follow from its rounds; drop --timesteps")
        if args.init_from is not None:
            raise ValueError("--init-from is a ppo option")
        if args.threads != 1 or args.conf_file is not None or args.processes is not None:
            raise ValueError(
                "--threads, --processes and --conf-file are options of ppo, sac and recurrent_ppo"
            )
        given = {k: getattr(args, k) for k in _dagger_defaults() if getattr(args, k) is not None}
        if args.eval_maps is not None:
            given["eval_maps"] = args.eval_maps
        settings = DaggerSettings(**given)
        path = train_bc_dagger(
            env_ids, Path(args.out), args.seed, kwargs, regions, settings, args.name, command
        )
    else:
        from agents.rl.train import train

        configs = [(e, {**kwargs, "obstacle_region": r}) for e in env_ids for r in regions]
        if args.init_from is not None and args.algo != "ppo":
            raise ValueError("--init-from is a ppo option (BC + DAgger models are PPO policies)")
        for k in _dagger_defaults():
            if getattr(args, k) is not None:
                raise ValueError(f"--{k.replace('_', '-')} is a bc_dagger option")
        if args.timesteps is not None and args.timesteps < 1:
            raise ValueError(f"--timesteps must be positive, got {args.timesteps}")
        processes = min(2, os.cpu_count() or 1) if args.processes is None else args.processes
        path = train(
            args.algo,
            configs[0][0],
            Path(args.out),
            obs=args.obs,
            timesteps=args.timesteps,
            seed=args.seed,
            env_kwargs=configs[0][1],
            eval_maps=args.eval_maps or 20,
            eval_freq=args.eval_freq,
            checkpoint_freq=args.eval_freq,
            progress_bar=not args.no_progress,
            name=args.name,
            command=command,
            also=configs[1:],
            init_from=Path(args.init_from) if args.init_from else None,
            threads=args.threads,
            processes=processes,
            conf_file=Path(args.conf_file) if args.conf_file else None,
        )
    print(f"model: {path} (card {path.with_suffix('.json').name})")
    return 0
