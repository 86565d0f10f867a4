"""Uncertainty of an output-error fit: Gauss-Newton covariance, and a residual-robust one.

The fit's variables are every sample's state and the parameters, joined by the shooting
gaps; its covariance under white noise is ``Z (Z' H Z)^-1 Z'`` (``H`` the weighted Gauss-Newton
Hessian of the objective, ``Z`` a basis of the gaps' null space), the top-left block of the
inverse KKT matrix. It is computed condensed in blocks of :data:`BLOCK` samples: within a
block the sensitivities of each state to the block's first state and the parameters
(``A_k``, ``B_k`` of the sample steps, propagated), the blocks joined by constraints, a dense
KKT system of a few hundred rows solved with pivoting. The blocks keep the sensitivities of
an unstable motion bounded (no single 20 s propagation), and the result equals the full
problem's to rounding.

The rows ``P`` of that inverse for the parameters map each sample's weighted residual to the
estimate: their weighted outer products give the Gauss-Newton covariance, with each channel's
noise variance taken from its residuals (the "residual variance" scaling); summed with a
Bartlett window over lags (Newey-West) they give the heteroscedasticity and autocorrelation
consistent (HAC) covariance, which stays valid when the residuals are coloured by model
error. Its bandwidth follows Andrews' AR(1) plug-in rule.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cartpend_ocp.identify.discrete import MEASURED

BLOCK = 100
"""Samples per block of the covariance's linearisation (0.5 s at 200 Hz): short enough for
the sensitivities of an unstable motion to stay well conditioned within a block."""
Z95 = 1.959963984540054
"""Two-sided 95 % quantile of the standard normal distribution."""


@dataclass(frozen=True)
class Covariance:
    """Covariances of the estimated parameters (n, n) [their SI units squared].

    Attributes
    ----------
    gauss_newton : the Gauss-Newton covariance scaled by the residual variance.
    robust : the HAC (Newey-West) covariance from the samples' influences.
    bandwidth : lags of the Bartlett window of ``robust`` [samples].
    residual_scale : ``chi^2`` per degree of freedom of the fit's weighted residuals (1 when
        its weights were the inverse noise variances found).
    """

    gauss_newton: np.ndarray
    robust: np.ndarray
    bandwidth: int
    residual_scale: float

    @property
    def std(self) -> np.ndarray:
        """Standard deviations (n,) from the Gauss-Newton covariance."""
        return np.sqrt(np.diag(self.gauss_newton))

    @property
    def robust_std(self) -> np.ndarray:
        """Standard deviations (n,) from the HAC covariance."""
        return np.sqrt(np.diag(self.robust))

    @property
    def correlation(self) -> np.ndarray:
        """Correlation matrix (n, n) of the Gauss-Newton covariance."""
        return correlation(self.gauss_newton)


def correlation(covariance: np.ndarray) -> np.ndarray:
    """Correlation matrix of a covariance matrix (zero rows where the variance is zero)."""
    std = np.sqrt(np.maximum(np.diag(covariance), 0.0))
    inverse = np.divide(1.0, std, out=np.zeros_like(std), where=std > 0)
    return covariance * np.outer(inverse, inverse)


def block_sensitivities(A: np.ndarray, B: np.ndarray, block: int) -> tuple[np.ndarray, list]:
    """Sensitivities of each sample's state to its block's first state and the parameters.

    Parameters
    ----------
    A : (K-1, 4, 4) state Jacobians of the sample steps.
    B : (K-1, 4, n) parameter Jacobians of the sample steps.
    block : samples per block.

    Returns
    -------
    Z : (K, 4, 4 + n) ``d s_k / d (s_b, p)`` with ``b`` the first sample of ``k``'s block.
    ends : per block but the last, the sensitivity (4, 4 + n) of the next block's first
        state.
    """
    K, n = A.shape[0] + 1, B.shape[2]
    Z = np.empty((K, 4, 4 + n))
    ends = []
    start = np.hstack([np.eye(4), np.zeros((4, n))])
    for k in range(K):
        if k % block == 0:
            if k:
                ends.append(
                    np.hstack([A[k - 1] @ Z[k - 1, :, :4], A[k - 1] @ Z[k - 1, :, 4:] + B[k - 1]])
                )
            Z[k] = start
        else:
            Z[k, :, :4] = A[k - 1] @ Z[k - 1, :, :4]
            Z[k, :, 4:] = A[k - 1] @ Z[k - 1, :, 4:] + B[k - 1]
    return Z, ends


def parameter_rows(A: np.ndarray, B: np.ndarray, weights: np.ndarray, block: int) -> np.ndarray:
    """Rows (n, K, 2) mapping weighted readings to the parameters.

    ``P[:, k, c]`` is the linearised change of the estimate per unit of ``w_c y[k, c]``; the
    covariance under white noise is ``sum_k,c P[:, k, c] P[:, k, c]' w_c``.

    The fit is linearised in blocks of ``block`` samples: the variables are each block's first
    state and the parameters, the constraints join the blocks; the dense KKT system of that
    small problem is solved with pivoting.
    """
    n = B.shape[2]
    Z, ends = block_sensitivities(A, B, block)
    n_blocks = len(ends) + 1
    n_v, n_c = 4 * n_blocks + n, 4 * (n_blocks - 1)
    J = _reading_jacobians(Z, block, n_blocks, n)  # (K, 2, n_v)
    H = np.einsum("kci,c,kcj->ij", J, weights, J)
    G = np.zeros((n_c, n_v))
    for b, end in enumerate(ends):
        G[4 * b : 4 * b + 4, 4 * (b + 1) : 4 * (b + 2)] = np.eye(4)
        G[4 * b : 4 * b + 4, 4 * b : 4 * b + 4] -= end[:, :4]
        G[4 * b : 4 * b + 4, 4 * n_blocks :] -= end[:, 4:]
    kkt = np.block([[H, G.T], [G, np.zeros((n_c, n_c))]])
    rhs = np.zeros((n_v + n_c, n))
    rhs[4 * n_blocks + np.arange(n), np.arange(n)] = 1.0
    rows = np.linalg.solve(kkt, rhs)[:n_v].T  # (n, n_v): the inverse is symmetric
    return np.einsum("iv,kcv->ikc", rows, J)


def _reading_jacobians(Z: np.ndarray, block: int, n_blocks: int, n: int) -> np.ndarray:
    """``d y_k / d v`` (K, 2, 4 n_blocks + n), ``v`` the blocks' first states and parameters."""
    K = Z.shape[0]
    J = np.zeros((K, 2, 4 * n_blocks + n))
    k = np.arange(K)
    b = k // block
    measured = Z[:, list(MEASURED), :]
    for i in range(4):
        J[k, :, 4 * b + i] = measured[:, :, i]
    J[:, :, 4 * n_blocks :] = measured[:, :, 4:]
    return J


