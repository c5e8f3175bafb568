"""Trained Stable-Baselines3 models as benchmark policies (``sb3:NAME_OR_PATH``).

A model is a ``.zip`` saved by SB3 with a JSON card next to it (same stem, ``.json``;
written by `agents.rl.cards`) that says how its observation is built: ``obs`` (``"flat"``
or ``"memory"``, `lunar_nav_env.wrappers.WRAPPERS`), the encoder's settings and the
algorithm. Shipped models live in ``agents/models/`` and are named by their stem
(``sb3:bc_dagger_rapf``); any other zip is named by its path.

`SB3Policy` takes the env's raw Dict observation, as every policy of the benchmark does,
and builds the model's input itself with the same code as the training wrapper
(`FlattenLunarNav` / `MemoryEncoder`), one encoder per env index of a batch, reset on
``episode_start``; recurrent models (sb3-contrib's RecurrentPPO) get their LSTM state passed
through. It never reads the true pose.
"""

from __future__ import annotations

import hashlib
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from agents.policies.batching import per_env

#: Folder of the shipped models (package data).
MODELS_DIR = Path(__file__).resolve().parents[1] / "models"

#: Algorithm name (as on the cards and `lunar-nav train --algo`) -> (module, class).
ALGO_CLASSES = {
    "ppo": ("stable_baselines3", "PPO"),
    "sac": ("stable_baselines3", "SAC"),
    "recurrent_ppo": ("sb3_contrib", "RecurrentPPO"),
    # Behaviour cloning + DAgger trains the actor of an SB3 PPO policy and saves it as PPO.
    "bc_dagger": ("stable_baselines3", "PPO"),
}


class SB3ModelError(ValueError):
    """A model that cannot be used (missing, unreadable, or the wrong observation)."""


def shipped_models() -> list[str]:
    """Names of the models in ``agents/models/`` (zips with a card)."""
    return sorted(p.stem for p in MODELS_DIR.glob("*.zip") if p.with_suffix(".json").exists())


