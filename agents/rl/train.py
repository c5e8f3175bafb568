"""``lunar-nav train``: PPO, SAC and RecurrentPPO with SB3's ``learn`` and callbacks.

One run is one folder (``--out``):

* ``config.json``: the algorithm, env, observation, seed, env kwargs, hyperparameters and
  seed ranges. A rerun with the same settings resumes; different settings are refused.
* ``checkpoints/``: SB3's ``CheckpointCallback`` (with the replay buffer for SAC); a killed
  run restarts from the newest checkpoint and trains only the remaining steps
  (``reset_num_timesteps=False``).
* ``curve.csv``, ``evaluations.npz``, ``best_model.zip``: the validation curve (success
  rate and SPL on validation maps, `agents.rl.validation`) from SB3's ``EvalCallback``.
* ``tb/``: TensorBoard logs when tensorboard is installed.
* ``wall_time_s.txt``: the wall time spent so far, written after every rollout and kept
  across kills (`agents.rl.cards.WallClock`); the card's ``wall_time_s`` is its total.
* ``model.zip`` and its card ``model.json`` (`agents.rl.cards`) at the end.

Training maps come from `agents.rl.seeds.TRAIN`, validation maps from ``VALIDATION``.
Torch threads (``threads``, ``--threads``): 1 by default (the SAC and RecurrentPPO runs
of the README were trained so). Two threads speed PPO's gradient updates on 2 cores
(``scripts/bench_ppo_throughput.py`` measures both); the shipped ``ppo_memory_A`` was
trained with two. Whether the weights change with the count depends on the sizes: PPO
from scratch on one field (8 envs) trains other weights with two threads (the gradient
sums are split differently), while the 12-env fine-tuning of ``bc_dagger_ppo`` gave the
same weights, bit for bit, with one or two. So the count is part of the run's settings
(``config.json``, the card) and a rerun with the same count gives the same model.

Env processes (``processes``, ``--processes``; the command's default is 2 on a machine
with two or more CPUs): the training envs are stepped in that many processes at once
(`agents.rl.vec_env.SplitVecEnv`), with torch down to one thread while they step
(`RolloutThreads`). The envs, their order and their seeds are those of one process, so
the weights are the same, bit for bit, for any count (tested), and a resume may change it.
"""

from __future__ import annotations

import json
import re
import warnings
from pathlib import Path
from typing import Any

from agents.rl import cards, hyperparams
from agents.rl.envs import check_env_id, check_obs_mode, make_eval_env, make_train_env
from agents.rl.seeds import validation_seeds
from agents.rl.validation import (
    append_curve,
    evaluate_model,
    make_validation_callback,
    map_optima,
    read_curve,
    truncate_curve,
)

#: Algorithms trained by `train` (``bc_dagger`` is `agents.rl.imitation`).
RL_ALGOS = ("ppo", "sac", "recurrent_ppo")
#: ``config.json`` keys a resume may change: they do not change the weights.
RESUMABLE = ("command", "env_processes")
#: The observation an algorithm gets by default.
DEFAULT_OBS = {"ppo": "memory", "sac": "memory", "recurrent_ppo": "flat"}


class TrainingError(ValueError):
    """Settings that cannot train (one line for the CLI)."""


def _checkpoints(out: Path) -> list[tuple[int, Path]]:
    found = []
    for p in (out / "checkpoints").glob("rl_model_*_steps.zip"):
        m = re.fullmatch(r"rl_model_(\d+)_steps\.zip", p.name)
        if m:
            found.append((int(m.group(1)), p))
    return sorted(found)


def prepare_run(out: Path, config: dict[str, Any]) -> None:
    """Write ``config.json``, or check that an existing one matches (a resume)."""
    from agents.policies import jsonable

    out.mkdir(parents=True, exist_ok=True)
    path = out / "config.json"
    config = json.loads(json.dumps(jsonable(config)))  # as it reads back from the file
    if path.exists():
        old = json.loads(path.read_text())
        old.setdefault("torch_threads", 1)  # runs made before the setting existed
        # neither the command line nor the env processes change what a run learns
        keys = [k for k in config if k not in RESUMABLE and old.get(k) != config[k]]
        if keys:
            raise TrainingError(
                f"{out} holds a run with other settings ({', '.join(keys)} differ); "
                "use another --out or delete it"
            )
        return
    path.write_text(json.dumps(config, indent=2, sort_keys=True) + "\n")