def covariance(
    A: np.ndarray,
    B: np.ndarray,
    residuals: np.ndarray,
    weights: np.ndarray,
    block: int = BLOCK,
) -> Covariance:
    """Covariance of the estimated parameters of a fit.

    Parameters
    ----------
    A : (K-1, 4, 4) and
    B : (K-1, 4, n) the Jacobians of the sample steps at the solution with respect to the
        state and to the estimated parameters [their SI units].
    residuals : (K, 2) readings minus fitted x, theta [m, rad].
    weights : (2,) the weights ``w_c`` the fit gave the squared residuals of x and theta.
    block : samples per block of the linearisation (:func:`parameter_rows`).

    The noise variance of each channel is taken from the residuals (``sigma_c^2``, degrees of
    freedom shared out); with the fit's weights ``P`` the Gauss-Newton covariance is
    ``sum_k,c P[:, k, c] P[:, k, c]' w_c^2 sigma_c^2``, which is ``(J' W J)^-1`` scaled by the
    residual variance when ``w_c = 1 / sigma_c^2`` and stays right (a sandwich) otherwise.
    """
    samples, n = residuals.shape[0], B.shape[2]
    weights = np.asarray(weights, dtype=float)
    P = parameter_rows(A, B, weights, block)
    dof = 2 * samples - (4 + n)
    variance = np.sum(residuals**2, axis=0) / (0.5 * dof)
    gauss_newton = np.einsum("ikc,c,jkc->ij", P, weights**2 * variance, P)
    residual_scale = float(np.sum(residuals**2 * weights)) / dof
    influence = np.einsum("ikc,kc->ik", P, residuals * weights)
    bandwidth = andrews_bandwidth(influence)
    return Covariance(
        gauss_newton=gauss_newton,
        robust=newey_west(influence, bandwidth),
        bandwidth=bandwidth,
        residual_scale=residual_scale,
    )


def newey_west(influence: np.ndarray, bandwidth: int) -> np.ndarray:
    """``sum_l (1 - |l| / (L+1)) sum_k a_k a_{k+l}'`` for influences (n, K), Bartlett window."""
    n, K = influence.shape
    total = influence @ influence.T
    for lag in range(1, min(bandwidth, K - 1) + 1):
        cross = influence[:, lag:] @ influence[:, :-lag].T
        total += (1.0 - lag / (bandwidth + 1)) * (cross + cross.T)
    return total


def andrews_bandwidth(influence: np.ndarray) -> int:
    """Andrews' (1991) AR(1) plug-in bandwidth of the Bartlett window for the series (n, K)."""
    n, K = influence.shape
    x = influence / np.maximum(np.std(influence, axis=1, keepdims=True), 1e-300)
    rho = np.clip(
        np.sum(x[:, 1:] * x[:, :-1], axis=1) / np.sum(x[:, :-1] ** 2, axis=1), -0.99, 0.99
    )
    alpha = np.mean(4 * rho**2 / ((1 - rho) ** 2 * (1 + rho) ** 2))
    return int(min(np.ceil(1.1447 * (alpha * K) ** (1 / 3)), K // 4))


def interval95(value: float, std: float) -> tuple[float, float]:
    """The normal 95 % interval ``value -/+ 1.96 std``."""
    return value - Z95 * std, value + Z95 * std
