"""An Optuna study of PPO's hyperparameters on validation maps (``scripts/tune_agents.py``).

What a trial is: one `agents.rl.train.train` run of PPO from scratch on the memory
observation, ``budget.timesteps`` env steps, every trial with the same training seed (so
trials differ by their hyperparameters, not by their network initialisation or map
sequence), with the hyperparameters of `PPO_SPACE` drawn by Optuna and the rest from
``agents/hyperparams/ppo.yml``. Its score is the SPL (success weighted by path length) of
the final model on ``budget.eval_maps`` validation maps (seeds 4 000 000+; never the
evaluation seeds 0-499, which is also why this is our own study and not rl_zoo3's
``-optimize``, whose evaluation env would reset with seeds from 0). Trial 0 is the YAML's
values, so the record says how the shipped settings rank. The network shape is not
searched: the shipped BC + DAgger model, which PPO fine-tunes, fixes it.

Store: ``DIR/study.sqlite`` (Optuna's RDB storage) holds every trial as it completes;
``DIR/trials/<key>/`` is each trial's training run (checkpoints, curve), keyed by a digest
of its hyperparameters. A killed study resumes: trials left running are marked failed and
enqueued again with the same parameters, and their training resumes from its last
checkpoint. By default one trial runs at a time, with two torch threads: the study is then
deterministic (TPE is seeded, each trial's training is seeded), so a rerun gives the same
trials. With ``workers > 1`` (give ``torch_threads=1``) trials run in parallel processes on
one storage, each sampler seeded apart and TPE's ``constant_liar`` keeping them from
drawing alike; which parameters later trials draw then depends on the order in which
earlier ones finish, while each trial's score is still fixed by its parameters. The
record (`study_record`) goes to ``docs/rl/tuning-ppo.json``.
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from agents.rl.seeds import VALIDATION

#: name -> ("float", low, high, log) | ("cat", choices), as the planners' `SPACES`
#: (`agents.tuning.study`). ``log_std_init`` goes into
#: ``policy_kwargs``; the others are PPO keyword arguments.
PPO_SPACE: dict[str, tuple] = {
    "learning_rate": ("float", 5e-5, 1.5e-3, True),
    "n_steps": ("cat", (128, 256, 512)),
    "batch_size": ("cat", (256, 512, 1024)),
    "n_epochs": ("cat", (3, 5, 10)),
    "gamma": ("cat", (0.99, 0.995, 0.999)),
    "gae_lambda": ("cat", (0.9, 0.95, 0.98)),
    "clip_range": ("cat", (0.1, 0.2, 0.3)),
    "ent_coef": ("cat", (0.0, 1e-4, 1e-3, 1e-2)),
    "log_std_init": ("float", -1.5, 0.0, False),
}
#: The env ids of ``ppo.yml`` (and ``ppo_tuned.yml``).
PPO_ENV_IDS = ("LunarNav-v0", "LunarNav-A-v0", "LunarNav-B-v0", "LunarNav-C-v0")
OBJECTIVE = (
    "SPL of the final model on the budget's validation maps (success weighted by the "
    "exact optimum over max(walked, optimum); Anderson et al. 2018), maximised"
)


@dataclass(frozen=True)
class AgentBudget:
    """What the study gets.

    Attributes:
        n_trials: completed trials (trial 0 is ``ppo.yml``'s values).
        timesteps: env steps of PPO per trial.
        env_id, region: the training and validation configuration.
        eval_maps: validation maps of the score (the first of ``seeds.VALIDATION``).
        eval_freq: env steps between validations (the curve of each trial).
        train_seed: the training seed of every trial.
        sampler_seed, n_startup_trials: TPE's seed and random start-up trials.
        torch_threads: torch threads of each trial's training (2: one trial at a time uses
            both cores; see `agents.rl.train`).
    """

    n_trials: int = 20
    timesteps: int = 200_000
    env_id: str = "LunarNav-A-v0"
    region: str = "paper"
    eval_maps: int = 40
    eval_freq: int = 100_000
    train_seed: int = 0
    sampler_seed: int = 0
    n_startup_trials: int = 8
    torch_threads: int = 2

    def __post_init__(self) -> None:
        if self.n_trials < 1 or self.timesteps < 1:
            raise ValueError(
                f"n_trials and timesteps must be >= 1, got {self.n_trials}, {self.timesteps}"
            )
        if not 1 <= self.eval_maps <= len(VALIDATION):
            raise ValueError(f"eval_maps must be in 1..{len(VALIDATION)}, got {self.eval_maps}")
        if self.torch_threads < 1:
            raise ValueError(f"torch_threads must be >= 1, got {self.torch_threads}")
        if self.region not in ("paper", "full"):
            raise ValueError(f"unknown obstacle region {self.region!r} (paper, full)")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def default_params(env_id: str = "LunarNav-A-v0") -> dict[str, Any]:
    """``ppo.yml``'s value of every parameter of `PPO_SPACE`."""
    from agents.rl import hyperparams

    _, kwargs = hyperparams.load("ppo", env_id)
    out = {}
    for name in PPO_SPACE:
        if name == "log_std_init":
            out[name] = float(kwargs.get("policy_kwargs", {}).get("log_std_init", 0.0))
        else:
            out[name] = kwargs[name]
    return out


