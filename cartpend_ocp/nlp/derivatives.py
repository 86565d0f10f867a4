"""Exact NLP derivatives assembled from one interval's, for Ipopt.

Every row of the collocation NLP belongs to one interval and depends only on that interval's
variables ``z_k`` (:attr:`CollocationProblem.gather`); the objective is a sum of interval
shares. So the constraint Jacobian and the Hessian of the Lagrangian are sums of per-interval
blocks: differentiate the small SX interval function once (exact sparsity, expanded), map the
derivative over the mesh, and scatter the blocks' nonzeros into the global sparse pattern with
a constant index map (summing where intervals share a variable, the final time). The
objective's gradient is small and comes from plain MX AD. Building is then independent of
``N`` up to the index arithmetic, and the evaluation is the SX virtual machine's, without the
symbolic differentiation of the whole mesh that a plain ``nlpsol`` of the expanded NLP does.

:func:`derivative_functions` returns the ``grad_f``, ``jac_g`` and ``hess_lag`` Functions in the
signatures CasADi's Ipopt interface expects (``nlpsol`` options of those names). The interface
asks ``jac_g`` for the Jacobian alone (it passes no buffer for the signature's ``g`` output,
as CasADi's other solver interfaces do), but a virtual machine computes every output it has:
so ``jac_g``'s ``g`` has the rows' shape and no nonzeros, and the Jacobian is computed without
the rows (a third fewer instructions). Ipopt's constraint values come from the NLP's own ``g``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from cartpend_ocp.nlp.transcription import CollocationProblem


@dataclass(frozen=True)
class Scatter:
    """Where a stack of per-interval nonzeros goes in a global sparse matrix.

    Attributes
    ----------
    sparsity : the global pattern.
    source : indices of the local nonzeros that are used.
    target : index among the global nonzeros of each used local nonzero (repeats are summed).
    """

    sparsity: ca.Sparsity
    source: np.ndarray
    target: np.ndarray

    @classmethod
    def of(cls, shape: tuple[int, int], rows: np.ndarray, cols: np.ndarray) -> Scatter:
        """The pattern of the local entries ``(rows[i], cols[i])``."""
        source = np.arange(rows.size)
        keys = cols[source].astype(np.int64) * shape[0] + rows[source]
        unique, target = np.unique(keys, return_inverse=True)
        col, row = np.divmod(unique, shape[0])
        colind = np.searchsorted(col, np.arange(shape[1] + 1))
        pattern = ca.Sparsity(shape[0], shape[1], colind.tolist(), row.tolist())
        return cls(pattern, source, target.ravel())

    def __call__(self, local: ca.MX) -> ca.MX:
        """The global matrix from the local nonzeros ``local`` (a column)."""
        n = self.sparsity.nnz()
        if np.unique(self.target).size == self.target.size:  # a permutation
            order = np.empty(n, dtype=int)
            order[self.target] = self.source
            values = local[order.tolist()]
        else:
            ones = np.ones(self.target.size)
            size = local.size1()
            matrix = ca.DM.triplet(self.target.tolist(), self.source.tolist(), ones, n, size)
            values = ca.mtimes(matrix, local)
        return ca.sparsity_cast(values, self.sparsity)


def derivative_functions(problem: CollocationProblem) -> dict[str, ca.Function]:
    """``grad_f``, ``jac_g`` and ``hess_lag`` of the problem's NLP, assembled per interval.

    A :class:`~cartpend_ocp.nlp.phases.PhaseProblem` (a structure with ``phases``) has its
    own: :func:`_phase_derivative_functions`.
    """
    if problem.structure.phases:
        return _phase_derivative_functions(problem)
    local = local_derivatives(problem.interval)
    w, p = problem.nlp["x"], problem.nlp["p"]
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", problem.nlp["g"].sparsity())
    z = problem.local_variables(w)
    N = problem.structure.intervals
    fractions = problem.fractions[None, :]
    n_rows = problem.interval.size1_out(0)
    jac, hess = _scatters(problem, local)
    jac_nz = local["jac_nz"].map(N)(z, p, fractions)
    lam = ca.reshape(lam_g, n_rows, N)
    hess_nz = local["hess_nz"].map(N)(z, p, lam_f, lam, fractions)
    f = problem.nlp["f"]
    gradient = ca.densify(ca.gradient(f, w))  # the objective is small: plain MX AD
    jacobian = jac(ca.vec(jac_nz))
    return _functions(problem, (lam_f, lam_g), jacobian, hess(ca.vec(hess_nz)), gradient)


def _phase_derivative_functions(problem: Any) -> dict[str, ca.Function]:
    """The derivatives of a :class:`~cartpend_ocp.nlp.phases.PhaseProblem`.

    As :func:`derivative_functions`, the intervals' fractions taken from the parameters
    (after the scenario's) and each interval's phase share among its variables; the sum row
    ``sum(S) - 1`` after the intervals' rows (linear: no Hessian of its own).
    """
    local_d = local_derivatives(problem.interval)
    w, p = problem.nlp["x"], problem.nlp["p"]
    shared, local = p[: problem.shared_count], p[problem.shared_count :]
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", problem.nlp["g"].size1())
    z = problem.local_variables(w)
    N = problem.structure.intervals
    n_rows = problem.interval.size1_out(0)
    jac, hess = _scatters(problem, local_d)
    jac_nz = local_d["jac_nz"].map(N)(z, shared, local.T)
    lam = ca.reshape(lam_g[: n_rows * N], n_rows, N)
    hess_nz = local_d["hess_nz"].map(N)(z, shared, lam_f, lam, local.T)
    gradient = ca.densify(ca.gradient(problem.nlp["f"], w))
    jacobian = ca.vertcat(jac(ca.vec(jac_nz)), _sum_row(problem))
    return _functions(problem, (lam_f, lam_g), jacobian, hess(ca.vec(hess_nz)), gradient)


def _functions(
    problem: Any, multipliers: tuple[ca.MX, ca.MX], jacobian: ca.MX, hessian: ca.MX, gradient: ca.MX
) -> dict[str, ca.Function]:
    """The three Functions in the signatures CasADi's Ipopt interface expects."""
    w, p, f = problem.nlp["x"], problem.nlp["p"], problem.nlp["f"]
    lam_f, lam_g = multipliers
    n_g = problem.nlp["g"].size1()
    return {
        "grad_f": ca.Function("nlp_grad_f", [w, p], [f, gradient], ["x", "p"], ["f", "grad"]),
        "jac_g": ca.Function(
            "nlp_jac_g",
            [w, p],
            [ca.MX(n_g, 1), jacobian],  # g: unread, so no nonzeros
            ["x", "p"],
            ["g", "jac"],
        ),
        "hess_lag": ca.Function(
            "nlp_hess_l",
            [w, p, lam_f, lam_g],
            [hessian],
            ["x", "p", "lam_f", "lam_g"],
            ["hess"],
        ),
    }


def _sum_row(problem: Any) -> ca.DM:
    """The Jacobian row of ``sum(S) - 1`` of a phase problem (none with one phase)."""
    if not problem.sum_rows:
        return ca.DM(0, problem.size)
    shares = list(range(problem.base_size, problem.size))
    return ca.DM.triplet([0] * len(shares), shares, [1.0] * len(shares), 1, problem.size)


def local_derivatives(interval: ca.Function) -> dict[str, ca.Function]:
    """One interval's Jacobian, and its Lagrangian Hessian's lower triangle.

    Of the two exact Hessians, the symmetric one (``casadi.hessian``, star colouring) and the
    lower triangle of the Jacobian of the gradient (plain colouring), the one with fewer SX
    instructions is kept (which one depends on the structure).
    """
    z = ca.SX.sym("z", interval.size1_in(0))
    p = ca.SX.sym("p", interval.size1_in(1))
    fraction = ca.SX.sym("fraction")
    rows, objective = interval(z, p, fraction)
    sigma, lam = ca.SX.sym("sigma"), ca.SX.sym("lam", rows.size1())
    lagrangian = sigma * objective + ca.dot(lam, rows)
    jac = ca.jacobian(rows, z)
    hessians = (
        ca.tril(ca.hessian(lagrangian, z)[0]),
        ca.tril(ca.jacobian(ca.gradient(lagrangian, z), z, {"symmetric": False})),
    )
    inputs = [z, p, sigma, lam, fraction]
    hess = min(hessians, key=lambda h: ca.Function("h", inputs, [_nonzeros(h)]).n_instructions())
    options = {"cse": True}  # common subexpressions: 7-14 % fewer instructions
    return {
        "jac_nz": ca.Function("interval_jac", [z, p, fraction], [_nonzeros(jac)], options),
        "hess_nz": ca.Function("interval_hess", inputs, [_nonzeros(hess)], options),
        "jac": jac.sparsity(),
        "hess": hess.sparsity(),
    }


def _nonzeros(matrix: ca.SX) -> ca.SX:
    return ca.vertcat(*matrix.nonzeros()) if matrix.nnz() else ca.SX(0, 1)


def _scatters(problem: CollocationProblem, local: dict) -> tuple[Scatter, Scatter]:
    """Global patterns of the Jacobian and of the Hessian's upper triangle.

    A local lower-triangle entry ``(i, j)`` of interval ``k`` is the global entry between
    variables ``gather[i, k]`` and ``gather[j, k]``, put in the upper triangle.
    """
    gather = problem.gather  # (n_local, N)
    N, n_x = gather.shape[1], problem.size
    n_rows = problem.interval.size1_out(0)
    k = np.arange(N)[None, :]
    j_rows, j_cols = _triplet(local["jac"])
    rows = (k * n_rows + j_rows[:, None]).ravel("F")
    jac = Scatter.of((n_rows * N, n_x), rows, gather[j_cols].ravel("F"))
    h_rows, h_cols = _triplet(local["hess"])
    gi, gj = gather[h_rows].ravel("F"), gather[h_cols].ravel("F")
    hess = Scatter.of((n_x, n_x), np.minimum(gi, gj), np.maximum(gi, gj))
    return jac, hess


def _triplet(sparsity: ca.Sparsity) -> tuple[np.ndarray, np.ndarray]:
    rows, cols = sparsity.get_triplet()
    return np.array(rows, dtype=int), np.array(cols, dtype=int)
