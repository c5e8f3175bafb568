"""`scripts/bench_ppo_throughput.py --split`: the parts of an env step of the fine-tuning."""

from __future__ import annotations

import pytest

from lunar_nav_env.env import LunarNavEnv
from lunar_nav_env.wrappers import MemoryEncoder
from tests.scripts import load_script


@pytest.mark.integration
def test_the_split_times_each_part_within_the_whole_and_puts_the_methods_back():
    pytest.importorskip("stable_baselines3")
    script = load_script("bench_ppo_throughput")
    step, encode = LunarNavEnv.step, MemoryEncoder.encode
    parts = script.env_split(240)
    assert LunarNavEnv.step is step and MemoryEncoder.encode is encode  # clocks removed
    assert set(parts) == {"venv.step", "env step", "encoding", "memory update", "rays",
                          "info deepcopy"}  # fmt: skip
    assert all(v > 0 for v in parts.values())
    # The clocked parts are inside venv.step, the memory update and the rays inside encoding.
    assert parts["env step"] + parts["encoding"] < parts["venv.step"]
    assert parts["memory update"] + parts["rays"] < parts["encoding"]
