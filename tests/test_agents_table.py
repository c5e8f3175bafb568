"""`scripts/agents_table.py`: the README's planners-and-agents table from benchmark stores."""

from __future__ import annotations

import pytest

from agents.bench.config import make_config
from agents.bench.runner import run_benchmark
from tests.scripts import load_script


@pytest.mark.integration
def test_rows_per_policy_and_a_paired_mcnemar_against_rapf(tmp_path, capsys):
    first, second = tmp_path / "first", tmp_path / "second"
    run_benchmark(make_config(scenarios=["A"], policies=["rapf"], maps=3, first_seed=2_000_400),
                  first, jobs=1, progress=False)  # fmt: skip
    # The same field in a second store (the shielded agents were run that way), with RAPF
    # again: its episodes count once.
    run_benchmark(
        make_config(scenarios=["A"], policies=["reactive", "safe:reactive", "rapf"], maps=3,
                    first_seed=2_000_400),
        second, jobs=1, progress=False,
    )  # fmt: skip
    assert load_script("agents_table").main([str(first), str(second)]) == 0
    out = capsys.readouterr().out
    table, pairs = out.split("\n\n")
    rows = [r for r in table.splitlines() if r.startswith("| ") and "policy" not in r]
    assert [r.split(" | ")[0] for r in rows] == ["| RAPF", "| Reactive", "| `safe:reactive`"]
    assert rows[0].split(" | ")[1].startswith("100.0 / ")  # RAPF reaches these 3 maps
    lines = pairs.strip().splitlines()
    assert lines[0].startswith("| policy vs RAPF | paper A: b / c, p")
    reactive = next(r for r in lines if r.startswith("| Reactive"))
    b, rest = reactive.split(" | ")[1].split(" / ")
    c, p = rest.rstrip(" |").split(", ")
    assert int(c) == 0 and int(b) <= 3 and 0.0 < float(p) <= 1.0  # RAPF reached all 3


def test_rows_ordered_planners_agents_shielded():
    order = load_script("agents_table").row_order(
        ["safe:sb3:m", "sb3:m", "rapf", "sb3:n", "a_star", "rapf"]
    )
    assert order == ["rapf", "a_star", "sb3:m", "sb3:n", "safe:sb3:m"]


def test_a_retrained_model_in_an_earlier_store_supersedes_and_says_so():
    superseded = load_script("agents_table").superseded
    new, old = {"sha256": "new"}, {"sha256": "old"}
    params = [
        ("runs/new", "paper", {"sb3:m": new}),
        ("runs/old", "paper", {"sb3:m": old, "rapf": {"step_m": 0.1}}),
        ("runs/old-full", "full", {"sb3:m": old}),  # another field: no conflict
        ("runs/again", "paper", {"sb3:m": new}),  # the same model: no note
    ]
    notes = superseded(params)
    assert len(notes) == 1
    assert (
        "sb3:m" in notes[0]
        and "runs/old" in notes[0]
        and notes[0].endswith("the episodes of runs/new are used")
    )