def overrides_of(params: dict[str, Any], env_id: str = "LunarNav-A-v0") -> dict[str, Any]:
    """`agents.rl.train.train`'s ``overrides`` for one parameter set."""
    from agents.rl import hyperparams

    _, kwargs = hyperparams.load("ppo", env_id)
    out = {k: v for k, v in params.items() if k != "log_std_init"}
    if "log_std_init" in params:
        pk = dict(kwargs.get("policy_kwargs", {}))
        pk["log_std_init"] = float(params["log_std_init"])
        out["policy_kwargs"] = pk
    return out


def suggest(trial: Any, space: dict[str, tuple] = PPO_SPACE) -> dict[str, Any]:
    """Draw one parameter set (the planners' studies' `agents.tuning.study.suggest`)."""
    from agents.tuning.study import suggest as suggest_space

    return suggest_space(trial, space)


def params_key(params: dict[str, Any], budget: AgentBudget) -> str:
    blob = json.dumps({"params": params, "budget": budget.to_dict()}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def run_trial(params: dict[str, Any], budget: AgentBudget, out_dir: Path) -> dict[str, Any]:
    """Train one parameter set (or resume its run) and score its final model."""
    from agents.rl.train import train
    from agents.rl.validation import read_curve

    run = out_dir / "trials" / params_key(params, budget)
    train(
        "ppo",
        budget.env_id,
        run,
        obs="memory",
        timesteps=budget.timesteps,
        seed=budget.train_seed,
        env_kwargs={"sensor": "virtual", "slip": 1.0, "obstacle_region": budget.region},
        eval_maps=budget.eval_maps,
        eval_freq=budget.eval_freq,
        checkpoint_freq=budget.eval_freq,
        progress_bar=False,
        name=f"tune-{run.name}",
        overrides=overrides_of(params, budget.env_id),
        threads=budget.torch_threads,
    )
    curve = read_curve(run / "curve.csv")
    wall = float((run / "wall_time_s.txt").read_text()) if (run / "wall_time_s.txt").exists() else 0
    return {
        "spl": curve[-1]["spl"],
        "success_rate": curve[-1]["success_rate"],
        "curve": [[int(r["timesteps"]), r["success_rate"], r["spl"]] for r in curve],
        "wall_time_s": round(wall, 1),
        "run": run.name,
    }


def _storage(out_dir: Path) -> str:
    return f"sqlite:///{out_dir / 'study.sqlite'}"


def open_study(budget: AgentBudget, out_dir: Path, worker: int = 0) -> Any:
    """Create or load the study; a study made with another budget is refused.

    `worker` offsets the sampler's seed: parallel workers with one seed would draw the
    same random start-up trials."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    out_dir.mkdir(parents=True, exist_ok=True)
    study = optuna.create_study(
        study_name="ppo",
        storage=_storage(out_dir),
        direction="maximize",
        sampler=optuna.samplers.TPESampler(
            seed=budget.sampler_seed + worker,
            n_startup_trials=budget.n_startup_trials,
            constant_liar=True,
        ),
        load_if_exists=True,
    )
    stored = study.user_attrs.get("budget")
    if stored is None:
        study.set_user_attr("budget", budget.to_dict())
        study.set_user_attr("objective", OBJECTIVE)
        study.enqueue_trial(default_params(budget.env_id))
    elif stored != budget.to_dict():
        raise ValueError(
            f"the study in {out_dir} was made with budget {stored}, not {budget.to_dict()}; "
            "use another directory"
        )
    return study


def requeue_stale(study: Any) -> int:
    """Fail the trials left running by a killed study and enqueue their parameters again.

    Call it only when no worker is running (`run_agent_study` does, before starting any)."""
    from optuna.trial import TrialState

    stale = study.get_trials(deepcopy=False, states=(TrialState.RUNNING,))
    for t in stale:
        study.tell(t.number, state=TrialState.FAIL)
        study.enqueue_trial(t.params)
    return len(stale)


def _worker(
    budget_dict: dict[str, Any], out_dir: str, log: Callable[[str], None], worker: int = 0
) -> int:
    """Ask, train and tell until the budget's trials are complete or running; returns the
    number of trials this worker finished."""
    from optuna.trial import TrialState

    budget = AgentBudget(**budget_dict)
    out = Path(out_dir)
    study = open_study(budget, out, worker)
    finished = 0
    while True:
        busy = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.RUNNING))
        if len(busy) >= budget.n_trials:
            return finished
        trial = study.ask()
        params = suggest(trial)
        t0 = time.perf_counter()
        result = run_trial(params, budget, out)
        for k, v in result.items():
            trial.set_user_attr(k, v)
        study.tell(trial, result["spl"])
        finished += 1
        log(
            f"ppo trial {trial.number}: SPL {result['spl']:.3f}, reached "
            f"{100 * result['success_rate']:.0f} % in {time.perf_counter() - t0:.0f} s "
            f"{ {k: (round(v, 6) if isinstance(v, float) else v) for k, v in params.items()} }"
        )


def run_agent_study(
    budget: AgentBudget, out_dir: Path, workers: int = 1, log: Callable[[str], None] = print
) -> Any:
    """Run (or resume) the study until `budget.n_trials` trials are complete."""
    from optuna.trial import TrialState

    study = open_study(budget, out_dir)
    n = requeue_stale(study)
    if n:
        log(f"resumed: {n} trial(s) left running were enqueued again")
    if workers > 1:
        from joblib import Parallel, delayed

        Parallel(n_jobs=workers)(
            delayed(_worker)(budget.to_dict(), str(out_dir), print, i) for i in range(workers)
        )
    else:
        _worker(budget.to_dict(), str(out_dir), log)
    study = open_study(budget, out_dir)
    done = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    if len(done) < budget.n_trials:
        raise RuntimeError(f"{len(done)} of {budget.n_trials} trials complete in {out_dir}")
    return study


def study_record(study: Any) -> dict[str, Any]:
    """The JSON record: budget, objective, space, every complete trial, the best, and the
    first complete trial of ``ppo.yml``'s values (trial 0 unless a kill interrupted it)."""
    from optuna.trial import TrialState

    trials = [
        {"number": t.number, "params": dict(t.params), "spl": float(t.value), **t.user_attrs}
        for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    ]
    trials.sort(key=lambda r: r["number"])
    best = max(trials, key=lambda r: (r["spl"], -r["number"]))
    yaml_values = default_params(study.user_attrs["budget"]["env_id"])
    defaults = next((t for t in trials if t["params"] == yaml_values), None)
    return {
        "algo": "ppo",
        "budget": study.user_attrs["budget"],
        "objective": study.user_attrs["objective"],
        "space": {k: list(v[1]) if v[0] == "cat" else list(v) for k, v in PPO_SPACE.items()},
        "n_trials_complete": len(trials),
        "defaults_trial": defaults,
        "best": best,
        "trials": trials,
    }


def write_record(record: dict[str, Any], path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=1, sort_keys=True, default=float) + "\n")
    return path


