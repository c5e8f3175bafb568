"""Tune PPO's hyperparameters with an Optuna study on validation maps (`agents.rl.tune`).

Each trial trains PPO from scratch on the memory observation for ``--timesteps`` env steps
(same training seed for every trial) and is scored by the SPL of its final model on
``--eval-maps`` validation maps (seeds 4 000 000+). Trial 0 is ``agents/hyperparams/ppo.yml``.
Trials are stored under ``--out`` as they finish; rerunning the same command after a kill
resumes. The record goes to ``--record``, and ``ppo.yml`` with the best parameters to
``--yaml`` (``agents/hyperparams/ppo_tuned.yml``, for ``lunar-nav train --conf-file``).

Examples::

    python scripts/tune_agents.py                                 # the default budget
    python scripts/tune_agents.py --trials 2 --timesteps 2048 --eval-maps 2 --out runs/t
    python scripts/tune_agents.py --record-only                   # the record from the store
"""

from __future__ import annotations

import argparse
from pathlib import Path

from agents.rl.tune import (
    AgentBudget,
    open_study,
    run_agent_study,
    study_record,
    tuned_yaml,
    write_record,
)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    d = AgentBudget()
    ap.add_argument("--trials", type=int, default=d.n_trials)
    ap.add_argument("--timesteps", type=int, default=d.timesteps, help="env steps per trial")
    ap.add_argument("--env", default=d.env_id)
    ap.add_argument("--region", default=d.region, choices=("paper", "full"))
    ap.add_argument("--eval-maps", type=int, default=d.eval_maps)
    ap.add_argument("--eval-freq", type=int, default=d.eval_freq)
    ap.add_argument("--train-seed", type=int, default=d.train_seed)
    ap.add_argument("--sampler-seed", type=int, default=d.sampler_seed)
    ap.add_argument("--startup-trials", type=int, default=d.n_startup_trials)
    ap.add_argument("--threads", type=int, default=d.torch_threads, help="torch threads per trial")
    ap.add_argument("--workers", type=int, default=1,
                    help="trials trained in parallel (not deterministic; use --threads 1)")  # fmt: skip
    ap.add_argument("--out", type=Path, default=Path("runs/tune-ppo"), help="study store")
    ap.add_argument("--record", type=Path, default=Path("docs/rl/tuning-ppo.json"))
    ap.add_argument("--yaml", type=Path, default=Path("agents/hyperparams/ppo_tuned.yml"),
                    help="ppo.yml with the best parameters (RL Zoo format)")  # fmt: skip
    ap.add_argument("--record-only", action="store_true", help="write the record, run nothing")
    args = ap.parse_args(argv)
    budget = AgentBudget(
        n_trials=args.trials,
        timesteps=args.timesteps,
        env_id=args.env,
        region=args.region,
        eval_maps=args.eval_maps,
        eval_freq=args.eval_freq,
        train_seed=args.train_seed,
        sampler_seed=args.sampler_seed,
        n_startup_trials=args.startup_trials,
        torch_threads=args.threads,
    )
    if args.record_only:
        study = open_study(budget, args.out)
    else:
        study = run_agent_study(budget, args.out, workers=args.workers)
    record = study_record(study)
    path = write_record(record, args.record)
    args.yaml.parent.mkdir(parents=True, exist_ok=True)
    args.yaml.write_text(tuned_yaml(record))
    best, default = record["best"], record["defaults_trial"]
    print(f"best: trial {best['number']}, SPL {best['spl']:.3f}, {best['params']}")
    if default is not None:
        print(f"ppo.yml (trial 0): SPL {default['spl']:.3f}")
    print(f"record: {path}; hyperparameters: {args.yaml}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
