"""Training and validation envs for SB3: seeds from their own range, the chosen wrapper.

`make_train_env` builds SB3's ``DummyVecEnv`` of ``Monitor``-ed envs with `TrainingSeeds`
and the observation wrapper, one or several configurations (not SB3's ``make_vec_env``,
which takes one env id), or the same envs as an `agents.rl.vec_env.SplitVecEnv` stepped
in several processes (SB3's ``SubprocVecEnv``, one process per env, was slower than
``DummyVecEnv`` here: its messages cost more than these envs' steps). `make_eval_env`
cycles through fixed validation seeds and records each episode's outcome for SPL.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from agents.rl.seeds import TRAIN

#: Observation modes (`lunar_nav_env.wrappers.WRAPPERS`).
OBS_MODES = ("flat", "memory")


class TrainingSeeds(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Every reset draws its map seed from `seed_range` with this wrapper's own generator.

    SB3 seeds a VecEnv once and then resets without a seed; with this wrapper each of those
    resets gets a fresh seed of the training range (reproducible from ``seed``), so the maps
    a run trains on are known and never evaluation or validation maps.
    """

    def __init__(self, env: gym.Env, seed: int = 0, seed_range: Sequence[int] = TRAIN) -> None:
        gym.utils.RecordConstructorArgs.__init__(self, seed=seed)
        gym.Wrapper.__init__(self, env)
        self.seed_range = seed_range
        self._rng = np.random.default_rng(seed)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is not None:  # SB3's VecEnv.seed(): restart this env's seed sequence
            self._rng = np.random.default_rng(seed)
        drawn = int(self.seed_range[int(self._rng.integers(len(self.seed_range)))])
        return self.env.reset(seed=drawn, options=options)


class FixedSeeds(gym.Wrapper):
    """Resets cycle through `seeds`; each finished episode's outcome is appended to
    `outcomes` as ``(seed, success, walked_m)`` (read for SPL by `agents.rl.validation`)."""

    def __init__(self, env: gym.Env, seeds: Sequence[int]) -> None:
        super().__init__(env)
        if not seeds:
            raise ValueError("FixedSeeds needs at least one seed")
        self.seeds = list(seeds)
        self._next = 0
        self._seed: int | None = None
        self.outcomes: list[tuple[int, bool, float]] = []

    def rewind(self) -> None:
        """Start again from the first seed and forget the outcomes."""
        self._next = 0
        self.outcomes = []

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._seed = self.seeds[self._next % len(self.seeds)]
        self._next += 1
        return self.env.reset(seed=self._seed, options=options)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if terminated or truncated:
            self.outcomes.append(
                (int(self._seed), bool(info.get("is_success")), float(info["distance_m"]))
            )
        return obs, reward, terminated, truncated, info


class _ShallowInfo(dict):
    """An info dict that ``copy.deepcopy`` copies one level deep (see `FreshInfo`)."""

    def __deepcopy__(self, memo: dict) -> _ShallowInfo:
        return _ShallowInfo(self)


class FreshInfo(gym.Wrapper):
    """Marks each step's info dict as safe to copy shallowly.

    SB3's ``DummyVecEnv.step_wait`` returns ``deepcopy`` of the envs' info dicts, so that an
    env that reuses an object it returned cannot change an info the caller holds. A LunarNav
    info is built afresh at every step (new arrays, lists and dicts; `Monitor` adds a new
    ``episode`` dict), so that copy protects nothing here. It walks some 40 objects per env
    and step: 18 us of the 270 us an env step of ``bc_dagger_ppo``'s fine-tuning takes
    (``timeit`` on its 12 envs driven by ``bc_dagger_rapf``), about 3 % of the training time,
    too little for ``scripts/bench_ppo_throughput.py`` to resolve on this machine (the
    ``deepcopy`` rows it had in the release that added this wrapper). Rather than replace SB3's vector env, this wrapper, outermost on each
    env, returns the info as a dict whose ``__deepcopy__`` copies the top level only. Values
    are untouched, so training gives the same weights with it or without it (tested); a test
    checks that two steps' infos share no mutable object, the condition this relies on.
    """

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, reward, terminated, truncated, _ShallowInfo(info)


