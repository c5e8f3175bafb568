"""The Optuna study of PPO (`agents.rl.tune`) and its record in docs/rl/tuning-ppo.json."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from agents.rl.seeds import EVALUATION, VALIDATION
from agents.rl.tune import PPO_SPACE, AgentBudget, default_params, overrides_of, params_key

RECORD = Path(__file__).resolve().parents[1] / "docs" / "rl" / "tuning-ppo.json"


def _in_space(name: str, value) -> bool:
    spec = PPO_SPACE[name]
    if spec[0] == "cat":
        return value in spec[1]
    return spec[1] <= value <= spec[2]


def test_the_yaml_values_lie_in_the_search_space():
    pytest.importorskip("yaml")
    pytest.importorskip("torch")
    d = default_params()
    assert set(d) == set(PPO_SPACE)
    assert all(_in_space(k, v) for k, v in d.items()), d
    over = overrides_of(d)
    assert over["policy_kwargs"]["log_std_init"] == d["log_std_init"] == -0.5
    assert over["policy_kwargs"]["net_arch"] == {"pi": [256, 256], "vf": [256, 256]}


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        ({"n_trials": 0}, "n_trials"),
        ({"timesteps": 0}, "timesteps"),
        ({"eval_maps": 0}, "eval_maps"),
        ({"region": "moon"}, "moon"),
        ({"torch_threads": 0}, "torch_threads"),
    ],
)
def test_bad_budgets_are_refused(kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        AgentBudget(**kwargs)


def test_a_trial_folder_is_named_by_its_parameters_and_budget():
    d = {"learning_rate": 3e-4}
    assert params_key(d, AgentBudget()) == params_key(dict(d), AgentBudget())
    assert params_key(d, AgentBudget()) != params_key({"learning_rate": 1e-4}, AgentBudget())
    assert params_key(d, AgentBudget()) != params_key(d, AgentBudget(timesteps=1000))


@pytest.mark.integration
def test_a_killed_study_runs_its_running_trial_again_and_completes(tmp_path):
    pytest.importorskip("optuna")
    pytest.importorskip("stable_baselines3")
    from optuna.trial import TrialState

    from agents.rl.tune import open_study, run_agent_study, study_record, suggest

    budget = AgentBudget(n_trials=2, timesteps=512, eval_maps=1, eval_freq=512)
    study = open_study(budget, tmp_path)
    killed = study.ask()  # trial 0 (the YAML's values), left running as by a kill
    killed_params = suggest(killed)
    study = run_agent_study(budget, tmp_path, log=lambda s: None)
    trials = study.get_trials(deepcopy=False)
    assert [t.state for t in trials][:1] == [TrialState.FAIL]
    complete = [t for t in trials if t.state == TrialState.COMPLETE]
    assert len(complete) == 2 and complete[0].params == killed_params
    record = study_record(study)
    assert record["n_trials_complete"] == 2 and record["defaults_trial"]["number"] == 1
    assert 0.0 <= record["best"]["spl"] <= 1.0 and record["best"]["curve"]
    assert (tmp_path / "trials" / params_key(killed_params, budget) / "model.zip").exists()


def test_the_study_record_used_validation_maps_and_is_complete():
    pytest.importorskip("torch")  # default_params evaluates ppo.yml's policy_kwargs
    if not RECORD.exists():
        pytest.fail(f"{RECORD} is missing: run scripts/tune_agents.py")
    r = json.loads(RECORD.read_text())
    b = r["budget"]
    seeds = range(VALIDATION[0], VALIDATION[0] + b["eval_maps"])
    assert all(s in VALIDATION and s not in EVALUATION for s in seeds)
    assert r["n_trials_complete"] >= b["n_trials"] == len({t["number"] for t in r["trials"]})
    assert r["defaults_trial"]["params"] == default_params(b["env_id"])
    for t in r["trials"]:
        assert all(_in_space(k, v) for k, v in t["params"].items()), t
        assert t["curve"][-1][0] >= b["timesteps"] and t["curve"][-1][2] == t["spl"]
    assert r["best"]["spl"] == max(t["spl"] for t in r["trials"])


def test_ppo_tuned_yml_is_the_records_best_and_parses():
    pytest.importorskip("torch")
    from agents.rl.hyperparams import HYPERPARAMS_DIR, load
    from agents.rl.tune import tuned_yaml

    r = json.loads(RECORD.read_text())
    path = HYPERPARAMS_DIR / "ppo_tuned.yml"
    assert path.read_text() == tuned_yaml(r)  # remade by scripts/tune_agents.py --record-only
    zoo, kwargs = load("ppo", "LunarNav-C-v0", path)
    best = dict(r["best"]["params"])
    assert kwargs["policy_kwargs"]["log_std_init"] == best.pop("log_std_init")
    assert {k: kwargs[k] for k in best} == best
    assert zoo["env_wrapper"] == ["lunar_nav_env.wrappers.MemoryLunarNav"]
