"""The planner adapter: memory, replanning, safeguards, and planners in the loop."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import lunar_nav_env  # noqa: F401
from agents.policies.planner_policy import ADAPTER_DEFAULTS, AdapterParams, PlannerPolicy
from lunar_nav_env.env import LunarNavEnv
from planners import PLANNERS, make_planner


def run_episode(env, policy, seed, options=None, max_steps=5000):
    obs, info = env.reset(seed=seed, options=options)
    start = True
    for _ in range(max_steps):
        action, _ = policy.predict(obs, None, start)
        start = False
        if policy.gave_up:
            return policy.error_flag, info
        obs, _, term, trunc, info = env.step(action)
        if term or trunc:
            return (info["status"] if term else "timeout"), info
    return "timeout", info


def test_make_planner_registry_and_unknown_name():
    assert set(PLANNERS) == {
        "apf",
        "rvf",
        "crbapf_star",
        "rapf",
        "a_star",
        "d_star_lite",
        "field_d_star",
        "visibility",
    }
    assert make_planner("rapf").name == "RAPF"
    with pytest.raises(ValueError, match="teleport"):
        make_planner("teleport")
    with pytest.raises(ValueError, match="replan"):
        PlannerPolicy("rapf", replan="sometimes")


def test_repeated_sightings_merge_and_episode_start_clears_memory():
    env = LunarNavEnv(slip=0.0, sensor="camera", camera_miss_prob=0.0)
    obs, _ = env.reset(
        seed=0,
        options={"obstacles": [[10.5, 10.0, 0.1]], "start": (10.0, 10.0, 0.0)},
    )
    policy = PlannerPolicy.for_env(env, "rapf")
    policy.predict(obs, None, True)
    for _ in range(10):  # noisy re-sightings of one rock while standing still
        obs, *_ = env.step(np.zeros(2, np.float32))
        policy.predict(obs, None, False)
    assert policy.memory.shape == (1, 3)
    np.testing.assert_allclose(policy.memory[0, :2], [10.5, 10.0], atol=0.03)
    # No new obstacle and no deviation; replans only while the rock's size margin shrinks
    # with its sightings (1 / sqrt(n), by 3 cm or more since the last plan).
    ep = policy.episode(0)
    sizes = policy.margins.size_from_var(ep.size_var, ep.memory.counts)
    assert ep.memory.counts[0] == 11 and sizes[0] < 0.07
    assert 2 <= len(policy.plan_log) <= 5
    assert all(r.n_obstacles_known == 1 for r in policy.plan_log[1:])
    policy.predict(obs, None, True)
    assert len(policy.plan_log) == 1 and policy.plan_log[0].step == 0
    assert policy.episode(0).memory.counts.tolist() == [1.0]  # the memory started afresh
    assert policy.episode(0).size_var.shape == (1,)


def test_a_perfect_sensor_does_not_replan_for_repeated_sightings():
    env = LunarNavEnv(slip=0.0, sensor="virtual")
    obs, _ = env.reset(
        seed=0, options={"obstacles": [[10.5, 10.0, 0.1]], "start": (10.0, 10.0, 0.0)}
    )
    policy = PlannerPolicy.for_env(env, "rapf")
    policy.predict(obs, None, True)
    for _ in range(10):
        obs, *_ = env.step(np.zeros(2, np.float32))
        policy.predict(obs, None, False)
    assert len(policy.plan_log) == 1


@pytest.mark.integration
def test_plan_log_and_planning_time():
    env = gym.make("LunarNav-A-v0", slip=1.0)
    policy = PlannerPolicy("rapf")
    status, info = run_episode(env, policy, seed=2_000_001)
    assert status == "reached"
    assert len(policy.plan_log) >= 2  # replanned when obstacles were detected
    assert policy.planning_time_s == pytest.approx(sum(r.elapsed_s for r in policy.plan_log))
    assert policy.n_potential_evals > 0
    assert all(r.status == "reached" for r in policy.plan_log)
    assert [r.n_obstacles_known for r in policy.plan_log] == sorted(
        r.n_obstacles_known for r in policy.plan_log
    )


@pytest.mark.integration
def test_enclosed_start_raises_error_flag_and_stops():
    ring = [[10 + 0.6 * np.cos(a), 10 + 0.6 * np.sin(a), 0.2] for a in np.linspace(0, 6.1, 12)]
    env = LunarNavEnv(slip=0.0, sensor="wide")
    for name in ("rapf", "a_star"):
        policy = PlannerPolicy(name)
        status, info = run_episode(
            env, policy, seed=0, options={"obstacles": ring, "start": (10.0, 10.0, 0.0)}
        )
        assert status in ("local_minimum", "no_path"), (name, status)
        assert info["status"] == "running"  # it stopped; it did not drive into the ring


def test_time_safeguard_raises_timeout_flag():
    env = LunarNavEnv(slip=0.0)
    policy = PlannerPolicy("a_star", time_margin=0.2)  # far too little time to walk the path
    status, _ = run_episode(env, policy, seed=0, options={"obstacles": np.zeros((0, 3))})
    assert status == "timeout" and policy.error_flag == "timeout"


# Successes out of 12 on seeds 2_000_000..2_000_011 of scenario C (disjoint from tuning and
# evaluation seeds), virtual camera, slip 1.0, with the derived margins, the safety layer,
# RVF's sense memory and CRBAPF*'s potential radii and 2 m walks, measured when these floors
# were set: apf 3, rvf 11, crbapf_star 9, rapf 12, a_star 12. Floors: the measured count for
# RAPF and A*, one less for the others (their failures are the documented local-minimum and
# random-walk behaviour, and one map may change). No planner may collide.
IN_LOOP_FLOORS = {"apf": 2, "rvf": 10, "crbapf_star": 8, "rapf": 12, "a_star": 12}


@pytest.mark.integration
@pytest.mark.parametrize("name", sorted(IN_LOOP_FLOORS))
def test_in_the_loop_floor_scenario_c(name):
    env = gym.make("LunarNav-C-v0", slip=1.0)
    env.reset(seed=2_000_000)
    results = [
        run_episode(env, PlannerPolicy.for_env(env, name), seed)[0]
        for seed in range(2_000_000, 2_000_012)
    ]
    assert "collision" not in results and "crater" not in results, results
    wins = results.count("reached")
    assert wins >= IN_LOOP_FLOORS[name], wins


@pytest.mark.integration
def test_in_the_loop_floor_scenario_b_rapf_and_a_star():
    env = gym.make("LunarNav-B-v0", slip=1.0)
    for name, floor in (("rapf", 5), ("a_star", 5)):
        wins = sum(
            run_episode(env, PlannerPolicy(name), seed)[0] == "reached"
            for seed in range(2_000_000, 2_000_005)
        )
        assert wins >= floor, (name, wins)


def test_adapter_params_are_validated_with_plain_messages():
    with pytest.raises(ValueError, match="lookahead_m must be > 0, got -0.1"):
        AdapterParams(lookahead_m=-0.1)
    with pytest.raises(ValueError, match="size_margin must be one of"):
        PlannerPolicy("rapf", size_margin="huge")
    with pytest.raises(ValueError, match="unknown parameter"):
        PlannerPolicy("rapf", lookahed_m=0.3)
    with pytest.raises(ValueError, match="goal_radius_m"):
        PlannerPolicy("rapf", goal_radius_m=0.0)
    assert set(ADAPTER_DEFAULTS) == set(PLANNERS)
    policy = PlannerPolicy("apf", lookahead_m=0.4)
    assert policy.adapter.lookahead_m == 0.4 and policy.replan == "new_obstacle"


@pytest.mark.integration
@pytest.mark.parametrize("goal_radius", [0.05, 0.1, 0.15, 0.3, 0.5])
def test_small_goal_discs_are_reached(goal_radius):
    """The goal inset follows the goal radius (small targets are the norm on the testbed)."""
    env = LunarNavEnv(slip=1.0)
    options = {
        "obstacles": [[12.0, 11.5, 0.2]],
        "start": (10.0, 10.0, 0.0),
        "goal": (13.5, 13.0),
        "goal_radius": goal_radius,
    }
    env.reset(seed=2_000_100, options=options)
    for name in ("rapf", "a_star"):
        policy = PlannerPolicy.for_env(env, name)
        assert policy.goal_radius_m == goal_radius
        status, info = run_episode(env, policy, seed=2_000_100, options=options, max_steps=600)
        assert status == "reached", (name, goal_radius, status)
        assert info["goal_distance_m"] <= goal_radius


@pytest.mark.integration
def test_batched_predict_matches_one_policy_per_env():
    envs = [gym.make("LunarNav-A-v0", slip=1.0) for _ in range(2)]
    obs = [env.reset(seed=2_000_400 + i)[0] for i, env in enumerate(envs)]
    batched = PlannerPolicy("rapf")
    singles = [PlannerPolicy("rapf") for _ in envs]
    start = np.ones(2, bool)
    for _ in range(60):
        stacked = {k: np.stack([o[k] for o in obs]) for k in obs[0]}
        actions, _ = batched.predict(stacked, None, start, deterministic=False)
        assert actions.shape == (2, 2)
        for i, env in enumerate(envs):
            single, _ = singles[i].predict(obs[i], None, bool(start[i]))
            np.testing.assert_array_equal(actions[i], single)
            obs[i], *_ = env.step(actions[i])
        start[:] = False
    for i in range(2):
        assert len(batched.episode(i).plan_log) == len(singles[i].plan_log)
        np.testing.assert_array_equal(batched.episode(i).path, singles[i].path)
    assert batched.step_count == 60
    # episode_start for env 1 only resets env 1.
    stacked = {k: np.stack([o[k] for o in obs]) for k in obs[0]}
    batched.predict(stacked, None, np.array([False, True]))
    assert batched.episode(0).step_count == 61 and batched.episode(1).step_count == 1


@pytest.mark.integration
def test_sb3_evaluate_policy_on_a_vec_env_matches_our_evaluation():
    sb3 = pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    from agents.bench.evaluation import EpisodeSettings
    from agents.bench.evaluation import run_episode as bench_episode

    assert sb3.__version__
    for name, seed in (("apf", 2_000_302), ("rapf", 2_000_300)):
        venv = DummyVecEnv([lambda: Monitor(gym.make("LunarNav-A-v0")) for _ in range(2)])
        venv.seed(seed)  # env i starts from seed + i
        reached = []

        def count(locals_, globals_, reached=reached):
            if locals_["done"]:
                reached.append(locals_["info"]["status"] == "reached")

        evaluate_policy(PlannerPolicy(name), venv, n_eval_episodes=2, callback=count)
        ours = [bench_episode("A", name, seed + i, EpisodeSettings()).success for i in range(2)]
        assert sorted(reached) == sorted(ours), (name, reached, ours)
    assert ours == [True, True] and sorted(reached) == [True, True]


@pytest.mark.parametrize("offset_m", [0.0, 0.05, 0.15, 0.199])
def test_a_remembered_centre_inside_the_rover_disc_is_moved_out_not_a_dead_end(offset_m):
    # A noisy sighting (range, bearing and localisation error together) can put a rock's
    # remembered centre inside the rover's own disc, which a cut-back of the radius alone
    # cannot clear: every planner then saw its start in collision and the run ended
    # `no_path` (the field study's Path 2, camera, repetition 7).
    from agents.policies.planner_policy import CUT_GAP_M
    from lunar_nav_env.rover import ROVER_RADIUS_M
    from planners.geometry import path_is_clear

    env = LunarNavEnv(slip=0.0, sensor="virtual")
    obs, _ = env.reset(seed=2_000_000, options={"obstacles": [], "start": (10.0, 10.0, 0.0)})
    policy = PlannerPolicy.for_env(env, "rapf")
    policy.predict(obs, None, True)
    ep = policy.episode(0)
    bearing = 0.7
    cx, cy = 10.0 + offset_m * np.cos(bearing), 10.0 + offset_m * np.sin(bearing)
    ep.memory.discs = np.array([[cx, cy, 0.07], [12.0, 12.0, 0.3]])
    ep.memory.counts = np.ones(2)
    ep.cache.clear()
    grown = policy._planning_obstacles(ep, 10.0, 10.0, "full")
    assert path_is_clear(np.array([[10.0, 10.0]]), grown, ROVER_RADIUS_M)
    # The bad sighting is kept, as a point just outside the rover's disc on its bearing
    # (straight ahead when the centre is the rover's own), and the far rock is untouched.
    bx, by, br = grown[0]
    assert br == pytest.approx(CUT_GAP_M)
    assert np.hypot(bx - 10.0, by - 10.0) == pytest.approx(ROVER_RADIUS_M + 3 * CUT_GAP_M)
    expected = bearing if offset_m > 0 else 0.0
    assert np.arctan2(by - 10.0, bx - 10.0) == pytest.approx(expected)
    np.testing.assert_allclose(grown[1], [12.0, 12.0, 0.3])  # virtual, no slip: no margin
    result = policy._plan_once(ep, 10.0, 10.0, "full")
    assert result.status == "reached", result.reason
