"""Hand-computed checks of the shared disc-world geometry (`planners.geometry`)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planners.geometry import (
    circumscribed_arc,
    ends_in_goal,
    first_blocked_segment,
    min_clearance,
    path_is_clear,
    path_length,
    point_segment_distance,
    points_in_circles,
    segment_clearances,
    segment_hits_circles,
)


def test_point_segment_distance_hand_values():
    pts = np.array([[0.0, 1.0], [3.0, 4.0], [-2.0, 0.0], [0.5, -0.25]])
    a = np.array([[-1.0, 0.0], [0.0, 0.0]])
    b = np.array([[1.0, 0.0], [1.0, 0.0]])
    d = point_segment_distance(pts, a, b)
    assert d.shape == (2, 4)
    # Segment (-1,0)-(1,0): perpendicular foot inside, then beyond the ends.
    np.testing.assert_allclose(d[0], [1.0, math.hypot(2.0, 4.0), 1.0, 0.25])
    # Segment (0,0)-(1,0): (0,1) projects onto the start; (3,4) onto the end.
    np.testing.assert_allclose(d[1], [1.0, math.hypot(2.0, 4.0), 2.0, 0.25])


def test_point_segment_distance_degenerate_segment_is_a_point():
    d = point_segment_distance(np.array([[3.0, 4.0]]), np.array([[0.0, 0.0]]), np.zeros((1, 2)))
    assert d[0, 0] == pytest.approx(5.0)


def test_segment_clearances_are_to_the_surface():
    path = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    obstacles = np.array([[5.0, 2.0, 0.5], [13.0, 5.0, 1.0]])
    c = segment_clearances(path, obstacles)
    # Segment 0: closest is the first disc, |2| - 0.5; segment 1: the second, |3| - 1.
    np.testing.assert_allclose(c, [1.5, 2.0])
    assert min_clearance(path, obstacles) == pytest.approx(1.5)
    assert np.all(np.isinf(segment_clearances(path, np.zeros((0, 3)))))


def test_path_is_clear_rejects_a_crossing_between_clear_vertices():
    # Both vertices are 4.5 m clear, but the segment passes 0.1 m from the centre.
    path = np.array([[0.0, 0.0], [10.0, 0.0]])
    disc = np.array([[5.0, 0.1, 0.5]])
    vertex_clear = np.hypot(path[:, 0] - 5.0, path[:, 1] - 0.1) - 0.5
    assert np.all(vertex_clear > 4.0)
    assert not path_is_clear(path, disc, 0.2)
    assert first_blocked_segment(path, disc, 0.2) == 0


def test_path_is_clear_accepts_exact_tangency_and_rejects_a_hair_closer():
    path = np.array([[0.0, 0.0], [10.0, 0.0]])
    assert path_is_clear(path, np.array([[5.0, 0.7, 0.5]]), 0.2)  # clearance exactly 0.2
    assert not path_is_clear(path, np.array([[5.0, 0.7 - 1e-6, 0.5]]), 0.2)


def test_path_is_clear_bounds_and_degenerate_input():
    path = np.array([[1.0, 1.0], [29.0, 29.0]])
    assert path_is_clear(path, np.zeros((0, 3)), 0.2, bounds=(0.0, 0.0, 30.0, 30.0))
    assert not path_is_clear(path, np.zeros((0, 3)), 0.2, bounds=(0.0, 0.0, 20.0, 30.0))
    assert not path_is_clear(np.zeros((0, 2)), np.zeros((0, 3)), 0.2)
    assert not path_is_clear(np.array([[0.0, np.nan]]), np.zeros((0, 3)), 0.2)
    # A single point is a degenerate segment: clear iff the point is.
    assert path_is_clear(np.array([[0.0, 0.0]]), np.array([[1.0, 0.0, 0.5]]), 0.2)
    assert not path_is_clear(np.array([[0.0, 0.0]]), np.array([[1.0, 0.0, 0.85]]), 0.2)


def test_path_length_and_goal():
    path = np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 10.0]])
    assert path_length(path) == pytest.approx(11.0)
    assert path_length(path[:1]) == 0.0
    assert ends_in_goal(path, (3.0, 10.4), 0.5)
    assert not ends_in_goal(path, (3.0, 10.6), 0.5)


def test_segment_hits_circles_tangent_crossing_and_degenerate():
    circles = np.array([[5.0, 1.0, 1.0]])
    a = np.array([[0.0, 0.0], [0.0, 0.5], [0.0, 5.0], [5.0, 1.5], [5.0, 3.0]])
    b = np.array([[10.0, 0.0], [10.0, 0.5], [10.0, 5.0], [5.0, 1.5], [5.0, 3.0]])
    hits = segment_hits_circles(a, b, circles)
    # Tangent (touches y=0), crossing, far away, a point inside, a point outside.
    np.testing.assert_array_equal(hits, [False, True, False, True, False])
    # Matches the exact clearance used by path_is_clear, over many random segments.
    rng = np.random.default_rng(0)
    a = rng.uniform(0, 10, (500, 2))
    b = rng.uniform(0, 10, (500, 2))
    disc = np.column_stack([rng.uniform(0, 10, (20, 2)), rng.uniform(0.1, 1.0, 20)])
    ref = point_segment_distance(disc[:, :2], a, b) - disc[None, :, 2]
    np.testing.assert_array_equal(
        segment_hits_circles(a, b, disc, tol=0.0, chunk_elems=64), np.any(ref < 0, axis=1)
    )
    assert segment_hits_circles(a, b, np.zeros((0, 3))).sum() == 0


def test_points_in_circles():
    circles = np.array([[0.0, 0.0, 1.0], [3.0, 0.0, 0.5]])
    pts = np.array([[0.5, 0.5], [1.0, 0.0], [3.2, 0.1], [2.0, 2.0]])
    np.testing.assert_array_equal(points_in_circles(pts, circles), [True, False, True, False])


@pytest.mark.parametrize("sweep", [0.3, -1.0, math.pi, 4.0])
def test_circumscribed_arc_touches_but_never_enters_the_circle(sweep):
    c, r, a0, off = (2.0, -1.0), 1.5, 0.7, 0.004
    inner = circumscribed_arc(c, r, a0, sweep, off)
    ends = [(c[0] + r * math.cos(t), c[1] + r * math.sin(t)) for t in (a0, a0 + sweep)]
    poly = np.vstack([ends[0], inner, ends[1]])
    n = inner.shape[0]
    step = abs(sweep) / n
    # The vertices sit at r / cos(step / 2), no more than `off` outside the circle.
    radial = np.hypot(inner[:, 0] - c[0], inner[:, 1] - c[1])
    np.testing.assert_allclose(radial, r / math.cos(step / 2))
    assert np.all(radial - r <= off + 1e-12)
    # Every edge is tangent to the circle: distance to the centre exactly r.
    d = point_segment_distance(np.array([c]), poly[:-1], poly[1:])[:, 0]
    np.testing.assert_allclose(d, r, atol=1e-12)
    # Each edge spans the step angle: total length n * 2 r tan(step / 2) >= r |sweep|.
    assert path_length(poly) == pytest.approx(n * 2 * r * math.tan(step / 2))
    assert path_length(poly) >= r * abs(sweep)
    # Monotone in angle, in the sweep's direction.
    ang = np.unwrap(np.arctan2(inner[:, 1] - c[1], inner[:, 0] - c[0]))
    assert np.all(np.sign(np.diff(ang)) == np.sign(sweep))


def test_circumscribed_arc_empty_for_zero_sweep():
    assert circumscribed_arc((0.0, 0.0), 1.0, 0.0, 0.0, 0.01).shape == (0, 2)