def check_obs_mode(obs: str) -> str:
    if obs not in OBS_MODES:
        raise ValueError(f"unknown observation mode {obs!r}; choose from {', '.join(OBS_MODES)}")
    return obs


def check_env_id(env_id: str) -> str:
    from lunar_nav_env import ENV_IDS

    if env_id not in ENV_IDS:
        raise ValueError(f"unknown env id {env_id!r}; choose from {', '.join(ENV_IDS)}")
    return env_id


def wrap_obs(env: gym.Env, obs: str, encoder: dict[str, Any] | None = None) -> gym.Env:
    """`env` with the observation wrapper of mode `obs`."""
    from lunar_nav_env.wrappers import WRAPPERS

    cls = WRAPPERS[check_obs_mode(obs)]
    return cls(env, **(encoder or {})) if obs == "memory" else cls(env)


def make_train_env(
    env_id: str,
    obs: str,
    n_envs: int,
    seed: int,
    env_kwargs: dict[str, Any] | None = None,
    encoder: dict[str, Any] | None = None,
    also: Sequence[tuple[str, dict[str, Any]]] = (),
    fresh_info: bool = True,
    processes: int = 1,
) -> Any:
    """A ``DummyVecEnv`` of `n_envs` monitored training envs (maps from `seeds.TRAIN`),
    or with `processes` > 1 an `agents.rl.vec_env.SplitVecEnv` of the same envs, stepped
    in that many processes at once (the same weights, bit for bit).

    Env i runs configuration ``i % k`` of the k configurations ``(env_id, env_kwargs)``
    followed by `also` (other env ids or obstacle regions), so a run can train on several
    scenarios at once; `n_envs` is rounded up to a multiple of k. SB3's ``Monitor`` wraps
    each env, and `FreshInfo` (unless `fresh_info` is false: the tests' comparison of
    the two) wraps that.
    """
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    configs = [(env_id, dict(env_kwargs or {})), *((e, dict(k)) for e, k in also)]
    for e, _ in configs:
        check_env_id(e)
    check_obs_mode(obs)
    k = len(configs)
    n = -(-max(n_envs, 1) // k) * k

    def maker(i: int):
        eid, kw = configs[i % k]

        def make() -> gym.Env:
            import lunar_nav_env  # noqa: F401  (registers the ids in a SplitVecEnv worker)

            env = gym.make(eid, **kw)
            monitored = Monitor(wrap_obs(TrainingSeeds(env, seed + i), obs, encoder))
            return FreshInfo(monitored) if fresh_info else monitored

        return make

    if processes == 1:
        vec = DummyVecEnv([maker(i) for i in range(n)])
    else:  # SplitVecEnv refuses a count below 1
        from agents.rl.vec_env import SplitVecEnv

        vec = SplitVecEnv([maker(i) for i in range(n)], processes)
    vec.seed(seed)  # env i: its TrainingSeeds generator restarts from seed + i
    return vec


def make_eval_env(
    env_id: str,
    obs: str,
    seeds: Sequence[int],
    env_kwargs: dict[str, Any] | None = None,
    encoder: dict[str, Any] | None = None,
) -> Any:
    """A one-env ``DummyVecEnv`` on the fixed `seeds` (a `FixedSeeds` inside the wrapper)."""
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    check_env_id(env_id)

    def make() -> gym.Env:
        env = gym.make(env_id, **dict(env_kwargs or {}))
        return FreshInfo(Monitor(wrap_obs(FixedSeeds(env, seeds), obs, encoder)))

    return DummyVecEnv([make])


def fixed_seeds_of(vec_env: Any) -> FixedSeeds:
    """The `FixedSeeds` wrapper inside a one-env VecEnv made by `make_eval_env`."""
    env = vec_env.envs[0]
    while not isinstance(env, FixedSeeds):
        env = env.env
    return env