def train(
    algo: str,
    env_id: str,
    out: Path,
    obs: str | None = None,
    timesteps: int | None = None,
    seed: int = 0,
    env_kwargs: dict[str, Any] | None = None,
    eval_maps: int = 20,
    eval_freq: int = 50_000,
    checkpoint_freq: int = 50_000,
    progress_bar: bool = True,
    name: str | None = None,
    command: str | None = None,
    also: list[tuple[str, dict[str, Any]]] | None = None,
    init_from: Path | None = None,
    overrides: dict[str, Any] | None = None,
    threads: int = 1,
    conf_file: Path | None = None,
    processes: int = 1,
) -> Path:
    """Train (or resume) one run; returns the path of ``model.zip``.

    Args:
        algo: one of `RL_ALGOS`.
        env_id: a registered LunarNav id (``LunarNav-A-v0``, ...).
        out: the run folder.
        obs: ``"flat"`` or ``"memory"`` (default `DEFAULT_OBS`).
        timesteps: env steps in all (default the YAML's ``n_timesteps``).
        seed: the run's seed (network init, training map sequence).
        env_kwargs: `lunar_nav_env.LunarNavConfig` fields (``sensor``, ``slip``,
            ``obstacle_region``, ...).
        eval_maps: validation maps per evaluation.
        eval_freq, checkpoint_freq: in env steps of all envs together (with several
            configurations the YAML's ``n_envs`` is rounded up to a multiple of their
            number, `make_train_env`; the callbacks count the envs actually made).
        progress_bar: SB3's progress bar (tqdm and rich).
        name: the model's name on its card.
        command: the command line stored on the card.
        also: more training configurations ``(env id, env kwargs)`` besides the first; the
            validation maps are those of the first.
        init_from: a model zip (say a BC + DAgger one) whose policy weights, log-std
            included, start this run (PPO fine-tuning); same network shape required.
        threads: torch threads (``torch.set_num_threads``).
        conf_file: an RL-Zoo YAML file instead of ``agents/hyperparams/ALGO.yml``.
        processes: processes that step the training envs (`SplitVecEnv`; 1: SB3's
            ``DummyVecEnv``). The weights are the same for any count; with more than one,
            torch runs one thread while the envs step (`RolloutThreads`).
    """
    import torch

    from agents.policies.sb3 import algo_class

    if algo not in RL_ALGOS:
        raise TrainingError(
            f"unknown algorithm {algo!r}; choose from {', '.join((*RL_ALGOS, 'bc_dagger'))}"
        )
    check_env_id(env_id)
    obs = check_obs_mode(obs or DEFAULT_OBS[algo])
    zoo, kwargs = hyperparams.load(algo, env_id, conf_file)
    for k, v in (overrides or {}).items():
        (zoo if k in hyperparams.ZOO_KEYS else kwargs)[k] = v
    total = int(timesteps if timesteps is not None else zoo.get("n_timesteps", 1e6))
    if total < 1:
        raise TrainingError(f"--timesteps must be positive, got {total}")
    if threads < 1:
        raise TrainingError(f"--threads must be at least 1, got {threads}")
    if processes < 1:
        raise TrainingError(f"--processes must be at least 1, got {processes}")
    n_envs = int(zoo.get("n_envs", 1))
    env_kwargs = dict(env_kwargs or {})
    also = [(e, dict(k)) for e, k in (also or [])]
    for e, _ in also:
        check_env_id(e)
    out = Path(out)
    config = {
        "algo": algo,
        "env_id": env_id,
        "obs": obs,
        "timesteps": total,
        "seed": seed,
        "env_kwargs": env_kwargs,
        "n_envs": n_envs,
        "policy": zoo.get("policy", "MlpPolicy"),
        "hyperparams": {k: repr(v) if k == "policy_kwargs" else v for k, v in kwargs.items()},
        "eval_maps": eval_maps,
        "also": also,
        "init_from": str(init_from) if init_from else None,
        "seed_ranges": cards.seed_ranges(),
        "torch_threads": threads,
        "env_processes": processes,
        "command": command,
    }
    prepare_run(out, config)
    commit = cards.git_commit()  # the code this (re)start runs, not the checkout at its end
    clock = cards.WallClock(out)  # a kill loses at most the time since its last rollout
    torch.set_num_threads(threads)
    cls = algo_class(algo)
    venv = make_train_env(env_id, obs, n_envs, seed, env_kwargs, also=also, processes=processes)
    seeds = validation_seeds(eval_maps)
    eval_env = make_eval_env(env_id, obs, seeds, env_kwargs)
    optima = map_optima(env_id, seeds, env_kwargs, cache=out / "optima.json")
    ckpts = _checkpoints(out)
    tb = None
    try:
        import tensorboard  # noqa: F401

        tb = str(out / "tb")
    except ImportError:
        pass
    if ckpts:
        done, path = ckpts[-1]
        model = cls.load(str(path), env=venv, device="cpu", tensorboard_log=tb)
        buf = out / "checkpoints" / f"rl_model_replay_buffer_{done}_steps.pkl"
        if buf.exists() and hasattr(model, "load_replay_buffer"):
            model.load_replay_buffer(str(buf))
        truncate_curve(out / "curve.csv", done)
        print(f"resuming {out} from {path.name} ({done} of {total} steps)")
    else:
        done = 0
        model = cls(
            zoo.get("policy", "MlpPolicy"),
            venv,
            seed=seed,
            device="cpu",
            tensorboard_log=tb,
            verbose=0,
            **kwargs,
        )
        if init_from is not None:
            try:
                source = cls.load(str(init_from), device="cpu")
                model.policy.load_state_dict(source.policy.state_dict())
            except Exception as e:  # a missing file, another algorithm or network shape
                raise TrainingError(
                    f"cannot start from {init_from}: {type(e).__name__}: {e}"
                ) from e
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback

    from agents.rl.vec_env import RolloutThreads

    callbacks = CallbackList(
        [
            CheckpointCallback(
                save_freq=max(checkpoint_freq // venv.num_envs, 1),
                save_path=str(out / "checkpoints"),
                save_replay_buffer=algo == "sac",
            ),
            make_validation_callback(eval_env, optima, out, max(eval_freq // venv.num_envs, 1)),
            make_wall_clock_callback(clock),
            *([RolloutThreads(1)] if processes > 1 and threads > 1 else []),
        ]
    )
    if total > done:
        with warnings.catch_warnings():
            # EvalCallback warns when the validation env (one DummyVecEnv) is not of the
            # training envs' VecEnv type; a SplitVecEnv holds the same kind of envs
            warnings.filterwarnings("ignore", "Training and eval env are not of the same type")
            model.learn(
                total_timesteps=total - done,
                callback=callbacks,
                reset_num_timesteps=done == 0,
                progress_bar=progress_bar,
                tb_log_name=algo,
            )
    model_path = out / "model.zip"
    model.save(str(model_path))
    curve = read_curve(out / "curve.csv")
    if not curve or curve[-1]["timesteps"] < model.num_timesteps:  # validate the final model
        row = {"timesteps": model.num_timesteps, **evaluate_model(model, eval_env, optima)}
        append_curve(out / "curve.csv", row)
        curve.append(row)
    cards.write_card(
        model_path,
        {
            "name": name or out.name,
            "algo": algo,
            "env_id": env_id,
            "env_ids": [env_id, *(e for e, _ in also)],
            "also": also,
            "init_from": str(init_from) if init_from else None,
            "env_kwargs": env_kwargs,
            "obs": obs,
            "encoder": _encoder_kwargs(venv),
            "wrappers": [_wrapper_name(obs)],
            "seed": seed,
            "seed_ranges": cards.seed_ranges(),
            "torch_threads": threads,
            "env_processes": processes,
            "timesteps": int(model.num_timesteps),
            "wall_time_s": round(clock.tick(), 1),
            "commit": commit,
            "command": command,
            "hyperparams": config["hyperparams"],
            "validation": {"maps": eval_maps, "last": curve[-1] if curve else None},
            "evaluation": {},
        },
    )
    venv.close()
    eval_env.close()
    return model_path


def make_wall_clock_callback(clock: cards.WallClock) -> Any:
    """An SB3 callback that writes the run's wall time after every rollout.

    (Made in a function, like `agents.rl.validation.make_validation_callback`: SB3 is
    imported only when training, so that the CLI answers without torch.)
    """
    from stable_baselines3.common.callbacks import BaseCallback

    class _WallClock(BaseCallback):
        def _on_step(self) -> bool:
            return True

        def _on_rollout_end(self) -> None:
            clock.tick()

    return _WallClock()


def _encoder_kwargs(venv: Any) -> dict[str, Any]:
    """The memory encoder's settings of the training envs ({} for the flat observation),
    read from env 0, which a `SplitVecEnv` steps in this process."""
    try:
        encoder = venv.get_attr("encoder", [0])[0]
    except AttributeError:
        return {}
    return encoder.kwargs()


def _wrapper_name(obs: str) -> str:
    from lunar_nav_env.wrappers import WRAPPERS

    cls = WRAPPERS[obs]
    return f"{cls.__module__}.{cls.__name__}"
