"""`SplitVecEnv`: a VecEnv that steps blocks of envs in several processes at once, and
`RolloutThreads`, the torch thread count that goes with it."""

from __future__ import annotations

import multiprocessing as mp
import pickle
import time
import traceback
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv
from stable_baselines3.common.vec_env.base_vec_env import CloudpickleWrapper


def _per_env(result: Any, envs: list[int]) -> list[Any]:
    """A block's answer as one value per env (``set_attr`` answers None)."""
    return [None] * len(envs) if result is None else list(result)


#: How long a `SplitVecEnv` process polls its pipe before it blocks on it, in seconds.
#: A blocked process sleeps, and a sleeping CPU of this VM wakes slowly: with blocking
#: reads a worker's answer arrived about 0.6 ms after its work had ended, with polling
#: 0.39 ms (medians over 800 steps of 12 envs, whose whole step takes some 2 ms; the rest
#: is pickling). A rollout's next message comes within a millisecond, while during PPO's
#: gradient updates the worker soon blocks and leaves its CPU to torch.
SPIN_S = 0.002


def _recv(remote: Any, spin_s: float = SPIN_S) -> Any:
    """The next message on `remote`, polled for up to `spin_s` before blocking."""
    end = time.perf_counter() + spin_s
    while not remote.poll() and time.perf_counter() < end:
        pass
    return remote.recv()


def _error(e: Exception) -> tuple[bool, Any]:
    """A worker's failed answer: the exception (or its text, if it does not pickle) and
    the worker's traceback."""
    text = traceback.format_exc()
    try:
        pickle.dumps(e)
    except Exception:
        e = RuntimeError(f"{type(e).__name__}: {e}")
    return False, (e, text)


def _serve(vec: DummyVecEnv, cmd: str, data: Any) -> Any:
    """One command of the main process on the worker's block `vec`."""
    if cmd == "step":
        vec.step_async(data)
        obs, rews, dones, infos = vec.step_wait()
        # only the reset infos that this step changed (the auto-reset envs'): pickling all
        # of them doubled the cost of the answer
        resets = {int(i): vec.reset_infos[i] for i in np.flatnonzero(dones)}
        return obs, rews, dones, infos, resets
    if cmd == "reset":
        vec._seeds, vec._options = data
        return vec.reset(), vec.reset_infos
    name, args, kwargs = data  # "call": a VecEnv method, with the block's own indices
    return getattr(vec, name)(*args, **kwargs)


def _split_worker(remote: Any, parent_remote: Any, fns_wrapper: Any) -> None:
    """A `SplitVecEnv` worker: a ``DummyVecEnv`` of its envs, driven over `remote`. Each
    answer is ``(True, value)`` or ``(False, (exception, traceback))``; the worker goes on
    after a failed command. If its envs cannot be made it says why, and waits for the close
    before it exits: a worker that closed its end with the close unread would reset the
    connection, and the main process's read would fail with ``ConnectionResetError``
    instead of the worker's own error (seen once in CI under load)."""
    parent_remote.close()
    try:
        try:
            vec = DummyVecEnv(fns_wrapper.var)
        except Exception as e:
            remote.send(_error(e))
            while _recv(remote)[0] != "close":
                remote.send((False, (RuntimeError("this worker's envs could not be made"), "")))
            remote.send((True, None))
            return
        remote.send((True, None))
        while True:
            cmd, data = _recv(remote)
            if cmd == "close":
                vec.close()
                remote.send((True, None))
                return
            try:
                answer = (True, _serve(vec, cmd, data))
            except Exception as e:  # the env's own error, raised again by the main process
                answer = _error(e)
            remote.send(answer)
    except (EOFError, KeyboardInterrupt, BrokenPipeError):
        pass
    finally:
        remote.close()


