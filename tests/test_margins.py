"""The margins of `agents.policies.margins` as functions of the sensor and slip settings."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.policies.margins import (
    P_SIZE,
    Margins,
    size_sigma_m,
    slip_margin_m,
    step_sigma_m,
    tracking_sigma_m,
    z_quantile,
)
from lunar_nav_env.config import LunarNavConfig
from lunar_nav_env.env import LunarNavEnv
from lunar_nav_env.rover import SlipModel

RADII = np.array([0.0325, 0.1, 0.5, 1.2])
COUNTS = np.array([1, 1, 4, 25])


@pytest.mark.parametrize("sensor", ["virtual", "oracle", "wide"])
def test_perfect_sensors_have_no_size_margin(sensor):
    m = Margins.for_config(LunarNavConfig(sensor=sensor))
    assert m.perfect_sensor
    np.testing.assert_array_equal(m.size_m(RADII, COUNTS), 0.0)


def test_camera_size_margin_is_the_k_sigma_bound_of_one_sighting_over_sqrt_n():
    cfg = LunarNavConfig(sensor="camera")
    m = Margins.for_config(cfg)
    r = 0.1
    s = cfg.camera_range  # 0.8 m: first sightings come at the edge of the cone
    sig_s = cfg.camera_range_sigma_m + cfg.camera_range_sigma_frac * s  # 0.06 m
    sig_r = cfg.camera_radius_sigma_frac * r
    flank = math.hypot(sig_r, (s + r) * math.radians(cfg.camera_bearing_sigma_deg))
    far = math.hypot(sig_s, 2 * sig_r)
    expected = z_quantile(P_SIZE) * max(far, flank)
    assert m.size_m(np.array([r]), np.array([1]))[0] == pytest.approx(expected)
    # z = 2.05 (p = 0.02): 0.13 m for one sighting at the 0.8 m range (sigma 0.0632 m).
    assert expected == pytest.approx(2.054 * 0.0632, rel=0.01)
    # Averaging n independent sightings shrinks it as 1 / sqrt(n).
    four = m.size_m(np.array([r, r]), np.array([1, 4]))
    assert four[1] == pytest.approx(four[0] / 2)


def test_camera_size_margin_follows_each_noise_setting():
    base = Margins.for_config(LunarNavConfig(sensor="camera")).size_m(RADII, COUNTS)
    for key, value in (
        ("camera_range_sigma_m", 0.05),
        ("camera_range_sigma_frac", 0.10),
        ("camera_radius_sigma_frac", 0.30),
        ("camera_bearing_sigma_deg", 10.0),
        ("localization_noise_m", 0.05),
    ):
        more = Margins.for_config(LunarNavConfig(sensor="camera", **{key: value}))
        grown = more.size_m(RADII, COUNTS)
        assert np.all(grown >= base - 1e-12) and np.any(grown > base + 1e-3), key
    silent = LunarNavConfig(
        sensor="camera",
        camera_range_sigma_m=0.0,
        camera_range_sigma_frac=0.0,
        camera_bearing_sigma_deg=0.0,
        camera_radius_sigma_frac=0.0,
    )
    np.testing.assert_array_equal(Margins.for_config(silent).size_m(RADII, COUNTS), 0.0)


def test_localization_noise_gives_the_virtual_sensor_a_size_margin():
    m = Margins.for_config(LunarNavConfig(localization_noise_m=0.02))
    assert not m.perfect_sensor
    got = m.size_m(np.array([0.1]), np.array([1]))[0]
    assert got == pytest.approx(z_quantile(P_SIZE) * 0.02)


def test_size_sigma_directions():
    # Far side dominates for large radii, the flank (bearing) for small ones at long range.
    far = size_sigma_m(np.array([1.0]), 0.8, 0.02, 0.05, 0.0, 0.1)[0]
    assert far == pytest.approx(math.hypot(0.06, 0.2))
    flank = size_sigma_m(np.array([0.05]), 3.0, 0.0, 0.0, 0.1, 0.0)[0]
    assert flank == pytest.approx(3.05 * 0.1)


def test_slip_margin_scales_with_slip_and_vanishes_without_it():
    margins = [Margins.for_config(LunarNavConfig(slip=s)) for s in (0.0, 1.0, 2.0)]
    assert margins[0].slip_m == 0.0 and margins[0].step_slip_m == 0.0
    assert margins[2].slip_m == pytest.approx(2 * margins[1].slip_m)
    assert margins[2].step_slip_m == pytest.approx(2 * margins[1].step_slip_m)
    # The documented figures at slip 1: 5.2 mm step sigma, ~27 mm slip margin, ~19 mm step bound.
    slip = SlipModel(1.0)
    assert step_sigma_m(slip, 0.1, 0.5) == pytest.approx(0.0052, abs=2e-4)
    assert margins[1].slip_m == pytest.approx(0.027, abs=0.002)
    assert margins[1].step_slip_m == pytest.approx(0.019, abs=0.001)
    # The step bound is below the slip margin: a rover on its plan never meets the threshold.
    assert margins[1].step_slip_m < margins[1].slip_m


def test_slip_margin_depends_on_the_horizon_only_logarithmically():
    slip = SlipModel(1.0)
    short = slip_margin_m(slip, 0.1, 0.3, 2.0)
    long = slip_margin_m(slip, 0.1, 0.3, 40.0)
    assert short < long < 1.25 * short


def test_tracking_sigma_needs_a_lookahead_longer_than_a_step():
    with pytest.raises(ValueError, match="lookahead_m"):
        tracking_sigma_m(SlipModel(1.0), 0.1, 0.1)


def test_step_sigma_matches_the_env_slip():
    """The derivation's one-step sideways error against the env itself (slip 1, 400 draws)."""
    env = LunarNavEnv(slip=1.0)
    lateral = []
    for seed in range(2_000_000, 2_000_400):
        env.reset(seed=seed, options={"obstacles": np.zeros((0, 3)), "start": (10.0, 10.0, 0.0)})
        env.step(np.array([1.0, 0.0], np.float32))
        lateral.append(env.unwrapped.pose[1] - 10.0)
    predicted = step_sigma_m(SlipModel(1.0), 0.1, 0.0)
    assert float(np.std(lateral)) == pytest.approx(predicted, rel=0.15)


@pytest.mark.integration
def test_remembered_camera_radii_are_unbiased_with_the_size_models_spread():
    """The size model's premise in the loop: the memory's mean radius of n noisy sightings
    is unbiased with std 0.10 r / sqrt(n) (`scripts/margin_errors.py --calibrate` makes the
    same check on tuning seeds, docs/tuning/size-margin.md)."""
    from tests.scripts import load_script

    z = load_script("margin_errors").radius_z_scores(3, first_seed=2_000_000)["z"]
    assert z.size >= 60
    # Measured 83 obstacles, mean +0.11, std 0.92 (the standard error of the mean is ~0.1).
    assert abs(z.mean()) < 0.35
    assert 0.75 < z.std() < 1.35
