"""The DARE by doubling against known answers, and the backward recursion."""

from __future__ import annotations

import numpy as np
import pytest

from cartpend_ocp.control.riccati import (
    RiccatiError,
    backward_recursion,
    dare_residual,
    lqr_gain,
    solve_dare,
)


def double_integrator(h: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation of x'' = u over ``h`` [s]."""
    return np.array([[1.0, h], [0.0, 1.0]]), np.array([[h**2 / 2], [h]])


def test_scalar_dare_matches_its_closed_form():
    a, b, q, r = 1.3, 0.7, 2.0, 0.5  # unstable open loop
    # p solves b^2 p^2 + (r - a^2 r - q b^2) p - q r = 0, the positive root
    c = r - a**2 * r - q * b**2
    expected = (-c + np.sqrt(c**2 + 4 * b**2 * q * r)) / (2 * b**2)
    solution = solve_dare([[a]], [[b]], [[q]], [[r]])
    assert solution.P[0, 0] == pytest.approx(expected, rel=1e-12)
    assert solution.spectral_radius < 1


def test_dare_recovers_a_chosen_solution():
    """Choose P > 0, define Q from the DARE: the solver must return P."""
    A, B = double_integrator(0.1)
    P = np.array([[2.57, 1.73], [1.73, 13.45]])
    R = np.array([[0.3]])
    Q = P - A.T @ P @ A + A.T @ P @ B @ lqr_gain(A, B, P, R)
    assert np.all(np.linalg.eigvalsh(Q) > 0)  # a valid weight
    solution = solve_dare(A, B, Q, R)
    np.testing.assert_allclose(solution.P, P, rtol=1e-10)


def test_double_integrator_gain_tends_to_the_continuous_lqr():
    """As h -> 0 the discrete gain (weights Q h, R h) tends to the continuous optimum of
    x'' = u, K = [sqrt(q1/r), sqrt(q2/r + 2 sqrt(q1/r))], with an error of order h."""
    q1, q2, r = 4.0, 1.0, 0.25
    continuous = np.array([np.sqrt(q1 / r), np.sqrt(q2 / r + 2 * np.sqrt(q1 / r))])
    errors = []
    for h in (1e-2, 5e-3, 2.5e-3):
        A, B = double_integrator(h)
        K = solve_dare(A, B, np.diag([q1, q2]) * h, np.array([[r * h]])).K.ravel()
        errors.append(np.max(np.abs(K - continuous)))
    assert errors[-1] < 0.01 * np.max(continuous)
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 1.8) & (ratios < 2.2))  # first order in h


def test_dare_agrees_with_the_symplectic_eigenvector_method(reference_dare):
    """An independent solution: the stable invariant subspace of the symplectic matrix."""
    rng = np.random.default_rng(3)
    A = rng.normal(size=(4, 4))
    B = rng.normal(size=(4, 1))
    Q, R = np.diag([3.0, 1.0, 0.5, 0.2]), np.array([[0.7]])
    reference = reference_dare(A, B, Q, R)
    solution = solve_dare(A, B, Q, R)
    np.testing.assert_allclose(solution.P, reference, rtol=1e-8)
    assert solution.residual < 1e-9 * np.max(np.abs(solution.P))


def test_unstabilisable_pair_is_refused():
    A = np.diag([1.5, 0.5])
    B = np.array([[0.0], [1.0]])  # the unstable mode cannot be reached
    with pytest.raises(RiccatiError):
        solve_dare(A, B, np.eye(2), np.eye(1))


def test_backward_recursion_with_the_dare_as_terminal_cost_is_stationary():
    A, B = double_integrator(0.05)
    Q, R = np.diag([2.0, 0.5]), np.array([[0.1]])
    stationary = solve_dare(A, B, Q, R)
    K, P = backward_recursion(
        np.repeat(A[None], 30, 0), np.repeat(B[None], 30, 0), Q, R, stationary.P
    )
    np.testing.assert_allclose(K, np.broadcast_to(stationary.K, K.shape), rtol=1e-10)
    np.testing.assert_allclose(dare_residual(A, B, Q, R, P[0]), 0, atol=1e-10)


def test_backward_recursion_from_zero_converges_to_the_dare():
    A, B = double_integrator(0.05)
    Q, R = np.diag([2.0, 0.5]), np.array([[0.1]])
    K, _ = backward_recursion(
        np.repeat(A[None], 2000, 0), np.repeat(B[None], 2000, 0), Q, R, np.zeros((2, 2))
    )
    np.testing.assert_allclose(K[0], solve_dare(A, B, Q, R).K, rtol=1e-9)
    assert not np.allclose(K[-1], K[0], rtol=1e-3)  # the last step sees almost no future
