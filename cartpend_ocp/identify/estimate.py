"""Output-error estimation by multiple shooting, every sample a shooting node.

The estimate is the parameters that make the model reproduce the logged positions.

The decision variables are the states ``S`` (4, K) at every sample and the estimated
parameters, scaled to about one (``value = scale * z``, ``z >= 0``). Each sample interval is
one RK4 integration of the planner's model with the logged force held
(:func:`~cartpend_ocp.identify.discrete.sample_step`, mapped over the log); the constraints
close the gaps ``S[:, k+1] - step(S[:, k], F_k)``. The measurements are linear in the nodes,
so the objective ``1/2 sum_k sum_c w_c (S[c, k] - y[c, k])^2`` has a constant Hessian: the
Gauss-Newton Hessian of the Lagrangian (the constraints' curvature left out) is that diagonal,
handed to Ipopt through ``hess_lag``. The initial velocities are estimated with the rest; an
unstable or lightly damped motion stays well-posed because the nodes are free.

Everything a log changes (readings, forces, intervals, fixed parameters, smoothing, weights,
scales) is an NLP parameter, so one built solver serves every log of its length
(:class:`ProblemCache`).
"""

from __future__ import annotations

import time
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Literal

import casadi as ca
import numpy as np

from cartpend_ocp.identify.derivatives import (
    assembled_derivatives,
    gather_indices,
    local_functions,
)
from cartpend_ocp.identify.discrete import MEASURED, PARAMETERS

Hessian = Literal["gauss-newton", "exact"]
"""The Hessian of the Lagrangian handed to Ipopt: the objective's alone (Gauss-Newton,
constant) or with the gaps' curvature (exact, per interval)."""
SOLVED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
"""Ipopt return statuses taken as converged."""
IPOPT_OPTIONS = {
    "print_level": 0,
    "sb": "yes",
    "mumps_pivot_order": 0,
    "mu_strategy": "adaptive",
}
"""Ipopt options of every fit (the project's MUMPS ordering; an adaptive barrier)."""
NLPSOL_OPTIONS = {"print_time": False}
"""CasADi's own options of the solver."""


@dataclass(frozen=True)
class Structure:
    """What fixes a built output-error NLP.

    The number of samples, which parameters are estimated, RK4 steps per sample, the
    Hessian, Ipopt's iteration cap and whether the interval functions are compiled to C.
    """

    samples: int
    estimated: tuple[str, ...]
    substeps: int
    hessian: Hessian
    max_iter: int = 200
    jit: bool = False


@dataclass(frozen=True)
class FitData:
    """The numbers one fit is solved for.

    Attributes
    ----------
    measured : (K, 2) readings of x [m] and theta [rad].
    force : (K-1,) force held on each interval [N].
    intervals : (K-1,) sample intervals [s].
    params : (8,) :data:`PARAMETERS` values; the estimated ones are the initial guess.
    smoothing : Coulomb smoothing of the estimator's model [m/s or rad/s].
    noise : (2,) noise std of x [m] and theta [rad] weighting the residuals.
    states : (K, 4) initial guess of the node states.
    """

    measured: np.ndarray
    force: np.ndarray
    intervals: np.ndarray
    params: np.ndarray
    smoothing: float
    noise: np.ndarray
    states: np.ndarray


@dataclass(frozen=True, eq=False)
class Fit:
    """A solved output-error NLP.

    Attributes
    ----------
    converged : Ipopt reached its tolerance.
    status : Ipopt's return status.
    params : (8,) parameter values, the estimated ones from the fit.
    states : (K, 4) node states.
    residuals : (K, 2) readings minus the fitted x and theta [m, rad].
    iterations : Ipopt iterations.
    seconds : solve time (without building) [s].
    max_gap : largest shooting gap left [state units].
    hessian : the Hessian of the solve that ended the fit.
    """

    converged: bool
    status: str
    params: np.ndarray
    states: np.ndarray
    residuals: np.ndarray
    iterations: int
    seconds: float
    max_gap: float
    hessian: str = "gauss-newton"


