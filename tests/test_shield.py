"""`safe:POLICY`: the planners' executor safety layer around any policy (`agents.policies.shield`)."""

from __future__ import annotations

import numpy as np
import pytest

from agents.bench.evaluation import trail_metrics
from agents.policies import check_policy_name, make_policy
from agents.policies.shield import SafetyShield
from lunar_nav_env.env import LunarNavEnv

SEEDS = range(2_000_300, 2_000_320)
ROCK = [11.0, 10.0, 0.1]
OPTIONS = {"obstacles": [ROCK], "start": (10.0, 10.0, 0.0), "goal": (13.0, 10.0)}


class Constant:
    """A policy that always sends the same command (a learned policy's worst habit)."""

    def __init__(self, action):
        self.action = np.asarray(action, np.float32)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        pose = np.asarray(observation["pose"])
        act = self.action if pose.ndim == 1 else np.tile(self.action, (pose.shape[0], 1))
        return act, state


def roll(env, policy, seed, steps=120):
    obs, info = env.reset(seed=seed, options=OPTIONS)
    start = True
    for _ in range(steps):
        action, _ = policy.predict(obs, None, np.array([start]))
        start = False
        obs, _, term, trunc, info = env.step(action)
        if term or trunc:
            break
    return info["status"]


@pytest.mark.integration
@pytest.mark.parametrize("action", [(1.0, 0.0), (0.6, 0.2)])
def test_a_shielded_policy_never_walks_into_a_rock_it_sees_under_slip(action):
    env = LunarNavEnv(slip=1.0)
    env.reset(seed=SEEDS[0], options=OPTIONS)
    for seed in SEEDS:
        shield = SafetyShield(Constant(action), env, "constant")
        status = roll(env, shield, seed)
        assert status != "collision", seed
        _, clearance = trail_metrics(env.trail, np.array([ROCK]), [0])
        assert clearance >= 0.20, (seed, clearance)
        # It did not just stand still: it is never stopped for good.
        assert shield.episode(0).interventions["stop"] == 0
        assert shield.episode(0).error_flag is None
    # The same command unshielded hits the rock (so this test can fail).
    if action == (1.0, 0.0):
        assert roll(env, Constant(action), SEEDS[0]) == "collision"


@pytest.mark.integration
def test_a_step_backwards_looks_at_the_ground_behind_first():
    """The camera looks ahead; a learned policy may back up into a rock it never saw."""
    rock = [9.5, 10.0, 0.1]
    options = {"obstacles": [rock], "start": (10.0, 10.0, 0.0), "goal": (13.0, 10.0)}
    env = LunarNavEnv(slip=1.0)
    for seed in SEEDS[:5]:
        obs, _ = env.reset(seed=seed, options=options)
        shield = SafetyShield(Constant((-1.0, 0.0)), env, "backwards")
        start = True
        for _ in range(60):
            action, _ = shield.predict(obs, None, np.array([start]))
            start = False
            obs, _, term, _, info = env.step(action)
            assert not term, (seed, info["status"])
        ep = shield.episode(0)
        assert ep.interventions["look"] > 0 and ep.interventions["stop"] == 0
        assert len(ep.memory) == 1  # it turned, saw the rock, and backed past it
        _, clearance = trail_metrics(env.trail, np.array([rock]), [0])
        assert clearance >= 0.20, (seed, clearance)
    # Unshielded, the same command backs straight into it.
    env.reset(seed=SEEDS[0], options=options)
    for _ in range(60):
        obs, _, term, _, info = env.step(np.array([-1.0, 0.0], np.float32))
        if term:
            break
    assert info["status"] == "collision"


def test_the_shield_passes_safe_commands_through_unchanged():
    env = LunarNavEnv(slip=1.0)
    obs, _ = env.reset(seed=SEEDS[0], options={**OPTIONS, "obstacles": np.zeros((0, 3))})
    shield = SafetyShield(Constant((0.8, -0.3)), env, "constant")
    action, _ = shield.predict(obs, None, np.array([True]))
    np.testing.assert_array_equal(action, np.array([0.8, -0.3], np.float32))
    assert sum(shield.interventions.values()) == 0


def test_safe_names_are_checked_and_made():
    check_policy_name("safe:reactive")
    check_policy_name("safe:sb3:anything")
    for bad, needle in [("safe:rapf", "already"), ("safe:", "names no policy"),
                        ("safe:safe:reactive", "already"), ("safe:nope", "policy 'safe:nope': unknown policy 'nope'")]:  # fmt: skip
        with pytest.raises(ValueError, match=needle):
            check_policy_name(bad)
    env = LunarNavEnv()
    env.reset(seed=SEEDS[0])
    policy = make_policy("safe:reactive", env)
    assert isinstance(policy, SafetyShield)
    params = policy.params()
    assert params["inner"]["name"] == "reactive" and params["shield"]["step_slip_m"] > 0
