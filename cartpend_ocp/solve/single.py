"""One Ipopt run of a built problem, verified: :func:`solve_problem`.

The solver comes from the context's cache (built on first use for the problem and Ipopt
options) and stops at the context's deadline; its result is unpacked into a trajectory whose
sampler is the collocation polynomial and checked by the independent verification
(:mod:`cartpend_ocp.check.verification`). The status is ``solved`` only when Ipopt converged *and*
the verification passed.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from cartpend_ocp.check.verification import Verification, verify
from cartpend_ocp.nlp.solvers import UNSCALED_MUMPS, log_size, read_log
from cartpend_ocp.nlp.transcription import (
    CollocationProblem,
    Structure,
    Variables,
    lagrange_basis,
    scenario_parameters,
)
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.options import log_only
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.solve.context import SolveContext
from cartpend_ocp.solve.guess import initial_variables
from cartpend_ocp.solve.result import Iterate, Solution

CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
"""Ipopt return statuses that count as converged (before the verification)."""
STATUS_OF = {
    "Infeasible_Problem_Detected": "infeasible",
    "Maximum_Iterations_Exceeded": "max_iter",
}
"""The statuses of Ipopt's other returns (all else: ``failed``)."""
MESH_MATCH = 1e-9
"""Largest difference of horizon shares for two mesh nodes to count as the same."""
OUT_OF_TIME = "User_Requested_Stop"
"""Ipopt's return when the solver's deadline stopped it."""
SOLVER_NAMES = {"ipopt": "Ipopt", "fatrop": "fatrop"}
"""How each ``solver.backend`` is named in messages."""


def solve_problem(
    problem: CollocationProblem,
    scenario: Scenario,
    guess: Trajectory | None,
    name: str,
    context: SolveContext,
    *,
    iterate: Iterate | None = None,
) -> Solution:
    """Solve an already built problem for a scenario of its structure from ``guess``.

    Parameters
    ----------
    problem : the NLP, of ``scenario``'s structure.
    scenario : the numbers (parameters and bounds) to solve it for.
    guess : the warm start; not used with ``iterate``.
    name : the warm start's name, for the result.
    context : the solver cache, the deadline (the attempt counts against the budget) and
        the tolerances.
    iterate : a neighbouring run's primal-dual point (:attr:`Solution.iterate`): the solve
        starts from its primal and dual values, with Ipopt's warm-start options.

    Returns
    -------
    Solution
        ``build_seconds`` is 0 for a cached solver, else the problem's and the solver's.
    """
    context.interrupt.check()  # one a C library swallowed before this attempt
    built = time.perf_counter()
    warm, jit, backend = iterate is not None, scenario.ocp.jit, scenario.solver.backend
    options = ipopt_options(scenario)
    entry, cached = context.cache.solver(problem, options, warm=warm, jit=jit, backend=backend)
    build_seconds = 0.0 if cached else problem.build_seconds + time.perf_counter() - built
    start = iterate.arguments() if iterate else {"x0": _start(problem, scenario, guess)}
    offset = log_size(entry.log_path)
    parameters = scenario_parameters(scenario)
    until = context.budget.deadline()
    begin = time.perf_counter()
    stop = context.budget.stop
    result = entry(
        until, context.interrupt, stop, p=parameters, **start, **problem.bounds(scenario)
    )
    solve_seconds = time.perf_counter() - begin
    stats = _plain(entry.solver.stats())
    variables = problem.split(np.asarray(result["x"]).ravel())
    trajectory = optimal_trajectory(problem, variables)
    check = verify(scenario, trajectory, context.tolerances)
    context.interrupt.check()  # CVODES turns one into an unverifiable trajectory
    stopped = context.budget.stopped
    status, message = _status(stats, check, SOLVER_NAMES[backend], stopped=stopped)
    return unpacked(
        (status, message),
        result,
        stats,
        trajectory,
        check,
        objective=float(problem.objective(result["x"], parameters)),  # at the returned x
        final_time=variables.T,
        solve_seconds=solve_seconds,
        build_seconds=build_seconds,
        warm_start="neighbour" if iterate else name,
        log=read_log(entry.log_path, offset),
        fractions=tuple(float(f) for f in problem.fractions),
    )


def unpacked(
    verdict: tuple[str, str],
    result: dict[str, Any],
    stats: dict[str, Any],
    trajectory: Trajectory,
    check: Verification,
    **figures: Any,
) -> Solution:
    """The :class:`Solution` of one Ipopt run.

    ``verdict`` its status and message, ``result`` and ``stats`` Ipopt's, ``trajectory`` the
    collocation polynomial and ``check`` its verification; ``figures`` the other fields
    (objective, final time, times, warm start, log, fractions).
    """
    status, message = verdict
    return Solution(
        status=status,
        message=message,
        trajectory=trajectory,
        iterations=int(stats.get("iter_count", 0)),
        stats=stats,
        verification=check,
        iterate=Iterate.of(result, figures.get("fractions", ())),
        **figures,
    )


def solve_from_neighbour(scenario: Scenario, neighbour: Iterate, context: SolveContext) -> Solution:
    """One solve of ``scenario`` from a neighbouring run's primal-dual point.

    On the neighbour's mesh when that refines the scenario's own (a neighbour whose solve
    was refined, :mod:`cartpend_ocp.solve.refine`), else on the scenario's own mesh;
    ``failed`` for a point of another size.
    """
    problem = context.cache.problem(neighbour_structure(scenario, neighbour.fractions))
    if neighbour.x.size != problem.size:
        message = f"neighbour's iterate has {neighbour.x.size} variables, the NLP {problem.size}"
        return Solution("failed", message, warm_start="neighbour")
    return solve_problem(problem, scenario, None, "neighbour", context, iterate=neighbour)


