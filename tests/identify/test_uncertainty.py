"""Covariance of a fit: the block linearisation against an independent finite-difference
Fisher matrix, the HAC estimator's limits."""

from __future__ import annotations

import numpy as np

from cartpend_ocp.identify.discrete import (
    PARAMETERS,
    parameter_vector,
    simulate_samples,
    trajectory_jacobians,
)
from cartpend_ocp.identify.uncertainty import (
    andrews_bandwidth,
    newey_west,
    parameter_rows,
)
from cartpend_ocp.physics.model import CartPendulum, Friction

MODEL = CartPendulum(1.05, 0.2, 0.3, friction=Friction(1.8, 0.55, 8e-4, 2.5e-3, smoothing=0.01))
NAMES = ("cart_mass", "friction.cart_viscous", "friction.cart_coulomb")
WEIGHTS = 1.0 / np.array([1.5e-4, 8e-4]) ** 2


def _motion(samples: int = 600):
    t = np.arange(samples) * 0.005
    force = 2.0 * np.sin(2 * np.pi * 0.7 * t) + 1.5 * np.sin(2 * np.pi * 2.1 * t + 1.0)
    s0 = np.array([0.0, np.pi, 0.0, 0.0])
    params = parameter_vector(MODEL)
    states = simulate_samples(params, 0.01, s0, force[:-1], np.diff(t), 4)
    return t, force, s0, params, states


def _finite_difference_fisher(t, force, s0, params) -> np.ndarray:
    """Fisher matrix of (s0, the NAMES) from central differences of free simulations."""
    index = [PARAMETERS.index(n) for n in NAMES]

    def readings(theta):
        p = params.copy()
        p[index] = theta[4:]
        return simulate_samples(p, 0.01, theta[:4], force[:-1], np.diff(t), 4)[:, :2]

    theta0 = np.concatenate([s0, params[index]])
    columns = []
    for j in range(theta0.size):
        d = np.zeros_like(theta0)
        d[j] = 1e-6 * max(abs(theta0[j]), 1.0)
        columns.append((readings(theta0 + d) - readings(theta0 - d)) / (2 * d[j]))
    J = np.stack(columns, axis=-1)  # (K, 2, 7)
    return np.einsum("kci,c,kcj->ij", J, WEIGHTS, J)


def test_block_covariance_matches_a_finite_difference_fisher_matrix():
    t, force, s0, params, states = _motion()
    A, B = trajectory_jacobians(params, 0.01, states, force[:-1], np.diff(t), 4)
    index = [PARAMETERS.index(n) for n in NAMES]
    expected = np.linalg.inv(_finite_difference_fisher(t, force, s0, params))[4:, 4:]
    for block in (37, 100, 10_000):
        P = parameter_rows(A, B[:, :, index], WEIGHTS, block)
        covariance = np.einsum("ikc,c,jkc->ij", P, WEIGHTS, P)
        np.testing.assert_allclose(covariance, expected, rtol=2e-4)


def test_newey_west_without_lags_is_the_sum_of_outer_products():
    rng = np.random.default_rng(0)
    influence = rng.standard_normal((3, 500))
    np.testing.assert_allclose(newey_west(influence, 0), influence @ influence.T)


def test_andrews_bandwidth_grows_with_the_residuals_correlation():
    rng = np.random.default_rng(1)
    white = rng.standard_normal((2, 4000))
    coloured = np.zeros_like(white)
    for k in range(1, white.shape[1]):
        coloured[:, k] = 0.97 * coloured[:, k - 1] + white[:, k]
    assert andrews_bandwidth(white) <= 3
    assert andrews_bandwidth(coloured) >= 60


def test_newey_west_recovers_the_variance_of_a_correlated_mean():
    """For an AR(1) series the variance of its sum is (1 + rho) / (1 - rho) times the white
    one; the HAC estimate with Andrews' bandwidth finds it within 25 %."""
    rng = np.random.default_rng(2)
    rho, K = 0.9, 20_000
    x = np.zeros((1, K))
    e = rng.standard_normal(K)
    for k in range(1, K):
        x[0, k] = rho * x[0, k - 1] + e[k]
    exact = K / (1 - rho) ** 2  # long-run variance of the sum for unit innovations
    estimate = newey_west(x, andrews_bandwidth(x))[0, 0]
    assert 0.75 < estimate / exact < 1.25
