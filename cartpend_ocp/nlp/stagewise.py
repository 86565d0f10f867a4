"""The collocation NLP in stage-wise order, for fatrop's Riccati-based interior-point method.

fatrop (bundled with CasADi as an ``nlpsol`` plugin) factorises the KKT system of an optimal
control problem stage by stage, in time linear in the number of stages, but only for an NLP laid
out as stages: the decision vector ``w = [x_0, u_0, x_1, u_1, ..., x_N]`` and, per stage, first
the gap rows ``x_{k+1} - F(x_k, u_k)`` (the coefficient of ``x_{k+1}`` exactly one), then the
stage's other rows, which depend on ``x_k`` and ``u_k`` alone. :class:`CollocationProblem`
keeps its variables in blocks (``T``, all ``X``, all ``Xc``, all ``U``, all lines), so this
module lays the same NLP out as stages:

* the state ``x_k = (X_k, T_k)`` (5 numbers): the node state and a copy of the final time, which
  is free, carried through the stages by the gap row ``T_{k+1} - T_k``, and bounded at stage 0;
* the control ``u_k = (U_k, Xc_k, L_k)``: the force, the interval's collocation states and its
  separating lines (the obstacle variables are stage quantities);
* stage ``k``'s rows: the gaps ``X_{k+1} - Z_k D`` and ``T_{k+1} - T_k``, then the collocation
  defects, the rail rows and the clearance rows of interval ``k`` (the same interval function
  as the block NLP's, so the two NLPs have the same solutions).

:class:`StagewiseProblem` maps points, bounds and multipliers between the two layouts, so that a
solve takes and returns the block layout: a :class:`StagewiseSolver` is a drop-in for the
``nlpsol`` Function of an Ipopt :class:`~cartpend_ocp.nlp.solvers.BuiltSolver`. Derivatives are
assembled per interval as for Ipopt (:mod:`cartpend_ocp.nlp.derivatives`), in the signatures
fatrop's interface reads: ``grad_f`` the gradient alone, ``jac_g`` the rows and their Jacobian,
``hess_lag`` the Lagrangian's gradient and its whole symmetric Hessian.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import casadi as ca
import numpy as np

from cartpend_ocp.nlp.derivatives import Scatter, local_derivatives
from cartpend_ocp.nlp.jit import (
    compiled_functions,
    compiler,
    load_function,
    save_function,
    saved_solver_path,
)
from cartpend_ocp.nlp.transcription import CollocationProblem, parameter_count

STATE = 5
"""Numbers in a stage state: the node state (x, theta, dx, dtheta) and the final time T."""
FATROP_OPTIONS = ("tol", "max_iter", "mu_init", "bound_push", "bound_frac", "acceptable_iter")
"""Options of ``solver.ipopt`` that fatrop shares with Ipopt and is given; the others are
Ipopt's alone (the linear solver, output files...) and not passed (fatrop refuses them)."""
WARM_PUSHES = {"warm_start_bound_push": "bound_push", "warm_start_bound_frac": "bound_frac"}
"""A warm start's Ipopt options that fatrop takes under its own names: fatrop has no warm-start
mode and starts from the primal point alone (the multipliers are not passed on)."""
FATROP_DEFAULTS = {"mu_init": 1.0}
"""fatrop's options unless ``solver.ipopt`` sets them (measured in ``benchmarks/README.md``)."""
RETURN_STATUS = {0: "Solve_Succeeded"}
"""fatrop's return flags in Ipopt's words (for the statuses of
:mod:`cartpend_ocp.solve.single`); any other flag is ``fatrop: <flag>``."""


