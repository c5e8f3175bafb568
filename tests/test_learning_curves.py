"""`scripts/learning_curves.py`: where a fine-tuning run's curve starts on the x axis."""

from __future__ import annotations

import json
from pathlib import Path

from tests.scripts import load_script


def test_a_run_from_a_shipped_model_starts_after_that_models_steps(tmp_path, capsys):
    init_steps = load_script("learning_curves").init_steps
    models = Path(__file__).resolve().parents[1] / "agents" / "models"
    card = json.loads((models / "bc_dagger_rapf.json").read_text())
    assert init_steps({"init_from": str(models / "bc_dagger_rapf.zip")}) == card["timesteps"]
    assert card["timesteps"] > 0
    assert init_steps({"init_from": None}) == 0 and init_steps({}) == 0
    missing = tmp_path / "gone.zip"
    assert init_steps({"init_from": str(missing)}) == 0
    assert "not counted" in capsys.readouterr().err