def _answers(remotes: Sequence[Any], gone_ok: bool = False) -> list[Any]:
    """The answers of the workers at `remotes`, each read before any error is raised (so
    that no answer is left in a pipe); a worker's error is raised with its traceback.
    With `gone_ok` (closing), a worker that has exited already is skipped."""
    raw = []
    for remote in remotes:
        try:
            raw.append(_recv(remote))
        except (EOFError, ConnectionResetError):
            if gone_ok:
                continue
            raise RuntimeError(
                "a SplitVecEnv worker exited without answering (its traceback is above); "
                'a script that makes one needs the `if __name__ == "__main__":` guard, '
                "as for SB3's SubprocVecEnv"
            ) from None
    for ok, value in raw:
        if not ok:
            error, text = value
            error.add_note(f"in a SplitVecEnv worker:\n{text}")
            raise error
    return [value for _, value in raw]


class SplitVecEnv(VecEnv):
    """A VecEnv whose envs are stepped in `processes` processes at once, a contiguous block
    of envs in each, this process stepping the first block while the others step theirs.

    The same envs in the same order as a ``DummyVecEnv`` of `env_fns`, with the same
    seeds, auto-resets, terminal observations and infos (each block is a ``DummyVecEnv``),
    so a model trains to the same weights, bit for bit, with either (tested). Why not
    SB3's ``SubprocVecEnv``: it runs one env per process, and with 12 envs on 2 cores its
    per-step messages and context switches cost more than the envs (it trained at about
    half ``DummyVecEnv``'s rate here); one block per core keeps one message per process
    and step. Workers start with ``forkserver`` (as ``SubprocVecEnv``: no forked torch
    threads) and get the env functions through ``cloudpickle``.
    """

    def __init__(self, env_fns: Sequence[Any], processes: int = 2, start_method: str | None = None):
        if processes < 1:
            raise ValueError(f"processes must be at least 1, got {processes}")
        n = len(env_fns)
        if n < 1:
            raise ValueError("SplitVecEnv needs at least one env")
        processes = min(processes, n)
        bounds = np.linspace(0, n, processes + 1).round().astype(int)
        self._blocks = [range(a, b) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
        self._local = DummyVecEnv([env_fns[i] for i in self._blocks[0]])
        if start_method is None:
            methods = mp.get_all_start_methods()
            start_method = "forkserver" if "forkserver" in methods else "spawn"
        ctx = mp.get_context(start_method)
        self._remotes, self._processes = [], []
        for block in self._blocks[1:]:
            remote, work = ctx.Pipe()
            fns = CloudpickleWrapper([env_fns[i] for i in block])
            p = ctx.Process(target=_split_worker, args=(work, remote, fns), daemon=True)
            p.start()
            work.close()
            self._remotes.append(remote)
            self._processes.append(p)
        self.closed = False
        try:
            _answers(self._remotes)  # each block's envs are made
        except BaseException:
            self._stop()
            raise
        self._actions = None
        local = self._local
        VecEnv.__init__(self, n, local.observation_space, local.action_space)

    def _concat_obs(self, parts: list[Any]) -> Any:
        if isinstance(parts[0], dict):
            return type(parts[0])((k, np.concatenate([p[k] for p in parts])) for k in parts[0])
        return np.concatenate(parts)

    def reset(self) -> Any:
        for remote, block in zip(self._remotes, self._blocks[1:], strict=True):
            remote.send(("reset", ([self._seeds[i] for i in block],
                                   [self._options[i] for i in block])))  # fmt: skip
        first = self._blocks[0]
        self._local._seeds = [self._seeds[i] for i in first]
        self._local._options = [self._options[i] for i in first]
        parts = [self._local_then(self._local.reset)]
        self.reset_infos = list(self._local.reset_infos)
        for obs, infos in _answers(self._remotes):
            parts.append(obs)
            self.reset_infos.extend(infos)
        self._reset_seeds()
        self._reset_options()
        return self._concat_obs(parts)

    def step_async(self, actions: np.ndarray) -> None:
        for remote, block in zip(self._remotes, self._blocks[1:], strict=True):
            remote.send(("step", actions[block.start : block.stop]))
        self._actions = actions[: self._blocks[0].stop]

    def _local_then(self, call: Any) -> Any:
        """`call()` on this process's block while the workers work; if it fails, their
        answers are read (and dropped) before its error is raised."""
        try:
            return call()
        except BaseException:
            try:
                _answers(self._remotes)
            except Exception:
                pass
            raise

    def step_wait(self) -> Any:
        self._local.step_async(self._actions)
        obs, rews, dones, infos = self._local_then(self._local.step_wait)
        self.reset_infos[: len(self._local.reset_infos)] = self._local.reset_infos
        results = [(obs, rews, dones, infos)]
        answers = _answers(self._remotes)
        for (*result, resets), block in zip(answers, self._blocks[1:], strict=True):
            results.append(result)
            for i, info in resets.items():
                self.reset_infos[block.start + i] = info
        obs, rews, dones, infos = zip(*results, strict=True)
        return (self._concat_obs(list(obs)), np.concatenate(rews), np.concatenate(dones),
                [i for r in infos for i in r])  # fmt: skip

    def _call(self, name: str, indices: Any, *args: Any, **kwargs: Any) -> list[Any]:
        """VecEnv method `name` on the envs at `indices`, block by block, in index order."""
        wanted = list(self._get_indices(indices))
        out: dict[int, Any] = {}
        pending = []
        for b, block in enumerate(self._blocks):
            mine = [i for i in wanted if i in block]
            if not mine:
                continue
            call = (name, args, {**kwargs, "indices": [i - block.start for i in mine]})
            if b == 0:
                local = getattr(self._local, name)(*call[1], **call[2])
                out.update(zip(mine, _per_env(local, mine), strict=True))
            else:
                self._remotes[b - 1].send(("call", call))
                pending.append((mine, self._remotes[b - 1]))
        answers = _answers([remote for _, remote in pending])
        for (mine, _), answer in zip(pending, answers, strict=True):
            out.update(zip(mine, _per_env(answer, mine), strict=True))
        return [out[i] for i in wanted]

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return self._call("get_attr", indices, attr_name)

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        self._call("set_attr", indices, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices: Any = None, **method_kwargs):
        return self._call("env_method", indices, method_name, *method_args, **method_kwargs)

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return self._call("env_is_wrapped", indices, wrapper_class)

    def close(self) -> None:
        if not self.closed:
            self._stop()

    def _stop(self) -> None:
        """Close every block's envs and end the workers (those still answering)."""
        self.closed = True
        live = []
        for remote in self._remotes:
            try:
                remote.send(("close", None))
                live.append(remote)
            except (BrokenPipeError, OSError):
                pass
        try:
            _answers(live, gone_ok=True)
        finally:
            for p in self._processes:
                p.join(timeout=10)
                if p.is_alive():
                    p.terminate()
            for remote in self._remotes:
                remote.close()
            self._local.close()


class RolloutThreads(BaseCallback):
    """Torch runs `rollout` threads while PPO (or SAC) collects, and the count it had
    before during the gradient updates.

    With a `SplitVecEnv`, the second process steps its envs while this one steps its own:
    a second torch thread, which spins between operations, would take that process's CPU
    (two torch threads with two env processes trained at half the rate). The gradient
    updates, where the env processes wait, keep their threads. The forward passes of a
    rollout give the same numbers with one thread or two (tested: the same weights).
    """

    def __init__(self, rollout: int = 1) -> None:
        super().__init__()
        if rollout < 1:
            raise ValueError(f"rollout threads must be at least 1, got {rollout}")
        self.rollout = rollout
        self._update: int | None = None

    def _on_rollout_start(self) -> None:
        self._update = torch.get_num_threads()
        torch.set_num_threads(self.rollout)

    def _on_rollout_end(self) -> None:
        if self._update is not None:
            torch.set_num_threads(self._update)

    def _on_step(self) -> bool:
        return True