class StagewiseProblem:
    """A :class:`CollocationProblem` laid out as stages (see the module docstring).

    Parameters
    ----------
    base : the block NLP; the stage-wise one has the same interval equations and solutions.

    Attributes
    ----------
    base : the block NLP.
    structure : its structure.
    interval : SX Function ``(z, p, fraction) -> (rows, objective)`` of one stage, ``z`` the
        stage's ``x_k, u_k, x_{k+1}``, the rows in fatrop's order (gaps first).
    gather : (2 * STATE + controls, N) indices of each stage's ``z`` in the stage vector.
    fractions : (N,) each interval's share of the horizon.
    nlp : ``{"x", "p", "f", "g"}`` of the stage-wise NLP (MX).
    """

    def __init__(self, base: CollocationProblem) -> None:
        self.base = base
        self.structure = base.structure
        self.fractions = base.fractions
        s = self.structure
        self.controls = 1 + 4 * s.degree + s.line_rows
        self.interval = self._stage_function()
        k = np.arange(s.intervals)[None, :]
        width = STATE + self.controls
        self.gather = (width * k + np.arange(2 * STATE + self.controls)[:, None]).astype(int)
        w = ca.MX.sym("w", self.size)
        p = ca.MX.sym("p", parameter_count(s))
        rows, shares = self.interval.map(s.intervals)(
            self.local_variables(w), p, self.fractions[None, :]
        )
        self.nlp = {"x": w, "p": p, "f": ca.sum2(shares), "g": ca.vec(rows)}

    @property
    def size(self) -> int:
        """Length of the stage-wise decision vector."""
        return self.structure.intervals * (STATE + self.controls) + STATE

    @property
    def rows(self) -> int:
        """Rows of one stage: its gaps, then its own."""
        return self.interval.size1_out(0)

    def local_variables(self, w: ca.MX) -> ca.MX:
        """The stage vector gathered into (n_local, N): each stage's ``x_k, u_k, x_{k+1}``."""
        order = self.gather.ravel(order="F").tolist()
        return ca.reshape(w[order], *self.gather.shape)

    def dimensions(self) -> dict[str, Any]:
        """Fatrop's ``N``, ``nx``, ``nu``, ``ng`` of this layout."""
        N = self.structure.intervals
        own = self.rows - STATE
        return {"N": N, "nx": [STATE] * (N + 1), "nu": [self.controls] * N + [0],
                "ng": [own] * N + [0]}  # fmt: skip

    def _stage_function(self) -> ca.Function:
        """One stage's rows and objective share, from the block NLP's interval function."""
        s = self.structure
        d, lines = s.degree, s.line_rows
        z = ca.SX.sym("z", 2 * STATE + self.controls)
        p, fraction = ca.SX.sym("p", parameter_count(s)), ca.SX.sym("fraction")
        xk, T = z[:4], z[4]
        u, xc = z[5], z[6 : 6 + 4 * d]
        line = z[6 + 4 * d : 6 + 4 * d + lines]
        xnext, T_next = z[-STATE:-1], z[-1]
        rows, objective = self.base.interval(ca.vertcat(xk, xc, u, T, line, xnext), p, fraction)
        continuity = rows[4 * d : 4 * d + 4]  # Z D - x_{k+1}
        gaps = ca.vertcat(-continuity, T_next - T)
        own = ca.vertcat(rows[: 4 * d], rows[4 * d + 4 :])
        return ca.Function("stage", [z, p, fraction], [ca.vertcat(gaps, own), objective])

    # --- the maps between the layouts -------------------------------------------------------
    @cached_property
    def variable_map(self) -> np.ndarray:
        """(size,) the block-layout index of every stage-wise variable (T repeats)."""
        s = self.structure
        block = self.base.gather  # (4 + 4d + 1 + 1 + lines + 4, N): x_k, xc, u, T, lines, x_{k+1}
        d = s.degree
        xk, xc = block[:4], block[4 : 4 + 4 * d]
        u, T, line = block[4 + 4 * d], block[5 + 4 * d], block[6 + 4 * d : -4]
        stages = np.vstack([xk, T[None, :], u[None, :], xc, line])  # (STATE + controls, N)
        last = np.append(block[-4:, -1], 0)
        return np.concatenate([stages.ravel(order="F"), last]).astype(int)

    @cached_property
    def later_times(self) -> np.ndarray:
        """Indices of the final-time copies ``T_1 .. T_N`` (not ``T_0``) in the stage vector."""
        width = STATE + self.controls
        return width * np.arange(1, self.structure.intervals + 1) + 4

    @cached_property
    def row_map(self) -> tuple[np.ndarray, np.ndarray]:
        """The block row and sign (+1, -1, or 0 for a time gap) of every stage-wise row."""
        s = self.structure
        d, N = s.degree, s.intervals
        block_rows = self.base.interval.size1_out(0)
        local = np.concatenate(
            [4 * d + np.arange(4), [-1], np.arange(4 * d), np.arange(4 * d + 4, block_rows)]
        )
        sign = np.where(local < 0, 0.0, 1.0)
        sign[:4] = -1.0
        k = np.arange(N)[None, :]
        rows = np.where(local[:, None] < 0, 0, local[:, None] + block_rows * k)
        return rows.ravel(order="F"), np.tile(sign, N)

    def stage_point(self, w: np.ndarray) -> np.ndarray:
        """A block-layout vector (variables) in the stage-wise order."""
        return np.asarray(w, dtype=float).ravel()[self.variable_map]

    def block_point(self, w: np.ndarray) -> np.ndarray:
        """A stage-wise vector back in the block order (the final time from stage 0)."""
        out = np.empty(self.base.size)
        keep = np.ones(self.size, dtype=bool)
        keep[self.later_times] = False
        out[self.variable_map[keep]] = np.asarray(w, dtype=float).ravel()[keep]
        return out

    def stage_rows(self, g: np.ndarray) -> np.ndarray:
        """Block-layout row values (or multipliers) in the stage-wise order, signs applied."""
        rows, sign = self.row_map
        return np.asarray(g, dtype=float).ravel()[rows] * sign

    def block_rows(self, g: np.ndarray) -> np.ndarray:
        """Stage-wise row values (or multipliers) back in the block order, signs undone."""
        rows, sign = self.row_map
        out = np.zeros(self.base.interval.size1_out(0) * self.structure.intervals)
        used = sign != 0
        out[rows[used]] = np.asarray(g, dtype=float).ravel()[used] * sign[used]
        return out

    def arguments(self, block: dict[str, Any]) -> dict[str, Any]:
        """``nlpsol`` arguments in the block layout translated to this one.

        The copies of T after stage 0 are unbounded (their gaps tie them to ``T_0``), with a
        zero bound multiplier; the time gaps' rows are equalities to 0.
        """
        out = {k: v for k, v in block.items() if k not in ("lbg", "ubg", "lam_g0")}
        for key in ("x0", "lam_x0", "lbx", "ubx"):
            if key in block:
                out[key] = self.stage_point(block[key])
        for key, value in (("lbx", -math.inf), ("ubx", math.inf), ("lam_x0", 0.0)):
            if key in out:
                out[key][self.later_times] = value
        if "lam_g0" in block:
            out["lam_g0"] = self.stage_rows(block["lam_g0"])
        if "lbg" in block:
            rows, sign = self.row_map
            low, high = (np.asarray(block[k], dtype=float).ravel()[rows] for k in ("lbg", "ubg"))
            out["lbg"] = np.where(sign == 0, 0.0, np.where(sign < 0, -high, low))
            out["ubg"] = np.where(sign == 0, 0.0, np.where(sign < 0, -low, high))
        return out

    def results(self, result: dict[str, Any]) -> dict[str, Any]:
        """An ``nlpsol`` result of this layout translated to the block one."""
        out = dict(result)
        out["x"] = self.block_point(np.asarray(result["x"]))
        out["lam_x"] = self.block_point(np.asarray(result["lam_x"]))
        out["g"] = self.block_rows(np.asarray(result["g"]))
        out["lam_g"] = self.block_rows(np.asarray(result["lam_g"]))
        return out