def resolve_model(name_or_path: str) -> tuple[Path, dict[str, Any]]:
    """The zip and its card for a shipped name or a path.

    Raises:
        SB3ModelError: no such model, or no readable card next to it.
    """
    p = Path(name_or_path)
    if p.suffix != ".zip":
        shipped = MODELS_DIR / f"{name_or_path}.zip"
        p = shipped if shipped.exists() else p.with_suffix(".zip")
    if not p.exists():
        known = ", ".join(shipped_models()) or "none"
        raise SB3ModelError(
            f"no SB3 model {name_or_path!r}: neither a shipped model (shipped: {known}) nor an "
            "existing .zip path"
        )
    card_path = p.with_suffix(".json")
    if not card_path.exists():
        raise SB3ModelError(
            f"model {p} has no card {card_path.name} next to it (it says how the observation "
            "is built; `lunar-nav train` writes it)"
        )
    try:
        card = json.loads(card_path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise SB3ModelError(f"cannot read the card {card_path}: {e}") from e
    for key in ("algo", "obs"):
        if key not in card:
            raise SB3ModelError(f"the card {card_path} has no {key!r}")
    return p, card


def algo_class(algo: str) -> Any:
    """The SB3 / sb3-contrib class of `algo` (a key of `ALGO_CLASSES`)."""
    if algo not in ALGO_CLASSES:
        raise SB3ModelError(f"unknown algorithm {algo!r}; choose from {', '.join(ALGO_CLASSES)}")
    module, cls = ALGO_CLASSES[algo]
    try:
        mod = __import__(module, fromlist=[cls])
    except ImportError as e:
        extra = "sb3-contrib" if module == "sb3_contrib" else "the rl extra"
        raise SB3ModelError(f"algorithm {algo!r} needs {extra} ({e})") from e
    return getattr(mod, cls)


_CACHE: dict[tuple[str, float], Any] = {}


def load_model(path: Path, algo: str) -> Any:
    """Load a model on the CPU, cached by path and modification time."""
    key = (str(path.resolve()), path.stat().st_mtime)
    if key not in _CACHE:
        try:
            _CACHE[key] = algo_class(algo).load(str(path), device="cpu")
        except SB3ModelError:
            raise
        except Exception as e:  # a damaged or foreign zip: SB3 raises many kinds
            raise SB3ModelError(f"cannot load {path} as {algo}: {type(e).__name__}: {e}") from e
    return _CACHE[key]


def make_encoder(card: dict[str, Any], env: Any) -> Any:
    """The observation encoder a card describes, for `env` (a callable ``obs -> vector``)."""
    from lunar_nav_env.wrappers import FlattenLunarNav, MemoryEncoder

    if card["obs"] == "memory":
        return MemoryEncoder.for_env(env, **card.get("encoder", {}))
    if card["obs"] == "flat":
        return _FlatEncoder(FlattenLunarNav(env))
    raise SB3ModelError(f"unknown observation mode {card['obs']!r} on the card (flat, memory)")


class _FlatEncoder:
    """`FlattenLunarNav`'s mapping with the encoder interface (no memory to reset)."""

    def __init__(self, wrapper: Any) -> None:
        self._wrapper = wrapper
        self.space = lambda: wrapper.observation_space

    def reset(self) -> None:
        pass

    def encode(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        return self._wrapper.observation(observation)


class SB3Policy:
    """A trained SB3 model with SB3's ``predict`` on the env's raw Dict observations.

    Args:
        model: the loaded SB3 model.
        card: its card (``obs``, ``encoder``, ``algo``, ...).
        env: an env of the kind it will drive (for the map bounds and footprint radius).
        name: the name it was asked for (shown in tables).
        sha256: the zip's digest (part of `params`, so a store never mixes two models).

    Raises:
        SB3ModelError: the model's observation or action space does not fit this env.
    """

    def __init__(self, model: Any, card: dict[str, Any], env: Any, name: str, sha256: str):
        self.model, self.card, self.name, self.sha256 = model, card, name, sha256
        self._env = env
        self._encoders: dict[int, Any] = {}
        want = make_encoder(card, env).space()
        got = model.observation_space
        if getattr(got, "shape", None) != want.shape:
            raise SB3ModelError(
                f"model {name!r} expects observations of shape {got.shape}, but its card's "
                f"{card['obs']!r} observation of this env has shape {want.shape}"
            )
        if getattr(model.action_space, "shape", None) != getattr(env.action_space, "shape", ()):
            raise SB3ModelError(
                f"model {name!r} acts in {model.action_space}; this env's actions are "
                f"{env.action_space}"
            )
        self.recurrent = card["algo"] == "recurrent_ppo"
        model.policy.set_training_mode(False)
        self.decision_time_s = 0.0
        self.decisions = 0

    def _forward(self, x: np.ndarray, deterministic: bool) -> np.ndarray:
        """``model.predict`` without its per-call bookkeeping (a third faster per step): the
        policy's forward pass under ``no_grad``, then SB3's unscaling (squashed policies:
        SAC) or clipping to the action bounds (PPO); `tests/test_rl.py` checks it gives
        ``model.predict``'s actions."""
        import torch

        policy = self.model.policy
        batch = x if x.ndim == 2 else x[None]
        with torch.no_grad():
            act = policy._predict(torch.as_tensor(batch, device=policy.device), deterministic)
        act = act.cpu().numpy().reshape((-1, *self.model.action_space.shape))
        if policy.squash_output:
            act = policy.unscale_action(act)
        else:
            act = np.clip(act, self.model.action_space.low, self.model.action_space.high)
        return act if x.ndim == 2 else act[0]

    def params(self) -> dict[str, Any]:
        """What identifies this policy in a benchmark store."""
        return {
            "model": self.name,
            "sha256": self.sha256,
            "algo": self.card["algo"],
            "obs": self.card["obs"],
            "encoder": self.card.get("encoder", {}),
        }

    def _encoder(self, index: int) -> Any:
        if index not in self._encoders:
            self._encoders[index] = make_encoder(self.card, self._env)
        return self._encoders[index]

    def encode(self, observation: dict[str, np.ndarray], episode_start: Any = None) -> np.ndarray:
        """The model inputs for one observation or a batch (encoders reset on starts)."""
        batched, items = per_env(observation, episode_start)
        rows = []
        for i, obs, start in items:
            enc = self._encoder(i)
            if start:
                enc.reset()
            rows.append(enc.encode(obs))
        return np.stack(rows) if batched else rows[0]

    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """SB3's contract, on raw LunarNav observations (one or a batch)."""
        t0 = time.perf_counter()
        x = self.encode(observation, episode_start)
        if self.recurrent:
            start = (
                np.ones((1 if x.ndim == 1 else x.shape[0],), bool)
                if episode_start is None
                else np.asarray(episode_start, bool).reshape(-1)
            )
            action, state = self.model.predict(
                x, state=state, episode_start=start, deterministic=deterministic
            )
        else:
            action = self._forward(x, deterministic)
        self.decision_time_s += time.perf_counter() - t0
        self.decisions += 1
        return np.asarray(action, dtype=np.float32), state


def make_sb3_policy(name: str, env: Any) -> SB3Policy:
    """The policy for ``"sb3:NAME_OR_PATH"`` (or the bare name or path)."""
    from agents.policies import SB3_PREFIX

    ref = name[len(SB3_PREFIX) :] if name.startswith(SB3_PREFIX) else name
    path, card = resolve_model(ref)
    sha = hashlib.sha256(path.read_bytes()).hexdigest()[:16]
    model = load_model(path, card["algo"])
    return SB3Policy(model, card, env, ref, sha)


__all__ = [
    "ALGO_CLASSES",
    "MODELS_DIR",
    "SB3ModelError",
    "SB3Policy",
    "algo_class",
    "load_model",
    "make_sb3_policy",
    "resolve_model",
    "shipped_models",
]
