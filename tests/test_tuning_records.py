"""Equal tuning: every planner's study has the same budget and objective (`agents.tuning`)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from agents.tuning.study import (
    OBJECTIVE,
    SPACES,
    TUNED_PLANNERS,
    Budget,
    EpisodeStore,
    check_records,
    default_params,
    run_study,
    split_params,
    study_record,
)

RECORDS = Path(__file__).resolve().parents[1] / "docs" / "tuning"


def fake_record(planner: str, **budget_changes) -> dict:
    budget = {**Budget().to_dict(), **budget_changes}
    return {
        "planner": planner,
        "budget": budget,
        "objective": OBJECTIVE,
        "n_trials_complete": budget["n_trials"],
    }


def test_check_records_demands_one_budget_for_every_planner():
    records = [fake_record(p) for p in TUNED_PLANNERS]
    check_records(records)
    with pytest.raises(ValueError, match="budgets differ"):
        check_records(records[:-1] + [fake_record(TUNED_PLANNERS[-1], maps=10)])
    with pytest.raises(ValueError, match="no tuning record"):
        check_records(records[:-1])
    short = dict(records[0], n_trials_complete=3)
    with pytest.raises(ValueError, match="3 trials complete"):
        check_records([short, *records[1:]])
    with pytest.raises(ValueError, match="tuning seed"):
        Budget(first_seed=0)


def test_the_committed_records_share_one_budget():
    files = sorted(RECORDS.glob("*.json"))
    if not files:
        pytest.skip("docs/tuning has no records yet (scripts/tune_loop.py writes them)")
    records = [json.loads(f.read_text()) for f in files]
    check_records(records)
    for r in records:
        assert r["space"] == json.loads(json.dumps(SPACES[r["planner"]]))  # tuples as lists
        # The chosen values are the shipped defaults (floats rounded to 4 significant
        # digits in the code, so that they read as chosen values, not as noise).
        shipped = default_params(r["planner"])
        for name, value in r["best"]["params"].items():
            if isinstance(value, float):
                assert shipped[name] == pytest.approx(value, rel=5e-4), (r["planner"], name)
            else:
                assert shipped[name] == value, (r["planner"], name)


@pytest.mark.parametrize("planner", TUNED_PLANNERS)
def test_defaults_lie_in_each_search_space(planner):
    params = default_params(planner)
    for name, spec in SPACES[planner].items():
        value = params[name]
        if spec[0] == "cat":
            assert value in spec[1], (planner, name, value)
        else:
            assert spec[1] <= value <= spec[2], (planner, name, value)
    pl, ad = split_params(params)
    assert all(not k.startswith("adapter.") for k in pl) and "lookahead_m" in ad


@pytest.mark.integration
def test_a_killed_study_resumes_and_reuses_its_episodes(tmp_path):
    import optuna

    budget = Budget(n_trials=2, scenarios=("A",), maps=1, first_seed=2_000_500)
    run_study("rapf", Budget(**{**budget.to_dict(), "scenarios": ("A",)}), tmp_path, log=str)
    study = optuna.load_study(study_name="rapf", storage=f"sqlite:///{tmp_path / 'rapf.sqlite'}")
    record = study_record(study, "rapf")
    assert record["n_trials_complete"] == 2 and record["defaults_trial"]["number"] == 0
    assert record["defaults_trial"]["params"] == default_params("rapf")
    # A trial left running (a kill) is failed and its parameters run again.
    running = study.ask()
    running.suggest_float("step_m", 0.08, 0.2)
    bigger = Budget(**{**budget.to_dict(), "n_trials": 3})
    with pytest.raises(ValueError, match="budget"):
        run_study("rapf", bigger, tmp_path, log=str)
    store = EpisodeStore(tmp_path / "episodes.sqlite")
    n_before = store.conn.execute("SELECT COUNT(*) FROM episodes").fetchone()[0]
    run_study("rapf", budget, tmp_path, log=str)  # complete already: nothing to run
    states = [t.state.name for t in study.get_trials(deepcopy=False)]
    assert states.count("COMPLETE") == 2 and states.count("FAIL") == 1
    assert store.conn.execute("SELECT COUNT(*) FROM episodes").fetchone()[0] == n_before


def test_the_shipped_camera_size_margin_is_the_contact_risk_choice():
    """docs/tuning/margins/contact-risk.json: the shipped `P_SIZE` is the largest candidate whose
    estimated rover-disc touches with seen obstacles stay at most 1 per 10 500 episodes
    (the rule in `agents.policies.margins`), on tuning seeds, with the same budget for
    every candidate; a larger margin bought reachability's loss for it."""
    import json

    from agents.policies.margins import P_SIZE
    from agents.policies.planner_policy import AdapterParams

    record = json.loads((RECORDS / "margins" / "contact-risk.json").read_text())
    assert len(record) >= 4
    budgets = {(r["maps"], r["first_seed"], r["scenarios"], r["policies"]) for r in record.values()}
    assert len(budgets) == 1 and next(iter(budgets))[1] >= 1_000_000  # tuning seeds, one budget
    assert all(r["episodes"] == 840 for r in record.values())
    safe = [r["size_p"] for r in record.values() if r["disc_touches_per_10500"] <= 1.0]
    assert P_SIZE == max(safe) == AdapterParams().size_p
    bigger = [r for r in record.values() if r["size_p"] > P_SIZE]
    assert bigger and all(r["disc_touches_per_10500"] > 1.0 for r in bigger)
    assert all(r["reachability"] > record[f"{P_SIZE:g}"]["reachability"] for r in bigger)
