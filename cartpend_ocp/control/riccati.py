"""Discrete-time LQR: the algebraic Riccati equation and the backward recursion.

No scipy: the discrete algebraic Riccati equation (DARE)

    P = Q + A' P A - A' P B (R + B' P B)^-1 B' P A

is solved by the structure-preserving doubling algorithm (Chu, Fan, Lin, Wang 2004), which
converges quadratically for a stabilisable, detectable pair; the time-varying gains come from
the finite-horizon recursion with that solution (or any other) as its terminal cost.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class RiccatiError(ValueError):
    """The Riccati equation has no stabilising solution the algorithm could find."""


@dataclass(frozen=True)
class LqrSolution:
    """A stationary discrete LQR.

    Attributes
    ----------
    P : (n, n) cost-to-go matrix, symmetric positive semi-definite.
    K : (m, n) gain of ``u = -K s``.
    iterations : doubling steps taken.
    residual : largest absolute entry of the DARE's residual.
    spectral_radius : largest ``|eigenvalue|`` of ``A - B K`` (below 1: stable).
    """

    P: np.ndarray
    K: np.ndarray
    iterations: int
    residual: float
    spectral_radius: float


def solve_dare(
    A: np.ndarray,
    B: np.ndarray,
    Q: np.ndarray,
    R: np.ndarray,
    *,
    tol: float = 1e-13,
    max_iter: int = 100,
) -> LqrSolution:
    """The stabilising solution of the DARE by doubling.

    Parameters
    ----------
    A : (n, n) state transition; B : (n, m) input matrix.
    Q : (n, n) state weight (symmetric, >= 0); R : (m, m) input weight (symmetric, > 0).
    tol : stop when the update of ``P`` is below ``tol`` relative to ``P``.
    max_iter : doubling steps at most (each squares the horizon: 60 reach 2^60 steps).

    Raises
    ------
    RiccatiError
        Without convergence, or when the closed loop is not stable (the pair is not
        stabilisable or not detectable).
    """
    A, B, Q, R = (np.atleast_2d(np.asarray(v, dtype=float)) for v in (A, B, Q, R))
    n = A.shape[0]
    identity = np.eye(n)
    a_k, g_k, h_k = A.copy(), B @ np.linalg.solve(R, B.T), Q.copy()
    change = np.inf
    for iteration in range(1, max_iter + 1):
        if not (np.all(np.isfinite(h_k)) and np.all(np.isfinite(a_k))):
            break
        w = identity + g_k @ h_k
        with np.errstate(over="ignore", invalid="ignore"):
            w_a = np.linalg.solve(w, a_k)  # W^-1 A_k
            w_g = np.linalg.solve(w, g_k)  # W^-1 G_k
            h_next = h_k + a_k.T @ h_k @ w_a
            g_k = g_k + a_k @ w_g @ a_k.T
            a_k = a_k @ w_a
        h_next = 0.5 * (h_next + h_next.T)
        with np.errstate(invalid="ignore"):
            change = np.max(np.abs(h_next - h_k))
        h_k = h_next
        if change <= tol * max(1.0, np.max(np.abs(h_k))):
            return _checked(A, B, Q, R, h_k, iteration)
    raise RiccatiError(
        f"DARE: no convergence in {iteration} doubling steps (change {change:.3g}): the pair is "
        "not stabilisable, or Q does not observe an unstable mode"
    )


def lqr_gain(A: np.ndarray, B: np.ndarray, P: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Gain ``K = (R + B' P B)^-1 B' P A`` (m, n) of one step with cost-to-go ``P``."""
    return np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)


def dare_residual(
    A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, P: np.ndarray
) -> np.ndarray:
    """``Q + A' P A - A' P B (R + B' P B)^-1 B' P A - P`` (n, n): zero at a solution."""
    return Q + A.T @ P @ A - A.T @ P @ B @ lqr_gain(A, B, P, R) - P


def backward_recursion(
    A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, P_terminal: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Time-varying LQR gains of ``s_{i+1} = A_i s_i + B_i u_i``.

    The cost is ``sum s_i' Q s_i + u_i' R u_i + s_N' P_terminal s_N``.

    Parameters
    ----------
    A : (N, n, n); B : (N, n, m); Q : (n, n); R : (m, m); P_terminal : (n, n).

    Returns
    -------
    K : (N, m, n) gains of ``u_i = -K_i s_i``; P : (N + 1, n, n) costs-to-go, ``P[N]``
    the terminal one.
    """
    steps, n, m = B.shape
    K = np.empty((steps, m, n))
    P = np.empty((steps + 1, n, n))
    P[steps] = P_terminal
    for i in range(steps - 1, -1, -1):
        a, b, p = A[i], B[i], P[i + 1]
        pa, pb = p @ a, p @ b
        K[i] = np.linalg.solve(R + b.T @ pb, pb.T @ a)
        p_i = Q + a.T @ pa - (a.T @ pb) @ K[i]
        P[i] = 0.5 * (p_i + p_i.T)
    return K, P


def _checked(
    A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, P: np.ndarray, iterations: int
) -> LqrSolution:
    if not np.all(np.isfinite(P)):
        raise RiccatiError(
            "DARE: the cost-to-go diverged: the pair is not stabilisable, or Q does not "
            "observe an unstable mode"
        )
    K = lqr_gain(A, B, P, R)
    radius = float(np.max(np.abs(np.linalg.eigvals(A - B @ K))))
    residual = float(np.max(np.abs(dare_residual(A, B, Q, R, P))))
    if not radius < 1.0:
        raise RiccatiError(
            f"DARE: the closed loop is not stable (spectral radius {radius:.6g}): "
            "the system is not stabilisable, or Q does not observe an unstable mode"
        )
    return LqrSolution(P=P, K=K, iterations=iterations, residual=residual, spectral_radius=radius)
