"""`agents.rl.vec_env`: the envs stepped in several processes, the same as in one."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import torch  # noqa: E402
from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.monitor import Monitor  # noqa: E402

from agents.rl.envs import FreshInfo, make_train_env  # noqa: E402
from agents.rl.vec_env import RolloutThreads, SplitVecEnv  # noqa: E402

#: Two scenarios on two fields, so that the blocks hold different envs.
ALSO = [("LunarNav-C-v0", {"obstacle_region": "full"})]


def _drive(venv, steps: int, seed: int = 0):
    """Everything `venv` returns over `steps` steps of the same actions."""
    rng = np.random.default_rng(seed)
    out = [venv.reset()]
    resets = [list(venv.reset_infos)]
    for _ in range(steps):
        action = np.column_stack(
            [rng.uniform(0.5, 1.0, venv.num_envs), rng.uniform(-0.4, 0.4, venv.num_envs)]
        ).astype(np.float32)
        out.append(venv.step(action))
        resets.append(list(venv.reset_infos))
    return out, resets


def _same(a, b) -> bool:
    if isinstance(a, dict):  # bar Monitor's wall clock, the episode's "t"
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a if k != "t")
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and np.array_equal(a, b)
    return a == b


def test_split_envs_return_what_dummy_envs_return_step_for_step():
    # 6 envs in 4 processes: blocks of 2, 1, 1 and 2 envs; episodes end and auto-reset
    one = make_train_env("LunarNav-A-v0", "memory", 6, 7, also=ALSO)
    split = make_train_env("LunarNav-A-v0", "memory", 6, 7, also=ALSO, processes=4)
    try:
        assert isinstance(split, SplitVecEnv) and split.num_envs == 6
        assert [len(b) for b in split._blocks] == [2, 1, 1, 2]
        (a, ra), (b, rb) = _drive(one, 400), _drive(split, 400)
        assert sum(int(step[2].sum()) for step in a[1:]) >= 6  # auto-resets compared too
        assert _same(a, b) and _same(ra, rb)
        assert all(type(i) is type(j) for s, t in zip(a[1:], b[1:], strict=True)
                   for i, j in zip(s[3], t[3], strict=True))  # fmt: skip
    finally:
        split.close()
    assert split.closed and not any(p.is_alive() for p in split._processes)


def test_split_envs_answer_attribute_and_method_calls_by_index():
    split = make_train_env("LunarNav-A-v0", "memory", 4, 0, also=ALSO, processes=2)
    try:
        ids = split.env_method("get_wrapper_attr", "spec")
        assert [s.id for s in ids] == ["LunarNav-A-v0", "LunarNav-C-v0"] * 2
        assert [s.id for s in split.env_method("get_wrapper_attr", "spec", indices=[3, 0])] == [
            "LunarNav-C-v0",
            "LunarNav-A-v0",
        ]
        split.set_attr("probe", 5, indices=[1, 2])
        assert split.get_attr("probe", indices=[2, 1]) == [5, 5]
        assert split.env_is_wrapped(Monitor) == [True] * 4
        assert split.env_is_wrapped(FreshInfo, indices=[3]) == [True]
        with pytest.raises(AttributeError, match="probe") as error:  # a worker's own error
            split.get_attr("probe", indices=[3])
        assert "in a SplitVecEnv worker" in "".join(error.value.__notes__)
        assert split.get_attr("probe", indices=[1]) == [5]  # the worker goes on after it
    finally:
        split.close()


def _failing_env() -> gym.Env:
    raise ValueError("no such map 12345")


def test_a_worker_that_fails_says_why_and_bad_counts_are_refused():
    def ok() -> gym.Env:
        return gym.make("lunar_nav_env:LunarNav-A-v0")  # registers the ids in any process

    with pytest.raises(ValueError, match="no such map 12345"):  # the worker's own error
        SplitVecEnv([ok, _failing_env], processes=2)
    with pytest.raises(ValueError, match="processes must be at least 1, got 0"):
        SplitVecEnv([ok], processes=0)
    # A worker that is gone (killed, say) does not stop the others' close.
    venv = SplitVecEnv([ok, ok, ok], processes=3)
    venv._processes[0].kill()
    venv._processes[0].join()
    venv.close()
    assert venv.closed and not any(p.is_alive() for p in venv._processes)
    with pytest.raises(ValueError, match="processes must be at least 1, got 0"):
        make_train_env("LunarNav-A-v0", "memory", 2, 0, processes=0)


def _ppo_weights(processes: int, threads: int, switch: bool) -> torch.Tensor:
    """PPO's weights after two rollouts and updates of agents/hyperparams/ppo.yml's
    settings (8 envs of 256 steps, batch 512, 5 epochs) on scenario A's memory envs."""
    from agents.rl import hyperparams

    torch.set_num_threads(threads)
    zoo, kwargs = hyperparams.load("ppo", "LunarNav-A-v0")
    venv = make_train_env("LunarNav-A-v0", "memory", int(zoo["n_envs"]), 0, processes=processes)
    try:
        model = PPO(zoo["policy"], venv, device="cpu", seed=0, verbose=0, **kwargs)
        model.learn(2 * kwargs["n_steps"] * venv.num_envs, callback=RolloutThreads(1) if switch
                    else None)  # fmt: skip
        assert torch.get_num_threads() == threads  # the updates' count, restored
        return torch.nn.utils.parameters_to_vector(model.policy.parameters()).detach()
    finally:
        venv.close()
        torch.set_num_threads(1)


@pytest.mark.integration
def test_ppo_learns_the_same_weights_with_split_envs_and_rollout_threads():
    # ppo_memory_A's settings, whose weights depend on the update's thread count: with two
    # env processes and one torch thread during rollouts they stay those of DummyVecEnv
    # with two threads throughout
    reference, one_thread = _ppo_weights(1, 2, False), _ppo_weights(1, 1, False)
    assert not torch.equal(reference, one_thread)  # so the thread count is seen
    assert torch.equal(reference, _ppo_weights(2, 2, True))
    assert torch.equal(one_thread, _ppo_weights(2, 1, False))


def test_rollout_threads_refuses_a_bad_count():
    with pytest.raises(ValueError, match="rollout threads must be at least 1, got 0"):
        RolloutThreads(0)