def fatrop_functions(problem: StagewiseProblem) -> dict[str, ca.Function]:
    """``grad_f``, ``jac_g`` and ``hess_lag`` in fatrop's signatures, assembled per stage."""
    local = local_derivatives(problem.interval)
    w, p = problem.nlp["x"], problem.nlp["p"]
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", problem.nlp["g"].sparsity())
    z = problem.local_variables(w)
    N, fractions = problem.structure.intervals, problem.fractions[None, :]
    jac, hess = _scatters(problem, local)
    jacobian = jac(ca.vec(local["jac_nz"].map(N)(z, p, fractions)))
    lam = ca.reshape(lam_g, problem.rows, N)
    hessian = hess(ca.vec(local["hess_nz"].map(N)(z, p, lam_f, lam, fractions)))
    gradient = ca.densify(ca.gradient(problem.nlp["f"], w))
    lagrangian = lam_f * gradient + ca.mtimes(jacobian.T, lam_g)
    return {
        "grad_f": ca.Function("nlp_grad_f", [w, p], [gradient], ["x", "p"], ["grad"]),
        "jac_g": ca.Function(
            "nlp_jac_g", [w, p], [problem.nlp["g"], jacobian], ["x", "p"], ["g", "jac"]
        ),
        "hess_lag": ca.Function(
            "nlp_hess_l",
            [w, p, lam_f, lam_g],
            [ca.densify(lagrangian), hessian],
            ["x", "p", "lam_f", "lam_g"],
            ["grad", "hess"],
        ),
    }