@dataclass(eq=False)
class OutputErrorProblem:
    """The built NLP of one :class:`Structure`, and its solver."""

    structure: Structure
    solver: ca.Function
    jacobian: ca.Function = field(repr=False)
    build_seconds: float = 0.0

    @property
    def estimated_index(self) -> np.ndarray:
        """Indices into :data:`PARAMETERS` of the estimated parameters."""
        return np.array([PARAMETERS.index(n) for n in self.structure.estimated], dtype=int)

    def parameters(self, data: FitData, scale: np.ndarray) -> np.ndarray:
        """The NLP parameter vector for ``data`` and parameter scales (n_est,)."""
        weight = 1.0 / np.asarray(data.noise, dtype=float) ** 2
        return np.concatenate(
            [
                np.ravel(data.measured.T, order="F"),
                data.force,
                data.intervals,
                data.params,
                [data.smoothing],
                weight,
                scale,
            ]
        )

    def solve(self, data: FitData, options: dict | None = None) -> Fit:
        """Fit ``data``; the estimated entries of ``data.params`` are the initial guess."""
        K, index = self.structure.samples, self.estimated_index
        scale = _scales(data.params[index])
        w0 = np.concatenate([np.ravel(data.states.T, order="F"), data.params[index] / scale])
        lbw, ubw = _bounds(K, self.structure.estimated)
        started = time.perf_counter()
        out = self.solver(
            x0=w0,
            p=self.parameters(data, scale),
            lbx=lbw,
            ubx=ubw,
            lbg=0.0,
            ubg=0.0,
            **(options or {}),
        )
        seconds = time.perf_counter() - started
        stats = self.solver.stats()
        w = np.asarray(out["x"]).ravel()
        states = w[: 4 * K].reshape(K, 4)
        params = np.array(data.params, dtype=float)
        params[index] = w[4 * K :] * scale
        return Fit(
            converged=stats["return_status"] in SOLVED,
            status=str(stats["return_status"]),
            params=params,
            states=states,
            residuals=data.measured - states[:, list(MEASURED)],
            iterations=int(stats["iter_count"]),
            seconds=seconds,
            max_gap=float(np.max(np.abs(np.asarray(out["g"])))) if K > 1 else 0.0,
            hessian=self.structure.hessian,
        )


def _scales(values: np.ndarray) -> np.ndarray:
    """Scale of each estimated parameter: its initial guess, or 1e-3 for a guess near zero."""
    return np.maximum(np.abs(values), 1e-3)


def _bounds(samples: int, estimated: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Bounds: nodes free, scaled parameters >= 0 (masses, lengths, gravity >= 1e-3)."""
    low = [1e-3 if not name.startswith("friction.") else 0.0 for name in estimated]
    lbw = np.concatenate([np.full(4 * samples, -np.inf), low])
    ubw = np.concatenate([np.full(4 * samples, np.inf), np.full(len(estimated), np.inf)])
    return lbw, ubw


def build_problem(structure: Structure, ipopt: dict | None = None) -> OutputErrorProblem:
    """Build the output-error NLP and its Ipopt solver (see the module docstring)."""
    started = time.perf_counter()
    K, n_est = structure.samples, len(structure.estimated)
    S, z = ca.MX.sym("S", 4, K), ca.MX.sym("z", n_est)
    parts = {
        "y": ca.MX.sym("y", 2, K),
        "F": ca.MX.sym("F", 1, K - 1),
        "h": ca.MX.sym("h", 1, K - 1),
        "fixed": ca.MX.sym("fixed", len(PARAMETERS)),
        "eps": ca.MX.sym("eps"),
        "weight": ca.MX.sym("weight", 2),
        "scale": ca.MX.sym("scale", n_est),
    }
    p = ca.veccat(*parts.values())
    parts["p"] = p
    w = ca.veccat(S, z)
    local = local_functions(structure.estimated, structure.substeps, structure.jit)
    gap = local.gap
    gather = gather_indices(K, n_est)
    u = ca.reshape(w[gather.ravel(order="F").tolist()], *gather.shape)
    args = (parts["F"], parts["h"], parts["fixed"], parts["eps"], parts["scale"])
    gaps = gap.map(K - 1, "serial")(u, *args)
    residual = (S[list(MEASURED), :] - parts["y"]) * ca.repmat(ca.sqrt(parts["weight"]), 1, K)
    nlp = {"x": w, "p": p, "f": 0.5 * ca.sumsqr(residual), "g": ca.vec(gaps)}
    exact = structure.hessian == "exact"
    ipopt_options = IPOPT_OPTIONS | {"max_iter": structure.max_iter} | (ipopt or {})
    options = NLPSOL_OPTIONS | {"ipopt": ipopt_options}
    options |= assembled_derivatives(local, w, parts, K, n_est, exact)
    solver = ca.nlpsol("output_error", "ipopt", nlp, options)
    return OutputErrorProblem(structure, solver, options["jac_g"], time.perf_counter() - started)


class ProblemCache:
    """Built problems by structure, the most recent few (building costs a second or two)."""

    def __init__(self, size: int = 4) -> None:
        self._size = size
        self._problems: OrderedDict[Structure, OutputErrorProblem] = OrderedDict()

    def get(self, structure: Structure) -> OutputErrorProblem:
        """The problem of ``structure``, built on first use."""
        if structure in self._problems:
            self._problems.move_to_end(structure)
            return self._problems[structure]
        problem = build_problem(structure)
        self._problems[structure] = problem
        while len(self._problems) > self._size:
            self._problems.popitem(last=False)
        return problem