def tuned_yaml(record: dict[str, Any]) -> str:
    """``ppo.yml`` with the record's best parameters: the text of ``ppo_tuned.yml``."""
    import yaml

    from agents.rl.hyperparams import hyperparams_file

    entry = yaml.safe_load(hyperparams_file("ppo").read_text())["default"]
    best = record["best"]
    params = dict(best["params"])
    pk = entry["policy_kwargs"]
    log_std = float(params.pop("log_std_init"))
    yaml_log_std = default_params(record["budget"]["env_id"])["log_std_init"]
    entry["policy_kwargs"] = pk.replace(
        f"log_std_init={yaml_log_std!r}", f"log_std_init={log_std!r}"
    )
    if entry["policy_kwargs"] == pk:
        raise ValueError(f"cannot place log_std_init in policy_kwargs {pk!r}")
    entry.update(params)
    b = record["budget"]
    head = (
        "# PPO with the best parameters of the Optuna study (scripts/tune_agents.py; record\n"
        "# docs/rl/tuning-ppo.json): trial {n}, SPL {spl:.3f} on {maps} validation maps of\n"
        "# {env} ({region} field) after {steps} env steps, against {dspl:.3f} for ppo.yml.\n"
        "# Written by `python scripts/tune_agents.py --record-only`; the other keys are ppo.yml's.\n"
        "# lunar-nav train --algo ppo --conf-file agents/hyperparams/ppo_tuned.yml ...\n"
    ).format(
        n=best["number"],
        spl=best["spl"],
        maps=b["eval_maps"],
        env=b["env_id"],
        region=b["region"],
        steps=b["timesteps"],
        dspl=record["defaults_trial"]["spl"] if record["defaults_trial"] else float("nan"),
    )
    body = yaml.safe_dump({"default": entry}, sort_keys=True)
    ids = "".join(f"{e}: *ppo_tuned\n" for e in PPO_ENV_IDS)
    body = body.replace("default:\n", "default: &ppo_tuned\n", 1)
    return head + body + "\n" + ids
