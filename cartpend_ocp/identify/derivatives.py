"""Derivatives of the output-error NLP assembled from one sample interval's.

The gap of interval ``k``, ``S[:, k+1] - step(S[:, k], F_k, h_k, params(z))``, depends only on
its local variables ``u_k = (S[:, k], S[:, k+1], z)``. Its Jacobian (4 x n_local) and the
Hessian of ``lam_k . gap_k`` are differentiated once in SX, mapped over the log and scattered
into the global sparse matrices by a constant index map
(:class:`~cartpend_ocp.nlp.derivatives.Scatter`, summing where intervals share ``z``), as the
planner's collocation NLP does. The objective is a weighted sum of squares of the measured node
states: its gradient is linear and its Hessian a constant diagonal.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from cartpend_ocp.identify.compiled import compiled
from cartpend_ocp.identify.discrete import MEASURED, PARAMETERS, sample_step
from cartpend_ocp.nlp.derivatives import Scatter


def gather_indices(samples: int, n_est: int) -> np.ndarray:
    """(8 + n_est, K-1) indices in ``w = (vec(S), z)`` of each interval's local variables."""
    k = np.arange(samples - 1)[None, :]
    nodes = 4 * k + np.arange(8)[:, None]  # S[:, k] then S[:, k+1]
    z = np.repeat(4 * samples + np.arange(n_est)[:, None], samples - 1, axis=1)
    return np.vstack([nodes, z])


def parameter_expression(
    estimated: tuple[str, ...], fixed: ca.SX | ca.MX, values: ca.SX | ca.MX
) -> ca.SX | ca.MX:
    """The (8,) parameter vector: estimated entries from ``values``, the others ``fixed``."""
    entries = [fixed[i] for i in range(len(PARAMETERS))]
    for j, name in enumerate(estimated):
        entries[PARAMETERS.index(name)] = values[j]
    return ca.vertcat(*entries)


def local_gap(estimated: tuple[str, ...], substeps: int) -> ca.Function:
    """``gap(u[8+n], F, h, fixed[8], eps, scale[n]) -> gap[4]`` of one interval (SX)."""
    n = len(estimated)
    u, force, h = ca.SX.sym("u", 8 + n), ca.SX.sym("F"), ca.SX.sym("h")
    fixed, eps, scale = ca.SX.sym("fixed", len(PARAMETERS)), ca.SX.sym("eps"), ca.SX.sym("scale", n)
    params = parameter_expression(estimated, fixed, u[8:] * scale)
    gap = u[4:8] - sample_step(substeps)(u[:4], force, h, params, eps)
    return ca.Function("gap", [u, force, h, fixed, eps, scale], [gap], {"cse": True})


@lru_cache(maxsize=8)
def local_functions(estimated: tuple[str, ...], substeps: int, jit: bool) -> LocalFunctions:
    """One interval's gap, Jacobian and Lagrangian Hessian.

    With ``jit`` the Jacobian and the Hessian are compiled to C once per machine and loaded
    from their library after (:func:`~cartpend_ocp.identify.compiled.compiled`); without a
    C compiler they stay CasADi's. The gap stays SX (CasADi differentiates it for the
    multipliers).
    """
    gap = local_gap(estimated, substeps)
    jacobian, jacobian_sparsity = _local_jacobian(gap)
    hessian, hessian_sparsity = _local_hessian(gap)
    if jit:
        found = compiled("interval", (estimated, substeps), lambda: [jacobian, hessian])
        jacobian, hessian = found or (jacobian, hessian)
    return LocalFunctions(gap, jacobian, hessian, jacobian_sparsity, hessian_sparsity)


@dataclass(frozen=True, eq=False)
class LocalFunctions:
    """One interval's functions (see :func:`local_functions`) and the local sparsities."""

    gap: ca.Function
    jacobian: ca.Function
    hessian: ca.Function
    jacobian_sparsity: ca.Sparsity
    hessian_sparsity: ca.Sparsity