def neighbour_structure(scenario: Scenario, fractions: Sequence[float]) -> Structure:
    """The structure a neighbour's point on the mesh ``fractions`` is solved on.

    The scenario's own on that mesh when it has every node of the scenario's uniform mesh
    and more (it refines it, as :mod:`cartpend_ocp.solve.refine` does), else the scenario's
    own.
    """
    own = Structure.of(scenario)
    fractions = np.asarray(fractions, dtype=float)
    if fractions.size <= own.intervals:
        return own
    nodes = np.concatenate([[0.0], np.cumsum(fractions)])
    uniform = np.linspace(0.0, 1.0, own.intervals + 1)
    gaps = np.min(np.abs(uniform[:, None] - nodes[None, :]), axis=1)
    return mesh_structure(scenario, fractions) if np.all(gaps < MESH_MATCH) else own


def mesh_structure(scenario: Scenario, fractions: np.ndarray) -> Structure:
    """The scenario's structure on the mesh ``fractions`` (each interval's share, sum 1)."""
    shares = tuple(float(f) for f in fractions)
    return replace(Structure.of(scenario), intervals=len(shares), fractions=shares)


def _start(problem: CollocationProblem, scenario: Scenario, guess: Trajectory) -> np.ndarray:
    return initial_variables(problem, scenario, guess).vector()


def optimal_trajectory(problem: CollocationProblem, v: Variables) -> Trajectory:
    """The solution on the nodes, with the collocation polynomial as its sampler."""
    s = problem.structure
    N, d = s.intervals, s.degree
    t = problem.node_times(v.T)
    taus = np.concatenate([[0.0], s.tau])
    coeffs = np.stack([np.hstack([v.X[:, [k]], v.Xc[:, k * d : (k + 1) * d]]) for k in range(N)])
    force = np.append(v.U, v.U[-1])
    sampler = CollocationSampler(t, taus, coeffs)
    return Trajectory(t, v.X.T, force, label="optimal", sampler=sampler)


@dataclass(frozen=True, eq=False)
class CollocationSampler:
    """The collocation polynomial of a solution: states at any times (a picklable value).

    Attributes
    ----------
    t : (N+1,) node times [s].
    taus : (d+1,) the polynomial's points in [0, 1] (0 and the collocation points).
    coeffs : (N, 4, d+1) each interval's states at those points.
    """

    t: np.ndarray
    taus: np.ndarray
    coeffs: np.ndarray

    def __call__(self, times: np.ndarray) -> np.ndarray:
        """States (K, 4) at ``times`` (K,) [s]."""
        times = np.asarray(times, dtype=float)
        t, N = self.t, self.coeffs.shape[0]
        k = np.clip(np.searchsorted(t, times, side="right") - 1, 0, N - 1)
        basis = lagrange_basis(self.taus, (times - t[k]) / (t[k + 1] - t[k]))  # (K, d+1)
        return np.einsum("kij,kj->ki", self.coeffs[k], basis)


def converged(solution: Solution) -> bool:
    """True when Ipopt converged (:data:`CONVERGED`), verified or not."""
    return str(solution.stats.get("return_status", "")) in CONVERGED


def _status(
    stats: dict[str, Any], check: Verification, name: str = "Ipopt", *, stopped: bool = False
) -> tuple[str, str]:
    """The status and message of one solve; ``stopped``: the budget's ``stop`` ended it."""
    ipopt = str(stats.get("return_status", "unknown"))
    if ipopt in CONVERGED:
        if check.passed:
            return "solved", f"{name}: {ipopt}; verified (max defect {check.max_defect:.2g})"
        problems = "; ".join(check.problems)
        return "failed", f"{name}: {ipopt}, but verification failed: {problems}"
    if ipopt == OUT_OF_TIME:
        if stopped:  # several starts: the others' deadline (docs/method.md)
            return "failed", f"{name} was stopped: the starts' deadline passed"
        return "failed", f"{name} was stopped: the attempt's share of the time budget was used up"
    return STATUS_OF.get(ipopt, "failed"), f"{name}: {ipopt}"


def ipopt_options(scenario: Scenario) -> dict[str, Any]:
    """Ipopt's options for the scenario.

    The output file is the solver cache's, the wall time the context's deadline; nothing is
    printed on the terminal (a ``print_level`` asked for is the log's: :func:`log_only`).
    Without Coulomb friction MUMPS does not scale the KKT matrices itself
    (:data:`~cartpend_ocp.nlp.solvers.UNSCALED_MUMPS`); ``solver.ipopt`` overrides all of it.
    """
    ipopt = {
        "max_iter": scenario.solver.max_iter,
        "tol": scenario.solver.tol,
        "print_level": 0,
        "file_print_level": 5,
        "honor_original_bounds": "yes",
        "sb": "yes",
        **({} if scenario.model.friction.coulomb else UNSCALED_MUMPS),
    }
    ipopt.update(scenario.solver.ipopt)
    return log_only(ipopt)


def guess_name(scenario: Scenario, guess: Trajectory | str | None) -> str:
    """The name of the warm start ``guess`` (default: the scenario's ``ocp.warm_start``)."""
    if isinstance(guess, Trajectory):
        return guess.label or "trajectory"
    return str(scenario.ocp.warm_start if guess is None else guess)


def _plain(stats: dict[str, Any]) -> dict[str, Any]:
    """Ipopt's statistics without the per-iteration arrays' casadi types."""
    out = {}
    for key, value in stats.items():
        if isinstance(value, dict):
            out[key] = _plain(value)
        elif isinstance(value, bool | int | float | str):
            out[key] = value
        elif isinstance(value, list | tuple):
            out[key] = [float(x) if isinstance(x, int | float) else x for x in value]
    return out
