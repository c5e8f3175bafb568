"""The camera geometry as a pure function, and the camera-mode noise."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lunar_nav_env.sensing import CameraNoise, visible_obstacles

FOV = math.radians(62)


def seen_ids(obstacles, occludes=None, pose=(0.0, 0.0, 0.0), range_m=0.8, fov=FOV):
    obstacles = np.asarray(obstacles, dtype=float)
    if occludes is None:
        occludes = np.ones(len(obstacles), bool)
    return [i for i, _, _ in visible_obstacles(
        obstacles.tolist(), occludes, list(range(len(obstacles))), pose, range_m, fov
    )]  # fmt: skip


def test_range_is_to_the_surface():
    # Centre 0.95 m away but radius 0.2: the surface is 0.75 m away, inside the range.
    assert seen_ids([[0.95, 0.0, 0.2]]) == [0]
    assert seen_ids([[0.95, 0.0, 0.1]]) == []


def test_a_wide_obstacle_off_axis_is_seen_by_its_edge():
    # Centre 40 deg off the heading but its angular half-width reaches into the 31 deg cone.
    d, r = 0.6, 0.2
    half_width = math.degrees(math.asin(r / d))  # 19.5 deg
    assert 40 - half_width < 31
    a = math.radians(40)
    assert seen_ids([[d * math.cos(a), d * math.sin(a), r]]) == [0]
    assert seen_ids([[d * math.cos(a), d * math.sin(a), 0.02]]) == []


def test_partial_occlusion_keeps_the_visible_part():
    # A big rock behind a small one, wider than it: still seen.
    assert seen_ids([[0.3, 0.0, 0.03], [0.7, 0.0, 0.1]]) == [0, 1]
    # A small rock fully behind a big one: hidden.
    assert seen_ids([[0.3, 0.0, 0.1], [0.7, 0.0, 0.03]]) == [0]


def test_full_circle_sees_behind_and_handles_wraparound():
    obstacles = [[-0.5, 0.0, 0.05], [-0.7, 0.01, 0.02]]  # behind the rover, across +-pi
    ids = seen_ids(obstacles, fov=2 * math.pi)
    assert ids == [0]  # the far one hides behind the near one, across the +-pi seam
    assert seen_ids(obstacles, fov=FOV) == []


def test_results_are_nearest_surface_first():
    out = visible_obstacles(
        [[0.7, 0.1, 0.05], [0.3, -0.1, 0.05]], np.array([False, False]), [0, 1], (0, 0, 0), 0.8, FOV
    )
    assert [i for i, _, _ in out] == [1, 0]
    i, d, b = out[0]
    assert d == pytest.approx(math.hypot(0.3, 0.1)) and b == pytest.approx(math.atan2(-0.1, 0.3))


def test_camera_noise_statistics_and_misses():
    noise = CameraNoise(0.02, 0.05, math.radians(2.0), 0.1, miss_prob=0.1)
    rng = np.random.default_rng(0)
    seen = [(0, 0.6, 0.0)] * 20000  # centre 0.6 m away, radius 0.1: surface at 0.5 m
    out = noise.measure(rng, seen, np.array([0.1]))
    assert len(out) / len(seen) == pytest.approx(0.9, abs=0.01)
    r = np.array([o[1] for o in out])
    b = np.array([o[2] for o in out])
    rad = np.array([o[3] for o in out])
    surface = r - rad  # what the camera measured
    assert surface.mean() == pytest.approx(0.5, abs=0.002)
    assert surface.std() == pytest.approx(0.02 + 0.05 * 0.5, rel=0.05)
    assert b.std() == pytest.approx(math.radians(2.0), rel=0.05)
    assert rad.std() == pytest.approx(0.01, rel=0.05)
    # A big crater's near edge is located as well as a small rock's.
    big = noise.measure(rng, [(0, 2.0, 0.0)] * 5000, np.array([1.5]))
    edge = np.array([o[1] - o[3] for o in big])
    assert edge.std() == pytest.approx(0.02 + 0.05 * 0.5, rel=0.06)
