"""The ablation's task list, variant lookup and table (no episodes are run here)."""

from __future__ import annotations

import pytest

from agents.policies.planner_policy import AdapterParams
from agents.tuning.ablation import TUNING_VARIANTS, VARIANTS, AblationStore, table, tasks, variant


def test_tuning_variants_are_looked_up_but_not_in_the_default_ablation():
    assert "size_p_0.05" in TUNING_VARIANTS and "size_p_0.05" not in VARIANTS
    assert variant("size_p_0.05").adapter == {"size_p": 0.05}
    AdapterParams(**variant("size_p_0.31").adapter)  # a valid adapter setting
    with pytest.raises(KeyError):
        variant("size_p_0.5")


def test_tasks_put_offline_first_and_apply_planner_specific_variants_only_to_them():
    got = tasks(["size_p_0.05", "rvf_no_sense_memory"], ["apf", "rvf"], ["A"], range(2))
    assert got[:4] == [("offline", p, "A", s) for p in ("apf", "rvf") for s in (0, 1)]
    assert ("size_p_0.05", "apf", "A", 1) in got
    assert ("rvf_no_sense_memory", "apf", "A", 0) not in got
    assert ("rvf_no_sense_memory", "rvf", "A", 0) in got
    assert len(got) == 4 + 4 + 2


def _outcome(seed, success, reason=None, undetected=False, length=40.0):
    return {
        "scenario": "A",
        "seed": seed,
        "success": success,
        "reason": reason,
        "undetected_contact": undetected,
        "path_length_m": length,
    }


def test_table_counts_reachability_length_and_undetected_collisions(tmp_path):
    store = AblationStore(tmp_path / "ablation.sqlite")
    store.put("size_p_0.16", "rapf", "camera", _outcome(0, True, length=38.0), 0.1)
    store.put("size_p_0.16", "rapf", "camera", _outcome(1, False, "collision", True), 0.1)
    store.put("size_p_0.16", "rapf", "camera", _outcome(2, False, "collision"), 0.1)
    store.put("size_p_0.16", "rapf", "camera", _outcome(3, True, length=42.0), 0.1)
    store.put("final", "rapf", "virtual", _outcome(0, False, "collision"), 0.1)
    text = table(store, "camera")
    row = next(line for line in text.splitlines() if "p = 0.16" in line)
    assert "| 50.0 (n=4) | 40.00 | 2 (1 u.) |" in row
    assert "the harness as shipped" not in text  # the virtual row is another sensor's
