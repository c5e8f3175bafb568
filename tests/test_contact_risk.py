"""scripts/contact_risk.py: the peaks-over-threshold estimate of disc touches, and one replay."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.scripts import load_script

cr = load_script("contact_risk")


def laplace_clearances(n_episodes: int, per_episode: int, shift_m: float, seed: int) -> list:
    """Pass clearances ``shift + Laplace(0, 1 cm)``: the lower tail is exactly exponential,
    ``P(c < 0) = exp(-shift / 0.01) / 2``."""
    rng = np.random.default_rng(seed)
    return [shift_m + rng.laplace(0.0, 0.01, per_episode) for _ in range(n_episodes)]


def test_the_tail_estimate_recovers_a_known_rare_rate():
    """1 000 episodes of 100 passes whose true touch rate is 2.3e-5 per pass (24 touches
    per 10 500 episodes): the estimate lands within a factor 1.6, where the data hold 2
    touches to count."""
    ep = laplace_clearances(1000, 100, 0.10, seed=2_000_000)
    truth = 10_500 * 100 * 0.5 * math.exp(-10.0)
    got = cr.touches_in(ep)
    assert truth / 1.6 < got < truth * 1.6
    # it follows the clearance: 2 cm more everywhere (two scales of the tail) is about
    # e^-2 as many touches
    farther = cr.touches_in([c + 0.02 for c in ep])
    assert got * math.exp(-2.6) < farther < got * math.exp(-1.5)


def test_with_more_than_k_touches_the_rate_is_counted():
    """When the k-th smallest clearance is itself a touch, no tail model is needed."""
    ep = [np.array([-0.01, 0.05]), np.array([-0.02, -0.03]), np.array([0.2, 0.3])]
    assert cr.touches_in(ep, k=2, n_table=3) == pytest.approx(3 * (3 / 6) * 2)
    assert math.isnan(cr.touches_in([np.array([0.1])], k=2))  # too few passes


@pytest.mark.integration
def test_a_replay_records_every_remembered_obstacle_pass():
    """One camera episode: its passes are true obstacle indices with their smallest rover
    disc clearance, and a pass is recorded for every obstacle the rover came near."""
    row = cr.replay(("A", "rapf", 2_000_000, None, 1.0))
    assert row["success"] and row["contacts"] == [] and not row["seen_contact"]
    idx = [i for i, _ in row["passes"]]
    assert len(idx) == len(set(idx)) >= 5
    assert all(-0.2 < c < cr.NEAR_M + 0.2 for _, c in row["passes"])
    summary = cr.summarise([row] * 40, n_boot=20)
    assert summary["episodes"] == 40 and summary["reachability"] == 1.0
    assert summary["passes"] == 40 * len(idx)