def _scatters(problem: StagewiseProblem, local: dict) -> tuple[Scatter, Scatter]:
    """Global patterns of the Jacobian and of the whole symmetric Hessian."""
    gather, N, n = problem.gather, problem.structure.intervals, problem.size
    k = np.arange(N)[None, :]
    j_rows, j_cols = (np.array(v, dtype=int) for v in local["jac"].get_triplet())
    rows = (k * problem.rows + j_rows[:, None]).ravel("F")
    jac = Scatter.of((problem.rows * N, n), rows, gather[j_cols].ravel("F"))
    h_rows, h_cols = (np.array(v, dtype=int) for v in local["hess"].get_triplet())
    gi, gj = gather[h_rows].ravel("F"), gather[h_cols].ravel("F")
    count = h_rows.size
    source = np.arange(count * N)  # the stack's nonzeros, stage by stage
    off = gi != gj  # the mirrored entries of the strict triangle
    rows = np.concatenate([gi, gj[off]])
    cols = np.concatenate([gj, gi[off]])
    hess = _symmetric(n, rows, cols, np.concatenate([source, source[off]]))
    return jac, hess


def _symmetric(n: int, rows: np.ndarray, cols: np.ndarray, source: np.ndarray) -> Scatter:
    """A :class:`Scatter` of the local nonzeros ``source`` to the entries ``(rows, cols)``."""
    keys = cols.astype(np.int64) * n + rows
    unique, target = np.unique(keys, return_inverse=True)
    col, row = np.divmod(unique, n)
    colind = np.searchsorted(col, np.arange(n + 1))
    pattern = ca.Sparsity(n, n, colind.tolist(), row.tolist())
    return Scatter(pattern, source, target.ravel())


@dataclass(frozen=True)
class StagewiseSolver:
    """A fatrop ``nlpsol`` that takes and returns the block layout, as the Ipopt one does.

    Attributes
    ----------
    problem : the stage-wise layout.
    function : fatrop's ``nlpsol`` Function.
    """

    problem: StagewiseProblem
    function: ca.Function

    def __call__(self, **arguments: Any) -> dict[str, Any]:
        """Solve with block-layout ``nlpsol`` arguments; the result in the block layout."""
        return self.problem.results(self.function(**self.problem.arguments(arguments)))

    def stats(self) -> dict[str, Any]:
        """Fatrop's statistics, its return flag also as an Ipopt-style ``return_status``."""
        stats = dict(self.function.stats())
        flag = int(stats.get("fatrop", {}).get("return_flag", -1))
        stats["return_status"] = RETURN_STATUS.get(flag, f"fatrop: {flag}")
        return stats


def fatrop_options(ipopt: dict[str, Any]) -> dict[str, Any]:
    """The options of ``ipopt`` that fatrop shares (:data:`FATROP_OPTIONS`), quiet."""
    shared = {k: v for k, v in ipopt.items() if k in FATROP_OPTIONS}
    if ipopt.get("warm_start_init_point") == "yes":
        shared.update({WARM_PUSHES[k]: v for k, v in ipopt.items() if k in WARM_PUSHES})
    return {"print_level": 0, **FATROP_DEFAULTS, **shared}


def build_fatrop(
    base: CollocationProblem, ipopt: dict[str, Any], *, jit: bool = False
) -> tuple[StagewiseSolver, str]:
    """A fatrop solver of ``base`` in stage-wise order, and its JIT library (or ``""``).

    With ``jit`` the derivatives come from their compiled library
    (:func:`~cartpend_ocp.nlp.jit.compiled_functions`) and the built solver itself is kept on
    disk beside it, keyed by the structure and the options: CasADi's fatrop interface takes
    time quadratic in N to set up the stage structure (1.9 s at N = 400), loading the saved
    solver about a tenth of that.
    """
    problem = StagewiseProblem(base)
    options = fatrop_options(ipopt)
    library = ""
    if jit and compiler() is not None:
        functions, library = compiled_functions(problem, derive=fatrop_functions, flavour="fatrop")
        saved = saved_solver_path(problem.structure, {"fatrop": options, "library": library})
        loaded = load_function(saved)
        if loaded is not None:
            return StagewiseSolver(problem, loaded), library
    else:
        functions = fatrop_functions(problem)
    settings = {
        "structure_detection": "manual",
        **problem.dimensions(),
        "fatrop": options,
        "print_time": False,
        "error_on_fail": False,
        "cache": {f.name(): f for f in functions.values()},  # the nlpsol's own derivatives
    }
    solver = ca.nlpsol("ocp", "fatrop", problem.nlp, settings)
    if library:
        save_function(solver, saved)
    return StagewiseSolver(problem, solver), library
