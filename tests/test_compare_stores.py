"""`scripts/compare_stores.py`: the same episodes in two stores, timing aside."""

from __future__ import annotations

import pytest

from agents.bench.config import make_config
from agents.bench.runner import run_benchmark
from tests.scripts import load_script


@pytest.mark.integration
def test_two_runs_of_one_config_are_the_same_and_other_maps_are_not(tmp_path):
    mod = load_script("compare_stores")
    dirs = [tmp_path / n for n in ("one", "two", "other")]
    for d, jobs, first in zip(dirs, (1, 2, 2), (2_000_500, 2_000_500, 2_000_501), strict=True):
        config = make_config(scenarios=["A"], policies=["rapf", "apf"], maps=2, first_seed=first)
        run_benchmark(config, d, jobs=jobs, progress=False)
    assert mod.compare(dirs[0], dirs[1]) == []
    assert mod.main([str(dirs[0]), str(dirs[1])]) == 0
    diffs = mod.compare(dirs[0], dirs[2])
    assert any("in one store only" in d for d in diffs)
    assert mod.main([str(dirs[0]), str(dirs[2])]) == 1
    # The map both hold (seed 2 000 501) is the same in both.
    assert mod.compare(dirs[0], dirs[2], common=True) == []