def assembled_derivatives(
    local: LocalFunctions,
    w: ca.MX,
    p_parts: dict[str, ca.MX],
    samples: int,
    n_est: int,
    exact: bool,
) -> dict[str, ca.Function]:
    """``jac_g`` and ``hess_lag`` Functions (CasADi's Ipopt signatures) of the fit's NLP.

    Its constraints are the local gap over every interval, its objective
    ``1/2 sum w_c (S[c, k] - y[c, k])^2``; ``exact`` adds the gaps' curvature to the
    Hessian, else it is the Gauss-Newton one.
    """
    gather = gather_indices(samples, n_est)
    n_local, N = gather.shape
    u = ca.reshape(w[gather.ravel(order="F").tolist()], n_local, N)
    args = (p_parts["F"], p_parts["h"], p_parts["fixed"], p_parts["eps"], p_parts["scale"])
    jac_local = local.jacobian
    jac_scatter = _jacobian_scatter(local.jacobian_sparsity, gather, w.numel())
    jac_nz = jac_local.map(N, "serial")(u, *args)
    p = p_parts["p"]
    jac_g = ca.Function(
        "nlp_jac_g",
        [w, p],
        [ca.MX(4 * N, 1), jac_scatter(ca.vec(jac_nz))],
        ["x", "p"],
        ["g", "jac"],
    )
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", 4 * N)
    objective = _objective_hessian(samples, w.numel(), lam_f, p_parts["weight"])
    hessian = objective
    if exact:
        scatter = _hessian_scatter(local.hessian_sparsity, gather, w.numel())
        hess_nz = local.hessian.map(N, "serial")(u, *args, ca.reshape(lam_g, 4, N))
        hessian = objective + scatter(ca.vec(hess_nz))
    hess_lag = ca.Function(
        "nlp_hess_l", [w, p, lam_f, lam_g], [hessian], ["x", "p", "lam_f", "lam_g"], ["hess"]
    )
    return {"jac_g": jac_g, "hess_lag": hess_lag}


def _local_jacobian(gap: ca.Function) -> tuple[ca.Function, ca.Sparsity]:
    inputs = [ca.SX.sym(gap.name_in(i), gap.sparsity_in(i)) for i in range(gap.n_in())]
    jac = ca.jacobian(gap(*inputs), inputs[0])
    return ca.Function("gap_jac", inputs, [_nonzeros(jac)], {"cse": True}), jac.sparsity()


def _local_hessian(gap: ca.Function) -> tuple[ca.Function, ca.Sparsity]:
    inputs = [ca.SX.sym(gap.name_in(i), gap.sparsity_in(i)) for i in range(gap.n_in())]
    lam = ca.SX.sym("lam", 4)
    hess = ca.tril(ca.hessian(ca.dot(lam, gap(*inputs)), inputs[0])[0])
    return ca.Function(
        "gap_hess", [*inputs, lam], [_nonzeros(hess)], {"cse": True}
    ), hess.sparsity()


def _jacobian_scatter(local: ca.Sparsity, gather: np.ndarray, n_w: int) -> Scatter:
    N = gather.shape[1]
    rows, cols = (np.array(v, dtype=int) for v in local.get_triplet())
    k = np.arange(N)[None, :]
    global_rows = (4 * k + rows[:, None]).ravel("F")
    return Scatter.of((4 * N, n_w), global_rows, gather[cols].ravel("F"))


def _hessian_scatter(local: ca.Sparsity, gather: np.ndarray, n_w: int) -> Scatter:
    rows, cols = (np.array(v, dtype=int) for v in local.get_triplet())
    gi, gj = gather[rows].ravel("F"), gather[cols].ravel("F")
    return Scatter.of((n_w, n_w), np.minimum(gi, gj), np.maximum(gi, gj))


def _objective_hessian(samples: int, n_w: int, lam_f: ca.MX, weight: ca.MX) -> ca.MX:
    """``lam_f`` times the weights on the measured node states' diagonal entries (n_w, n_w)."""
    rows = (4 * np.arange(samples)[:, None] + np.array(MEASURED)[None, :]).ravel()
    pattern = ca.Sparsity.triplet(n_w, n_w, rows.tolist(), rows.tolist())
    return ca.sparsity_cast(lam_f * ca.repmat(weight, samples, 1), pattern)


def _nonzeros(matrix: ca.SX) -> ca.SX:
    return ca.vertcat(*matrix.nonzeros()) if matrix.nnz() else ca.SX(0, 1)
