"""Planner-guided learning: behaviour cloning plus DAgger with a planner as the expert.

The expert is `agents.policies.planner_policy.PlannerPolicy` (RAPF by default), driven on
the raw observation exactly as in the benchmark; the learner is the actor of an SB3 PPO
``MlpPolicy`` on the obstacle-memory observation (`lunar_nav_env.wrappers.MemoryEncoder`).
The result is saved as an SB3 PPO model (``PPO.load`` reads it; ``sb3:NAME`` benchmarks it).

Why hand-written and not the ``imitation`` library: it pins gymnasium 0.29 and SB3 2.2,
which this project's gymnasium 1.x / SB3 2.x cannot install beside. The loop is short:

1. Round 0: the expert drives ``expert_episodes`` episodes per training configuration;
   every (observation, expert action) pair is kept.
2. Rounds 1 ... R (DAgger, Ross et al. 2011): the learner drives, with the expert's action
   taken instead with probability beta_k (0.5 in round 1, 0 afterwards); the expert sees
   every observation (so its memory and plan follow the learner's states) and labels every
   step with the action it would take there. The data are aggregated.
3. After every round the actor is fitted to all data so far (mean action, mean squared
   error, Adam), its log-std set to ``log_std`` (a near-deterministic Gaussian, should PPO
   fine-tune it), and it is validated (success rate, SPL) on validation maps.

Every round's data and model are written as the round ends (``rounds/``, ``checkpoints/``),
with the curve (``curve.csv``): a rerun of the same command resumes after the last
finished round. Training maps are drawn from `agents.rl.seeds.TRAIN`, one generator per
(run seed, round, configuration); validation maps are `agents.rl.seeds.VALIDATION`.
The env steps of the card count every step taken, expert-driven or not.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from agents.rl import cards
from agents.rl.envs import check_env_id, make_eval_env
from agents.rl.seeds import TRAIN, validation_seeds
from agents.rl.train import TrainingError, prepare_run
from agents.rl.validation import append_curve, evaluate_model, map_optima, read_curve


@dataclass(frozen=True)
class DaggerSettings:
    """Budget and fitting settings of `train_bc_dagger` (defaults: the shipped model).

    Attributes:
        expert: the planner of the expert `PlannerPolicy`.
        expert_replan: the expert's replanning rule. ``"every_step"`` (a plan from the
            current pose at every step) makes its action a function of what the learner
            sees (the remembered obstacles, the believed pose and the goal); with the
            paper's rule the action also depends on where the last plan was made, which no
            observation shows, and the cloned policy turned the wrong way in free space.
        expert_safety_layer: run the expert's commands through the safety layer. Off by
            default: its looks (turns in place toward ground the camera has not seen) follow
            the seen-ground map, which no observation shows either; its labels taught the
            learner to spin in place.
        expert_episodes: round-0 episodes per configuration (expert driving).
        rounds: DAgger rounds after round 0.
        round_episodes: episodes per configuration in each DAgger round.
        beta: probability of the expert's action in DAgger round 1 (0 afterwards).
        epochs: passes over the aggregated data after each round.
        batch_size, learning_rate: Adam on the mean squared error of the mean action.
        net_arch: hidden layers of the actor (and of the unused critic).
        log_std: the Gaussian's log standard deviation after fitting.
        eval_maps: validation maps per configuration.
    """

    expert: str = "rapf"
    expert_replan: str = "every_step"
    expert_safety_layer: bool = False
    expert_episodes: int = 50
    rounds: int = 3
    round_episodes: int = 25
    beta: float = 0.5
    epochs: int = 20
    batch_size: int = 512
    learning_rate: float = 1e-3
    net_arch: tuple[int, ...] = (256, 256)
    log_std: float = -2.0
    eval_maps: int = 10

    def __post_init__(self) -> None:
        for name in ("expert_episodes", "round_episodes", "epochs", "batch_size", "eval_maps"):
            if getattr(self, name) < 1:
                raise TrainingError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.rounds < 0:
            raise TrainingError(f"rounds must be >= 0, got {self.rounds}")
        if not 0.0 <= self.beta <= 1.0:
            raise TrainingError(f"beta must be in [0, 1], got {self.beta}")


@dataclass
class _Config:
    """One training configuration: an env id and its env kwargs."""

    env_id: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)

    @property
    def label(self) -> str:
        region = self.env_kwargs.get("obstacle_region", "paper")
        return f"{self.env_id}/{region}"


def _learner(venv: Any, settings: DaggerSettings, seed: int) -> Any:
    from stable_baselines3 import PPO

    arch = list(settings.net_arch)
    return PPO(
        "MlpPolicy",
        venv,
        seed=seed,
        device="cpu",
        verbose=0,
        policy_kwargs={"net_arch": {"pi": arch, "vf": arch}, "log_std_init": settings.log_std},
    )


def _episode(
    env: gym.Env,
    encoder: Any,
    seed: int,
    expert_name: str,
    expert_replan: str,
    expert_safety: bool,
    learner: Any,
    beta: float,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray, int, bool]:
    """One episode; returns (observations, expert actions, env steps, reached).

    Its own loop rather than `agents.rollout.rollout`: that loop drives one policy, while
    here the expert labels every step and the executed action is the learner's or the
    expert's (beta).
    """
    from agents.policies.planner_policy import PlannerPolicy

    obs, _ = env.reset(seed=seed)
    encoder.reset()
    expert = PlannerPolicy.for_env(
        env, expert_name, replan=expert_replan, safety_layer=expert_safety
    )
    xs, ys = [], []
    start = np.ones(1, bool)
    steps, reached = 0, False
    while True:
        x = encoder.encode(obs)
        a_exp, _ = expert.predict(obs, None, start, deterministic=True)
        start = np.zeros(1, bool)
        if expert.gave_up:
            break
        xs.append(x)
        ys.append(np.asarray(a_exp, np.float32))
        if learner is None or rng.random() < beta:
            action = a_exp
        else:
            action, _ = learner.predict(x, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        steps += 1
        if terminated or truncated:
            reached = bool(info["is_success"])
            break
    if not xs:
        return np.zeros((0, encoder.size), np.float32), np.zeros((0, 2), np.float32), steps, False
    return np.stack(xs), np.stack(ys), steps, reached


def _fit(model: Any, x: np.ndarray, y: np.ndarray, settings: DaggerSettings, seed: int) -> float:
    """Fit the actor's mean to the expert actions; returns the last epoch's mean loss."""
    import torch

    policy = model.policy
    policy.set_training_mode(True)
    params = (
        list(policy.features_extractor.parameters())
        + list(policy.mlp_extractor.policy_net.parameters())
        + list(policy.action_net.parameters())
    )
    opt = torch.optim.Adam(params, lr=settings.learning_rate)
    xt = torch.as_tensor(x, dtype=torch.float32)
    yt = torch.as_tensor(y, dtype=torch.float32)
    gen = torch.Generator().manual_seed(seed)
    n = xt.shape[0]
    loss_mean = float("nan")
    for _ in range(settings.epochs):
        perm = torch.randperm(n, generator=gen)
        total, count = 0.0, 0
        for i in range(0, n, settings.batch_size):
            idx = perm[i : i + settings.batch_size]
            feats = policy.extract_features(xt[idx], policy.pi_features_extractor)
            mean = policy.action_net(policy.mlp_extractor.forward_actor(feats))
            loss = torch.mean((mean - yt[idx]) ** 2)
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += loss.item() * len(idx)
            count += len(idx)
        loss_mean = total / count
    with torch.no_grad():
        policy.log_std.fill_(settings.log_std)
    policy.set_training_mode(False)
    return loss_mean


def train_bc_dagger(
    env_ids: list[str],
    out: Path,
    seed: int = 0,
    env_kwargs: dict[str, Any] | None = None,
    obstacle_regions: tuple[str, ...] = ("paper",),
    settings: DaggerSettings | None = None,
    name: str | None = None,
    command: str | None = None,
) -> Path:
    """Behaviour cloning + DAgger on every (env id, obstacle region); returns the model zip."""
    import torch
    from stable_baselines3.common.vec_env import DummyVecEnv

    from lunar_nav_env.wrappers import MemoryEncoder, MemoryLunarNav

    settings = settings or DaggerSettings()
    for e in env_ids:
        check_env_id(e)
    base_kwargs = dict(env_kwargs or {})
    configs = [
        _Config(e, {**base_kwargs, "obstacle_region": r}) for e in env_ids for r in obstacle_regions
    ]
    out = Path(out)
    prepare_run(
        out,
        {
            "algo": "bc_dagger",
            "env_ids": list(env_ids),
            "obstacle_regions": list(obstacle_regions),
            "env_kwargs": base_kwargs,
            "obs": "memory",
            "seed": seed,
            "settings": asdict(settings),
            "seed_ranges": cards.seed_ranges(),
            "command": command,
        },
    )
    commit = cards.git_commit()  # the code this (re)start runs, not the checkout at its end
    torch.set_num_threads(1)
    torch.manual_seed(seed)
    envs = [gym.make(c.env_id, **c.env_kwargs) for c in configs]
    encoders = [MemoryEncoder.for_env(env) for env in envs]
    venv = DummyVecEnv([lambda: MemoryLunarNav(gym.make(configs[0].env_id))])
    vseeds = validation_seeds(settings.eval_maps)
    evals = [make_eval_env(c.env_id, "memory", vseeds, c.env_kwargs) for c in configs]
    optima = [
        map_optima(c.env_id, vseeds, c.env_kwargs, cache=out / "optima.json") for c in configs
    ]
    (out / "rounds").mkdir(exist_ok=True)
    (out / "checkpoints").mkdir(exist_ok=True)
    model = _learner(venv, settings, seed)
    xs: list[np.ndarray] = []
    ys: list[np.ndarray] = []
    state_path = out / "rounds" / "state.json"
    state = json.loads(state_path.read_text()) if state_path.exists() else {"done": -1}
    steps_total = int(state.get("steps", 0))
    clock = cards.WallClock(out, fallback_s=float(state.get("wall_time_s", 0.0)))
    for k in range(state["done"] + 1):  # resume: read back finished rounds
        with np.load(out / "rounds" / f"round_{k}.npz") as d:
            xs.append(d["x"])
            ys.append(d["y"])
    if state["done"] >= 0:
        from stable_baselines3 import PPO

        model = PPO.load(str(out / "checkpoints" / f"round_{state['done']}.zip"), env=venv)
        print(f"resuming {out} after round {state['done']} ({steps_total} env steps)")
    curve_rows = [r for r in read_curve(out / "curve.csv") if r["timesteps"] <= steps_total]
    if len(curve_rows) != state["done"] + 1:
        raise TrainingError(f"{out}: curve.csv does not match rounds/state.json; delete the run")
    for k in range(state["done"] + 1, settings.rounds + 1):
        t0 = time.perf_counter()
        beta = 1.0 if k == 0 else (settings.beta if k == 1 else 0.0)
        n_ep = settings.expert_episodes if k == 0 else settings.round_episodes
        learner = None if k == 0 else model
        rx, ry, reached, episodes = [], [], 0, 0
        for ci, (env, enc) in enumerate(zip(envs, encoders, strict=True)):
            rng = np.random.default_rng([seed, k, ci])
            for s in rng.integers(len(TRAIN), size=n_ep):
                x, y, n, ok = _episode(
                    env,
                    enc,
                    int(TRAIN[int(s)]),
                    settings.expert,
                    settings.expert_replan,
                    settings.expert_safety_layer,
                    learner,
                    beta,
                    rng,
                )
                rx.append(x)
                ry.append(y)
                steps_total += n
                reached += ok
                episodes += 1
                clock.tick()
        xs.append(np.concatenate(rx))
        ys.append(np.concatenate(ry))
        loss = _fit(model, np.concatenate(xs), np.concatenate(ys), settings, seed + k)
        model.num_timesteps = steps_total
        results = [evaluate_model(model, ev, opt) for ev, opt in zip(evals, optima, strict=True)]
        row = {
            "timesteps": steps_total,
            "success_rate": float(np.mean([r["success_rate"] for r in results])),
            "spl": float(np.mean([r["spl"] for r in results])),
            "mean_reward": float(np.mean([r["mean_reward"] for r in results])),
        }
        np.savez_compressed(out / "rounds" / f"round_{k}.npz", x=xs[-1], y=ys[-1])
        model.save(str(out / "checkpoints" / f"round_{k}.zip"))
        append_curve(out / "curve.csv", row)
        per_config = {
            c.label: {"success_rate": r["success_rate"], "spl": r["spl"]}
            for c, r in zip(configs, results, strict=True)
        }
        state = {
            "done": k,
            "steps": steps_total,
            "wall_time_s": clock.tick(),
            "last": {**row, "per_config": per_config, "loss": loss},
        }
        state_path.write_text(json.dumps(state, indent=1))
        print(
            f"round {k}: beta {beta:.2f}, {episodes} episodes ({reached} reached), "
            f"{sum(len(a) for a in xs)} samples, loss {loss:.4f}, {steps_total} env steps; "
            f"validation success {row['success_rate']:.3f}, SPL {row['spl']:.3f} "
            f"({time.perf_counter() - t0:.0f} s)",
            flush=True,
        )
    model_path = out / "model.zip"
    model.save(str(model_path))
    cards.write_card(
        model_path,
        {
            "name": name or out.name,
            "algo": "bc_dagger",
            "env_id": env_ids[0],
            "env_ids": list(env_ids),
            "env_kwargs": base_kwargs,
            "obstacle_regions": list(obstacle_regions),
            "obs": "memory",
            "encoder": encoders[0].kwargs(),
            "wrappers": ["lunar_nav_env.wrappers.MemoryLunarNav"],
            "expert": f"PlannerPolicy({settings.expert!r})",
            "seed": seed,
            "seed_ranges": cards.seed_ranges(),
            "timesteps": steps_total,
            "wall_time_s": round(clock.tick(), 1),
            "commit": commit,
            "command": command,
            "settings": asdict(settings),
            "validation": {"maps_per_config": settings.eval_maps, "last": state.get("last")},
            "evaluation": {},
        },
    )
    for env in envs:
        env.close()
    return model_path
