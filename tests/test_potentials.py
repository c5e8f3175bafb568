"""The shared potentials against hand-computed values of the paper's equations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planners.potentials import (
    GaussianParams,
    LocalGaussianField,
    gaussian_attractive,
    gaussian_repulsive,
    gaussian_total,
    gaussian_total_at,
    quadratic_attractive,
    quadratic_attractive_grad,
    quadratic_repulsive,
    quadratic_repulsive_grad_per_obstacle,
    rotate_field,
    surface_distance,
)

OBS = np.array([[0.0, 0.0, 1.0], [5.0, 0.0, 0.5]])


def test_surface_distance_is_centre_distance_minus_radius():
    pts = np.array([[3.0, 4.0], [0.5, 0.0], [5.0, 1.0]])
    d = surface_distance(pts, OBS)
    assert d.shape == (3, 2)
    assert d.dtype == np.float64
    np.testing.assert_allclose(d[0], [5.0 - 1.0, math.hypot(2.0, 4.0) - 0.5])
    np.testing.assert_allclose(d[1], [-0.5, 4.5 - 0.5])  # inside the first disc: negative
    np.testing.assert_allclose(d[2], [math.hypot(5.0, 1.0) - 1.0, 0.5])


def test_surface_distance_no_obstacles():
    assert surface_distance(np.zeros((4, 2)), np.zeros((0, 3))).shape == (4, 0)


def test_quadratic_attractive_eq1_and_gradient():
    pts = np.array([[3.0, 4.0], [1.0, 1.0]])
    goal = np.array([0.0, 0.0])
    # J_a = 1/2 k_a d^2: 0.5 * 2 * 25 = 25 and 0.5 * 2 * 2 = 2
    np.testing.assert_allclose(quadratic_attractive(pts, goal, 2.0), [25.0, 2.0])
    # grad J_a = k_a (x - x_t); eq. 5 F_a is its negative
    np.testing.assert_allclose(quadratic_attractive_grad(pts, goal, 2.0), [[6.0, 8.0], [2.0, 2.0]])


def test_quadratic_repulsive_eqs2_3():
    obs = np.array([[0.0, 0.0, 1.0]])
    k_r, rho0 = 3.0, 2.0
    # surface distance 0.5 -> 1/2 * 3 * (1/0.5 - 1/2)^2 = 1.5 * 1.5^2 = 3.375
    # surface distance 3 > rho0 -> 0; inside the disc -> inf
    pts = np.array([[1.5, 0.0], [0.0, 4.0], [0.2, 0.0], [0.0, 1.0]])
    got = quadratic_repulsive(pts, obs, k_r, rho0)
    np.testing.assert_allclose(got[:2], [3.375, 0.0])
    assert np.isinf(got[2]) and got[2] > 0
    assert np.isinf(got[3])  # on the surface, d = 0
    # eq. 3 sums over obstacles: two identical discs double it
    twice = quadratic_repulsive(pts[:1], np.vstack([obs, obs]), k_r, rho0)
    np.testing.assert_allclose(twice, [6.75])


def test_quadratic_repulsive_grad_matches_formula_and_finite_difference():
    obs = np.array([[0.0, 0.0, 1.0], [10.0, 0.0, 1.0]])
    k_r, rho0 = 3.0, 2.0
    x = np.array([[1.5, 0.0]])
    g = quadratic_repulsive_grad_per_obstacle(x, obs, k_r, rho0)
    assert g.shape == (1, 2, 2)
    # d = 0.5: dJ/dd = -k_r (1/d - 1/rho0) / d^2 = -3 * 1.5 / 0.25 = -18, direction +x
    np.testing.assert_allclose(g[0, 0], [-18.0, 0.0])
    np.testing.assert_allclose(g[0, 1], [0.0, 0.0])  # beyond rho0: zero
    # finite difference at a generic point
    p = np.array([[0.9, 1.1]])
    h = 1e-6
    num = [
        (
            quadratic_repulsive(p + e, obs[:1], k_r, rho0)
            - quadratic_repulsive(p - e, obs[:1], k_r, rho0)
        )[0]
        / (2 * h)
        for e in (np.array([[h, 0.0]]), np.array([[0.0, h]]))
    ]
    np.testing.assert_allclose(
        quadratic_repulsive_grad_per_obstacle(p, obs[:1], k_r, rho0)[0, 0], num, rtol=1e-5
    )
    # inside an obstacle the gradient is undefined (NaN)
    assert np.all(
        np.isnan(
            quadratic_repulsive_grad_per_obstacle(np.array([[0.2, 0.0]]), obs, k_r, rho0)[0, 0]
        )
    )


def test_rotate_field_eq8():
    grad = np.array([[1.0, 2.0], [3.0, -4.0]])
    np.testing.assert_allclose(rotate_field(grad, 1), [[2.0, -1.0], [-4.0, -3.0]])
    np.testing.assert_allclose(rotate_field(grad, -1), [[-2.0, 1.0], [4.0, 3.0]])
    np.testing.assert_allclose(rotate_field(grad, np.array([1.0, -1.0])), [[2.0, -1.0], [4.0, 3.0]])
    # same intensity, orthogonal direction
    r = rotate_field(grad, 1)
    np.testing.assert_allclose(np.linalg.norm(r, axis=1), np.linalg.norm(grad, axis=1))
    np.testing.assert_allclose(np.einsum("ij,ij->i", r, grad), 0.0)
    assert rotate_field(np.zeros((2, 3, 2)), 1).shape == (2, 3, 2)


def test_gaussian_attractive_eq9_uses_squared_distance():
    pts = np.array([[3.0, 4.0], [0.0, 0.0]])
    goal = np.array([0.0, 0.0])
    got = gaussian_attractive(pts, goal, alpha_a=2.0, mu_a=0.01)
    # d_t = 25 (squared): -2 exp(-0.25); at the target -alpha_a
    np.testing.assert_allclose(got, [-2.0 * math.exp(-0.25), -2.0])


def test_gaussian_repulsive_eqs10_11():
    obs = np.array([[0.0, 0.0, 1.0]])
    a_o, m_o, rl, ru = 5.0, 4.0, 0.25, 1.0
    pts = np.array(
        [
            [1.5, 0.0],  # s = 0.5: 5 exp(-4 * 0.25) = 5/e
            [0.0, 1.8],  # s = 0.8: 5 exp(-4 * 0.64)
            [2.5, 0.0],  # s = 1.5 > rho_u: 0
            [1.2, 0.0],  # s = 0.2 < rho_l: inf
            [0.5, 0.0],  # inside: inf
        ]
    )
    got = gaussian_repulsive(pts, obs, a_o, m_o, rl, ru)
    np.testing.assert_allclose(got[:3], [5.0 / math.e, 5.0 * math.exp(-2.56), 0.0])
    assert np.isposinf(got[3]) and np.isposinf(got[4])
    # eq. 11 sums over obstacles
    two = np.array([[0.0, 0.0, 1.0], [3.0, 0.0, 1.0]])  # point (1.5,0): s = 0.5 to both
    np.testing.assert_allclose(gaussian_repulsive(pts[:1], two, a_o, m_o, rl, ru), [10.0 / math.e])


def test_gaussian_total_eq12():
    params = GaussianParams(
        alpha_a=2.0, mu_a=0.01, alpha_o=5.0, mu_o=4.0, rho_l_m=0.25, rho_u_m=1.0
    )
    obs = np.array([[0.0, 0.0, 1.0]])
    goal = np.array([1.5, 4.0])
    pts = np.array([[1.5, 0.0]])
    expected = -2.0 * math.exp(-0.01 * 16.0) + 5.0 / math.e
    np.testing.assert_allclose(gaussian_total(pts, goal, obs, params), [expected])
    np.testing.assert_allclose(
        gaussian_total(pts, goal, np.zeros((0, 3)), params), [-2.0 * math.exp(-0.16)]
    )


def test_gaussian_params_validation():
    with pytest.raises(ValueError, match="rho_u_m"):
        GaussianParams(1.0, 1.0, 1.0, 1.0, rho_l_m=0.5, rho_u_m=0.4)
    with pytest.raises(ValueError, match="mu_o"):
        GaussianParams(1.0, 1.0, 1.0, -1.0, rho_l_m=0.2, rho_u_m=0.4)
    p = GaussianParams(1.0, 1.0, 1.0, 1.0, 0.2, 0.4)
    with pytest.raises(AttributeError):
        p.alpha_a = 2.0  # frozen


def test_gaussian_total_at_matches_vectorised_eq12():
    rng = np.random.default_rng(3)
    params = GaussianParams(
        alpha_a=1.0, mu_a=1e-3, alpha_o=0.05, mu_o=40.0, rho_l_m=0.25, rho_u_m=0.5
    )
    obs = np.column_stack(
        [rng.uniform(0, 5, 30), rng.uniform(0, 5, 30), rng.uniform(0.05, 0.5, 30)]
    )
    goal = np.array([4.0, 4.5])
    pts = rng.uniform(0, 5, (400, 2))
    want = gaussian_total(pts, goal, obs, params)
    terms = [
        (*o, params.alpha_o, params.mu_o, params.rho_l_m, params.rho_u_m) for o in obs.tolist()
    ]
    got = np.array(
        [gaussian_total_at(x, y, 4.0, 4.5, params.alpha_a, params.mu_a, terms) for x, y in pts]
    )
    assert np.isinf(want).any() and np.isfinite(want).any()
    np.testing.assert_array_equal(np.isinf(got), np.isinf(want))
    fin = np.isfinite(want)
    np.testing.assert_allclose(got[fin], want[fin], rtol=1e-12, atol=1e-15)


def test_local_field_equals_full_sum():
    rng = np.random.default_rng(4)
    params = GaussianParams(
        alpha_a=1.0, mu_a=1e-3, alpha_o=0.05, mu_o=40.0, rho_l_m=0.25, rho_u_m=0.5
    )
    obs = np.column_stack(
        [rng.uniform(0, 10, 60), rng.uniform(0, 10, 60), rng.uniform(0.05, 1.0, 60)]
    )
    goal = np.array([9.0, 9.0])
    field = LocalGaussianField(goal, params.alpha_a, params.mu_a, reach_m=0.2, cell_m=0.5)
    field.add_obstacles(obs, params.alpha_o, params.mu_o, params.rho_l_m, params.rho_u_m)
    # a second group with other eq. 10 parameters (artificial obstacles: no infinite core)
    art = np.array([[5.0, 5.0, 0.0]])
    field.add_obstacles(art, 0.1, 4.0, 0.0, 1.5)
    assert field.n_obstacles == 61
    centres = rng.uniform(0, 10, (300, 2))
    ang = rng.uniform(0, 2 * np.pi, 300)
    pts = centres + 0.2 * np.column_stack([np.cos(ang), np.sin(ang)])  # within reach
    want = gaussian_total(pts, goal, obs, params) + gaussian_repulsive(pts, art, 0.1, 4.0, 0.0, 1.5)
    got = np.array(
        [
            field.total_at(x, y, field.cell_of(cx, cy))
            for (x, y), (cx, cy) in zip(pts, centres, strict=True)
        ]
    )
    np.testing.assert_array_equal(np.isinf(got), np.isinf(want))
    fin = np.isfinite(want)
    np.testing.assert_allclose(got[fin], want[fin], rtol=1e-12, atol=1e-15)
