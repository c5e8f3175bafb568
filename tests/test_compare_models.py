"""`scripts/compare_models.py`: the largest weight difference of two SB3 zips."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.scripts import load_script

MODELS = Path(__file__).resolve().parents[1] / "agents" / "models"


def test_a_zip_against_itself_is_zero_and_against_another_model_is_not(tmp_path, capsys):
    pytest.importorskip("torch")
    script = load_script("compare_models")
    same = script.weight_differences(MODELS / "bc_dagger_ppo.zip", MODELS / "bc_dagger_ppo.zip")
    assert max(same.values()) == 0.0
    other = script.weight_differences(MODELS / "bc_dagger_ppo.zip", MODELS / "bc_dagger_rapf.zip")
    assert max(other.values()) > 0.0  # fine-tuning moved the cloned weights
    assert script.main([str(MODELS / "ppo_memory_A.zip"), str(tmp_path / "none.zip")]) == 2
    assert "error" in capsys.readouterr().err
