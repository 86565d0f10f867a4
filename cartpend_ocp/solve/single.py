"""Solve a scenario: build the collocation NLP, warm-start it, run Ipopt, verify the result.

:func:`solve_scenario` is the entry point; it never raises for a solver failure but returns a
:class:`Solution` whose ``status`` is ``solved`` only when Ipopt converged *and* the
independent verification (:mod:`cartpend_ocp.check.verify`) passed. It runs the attempts of
:mod:`cartpend_ocp.solve.continuation` (warm starts, obstacle homotopy, coarse mesh, refinement)
until one is verified; :func:`solve_problem` is one Ipopt run of a built problem.
:func:`check_feasibility` asks whether the task can be done at all (zero objective).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from cartpend_ocp.check.verify import DEFAULT_TOLERANCES, Tolerances, Verification, verify
from cartpend_ocp.nlp.solvers import DEFAULT_CACHE, SolverCache, log_size, read_log
from cartpend_ocp.nlp.transcription import (
    CollocationProblem,
    Structure,
    Variables,
    lagrange_basis,
    scenario_parameters,
)
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.schema import Scenario, validated
from cartpend_ocp.solve.guess import initial_variables, make_guess

DEFAULT_WALL_TIME = 120.0
"""Ipopt's ``max_wall_time`` [s] per attempt unless ``solver.ipopt`` sets it."""
CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
"""Ipopt return statuses that count as converged (before the verification)."""
STATUS_OF = {
    "Infeasible_Problem_Detected": "infeasible",
    "Maximum_Iterations_Exceeded": "max_iter",
}


@dataclass(frozen=True, eq=False)
class Solution:
    """The outcome of one solve.

    Attributes
    ----------
    status : ``solved``, ``infeasible``, ``max_iter`` or ``failed``.
    message : one line explaining the status.
    trajectory : the result on the mesh nodes, labelled ``optimal``, its ``sampler`` the
        collocation polynomial; ``None`` when no solve was attempted.
    objective : ``effort * integral F^2 dt + time * T`` [N^2 s, s weighted].
    final_time : T [s].
    iterations : Ipopt iterations.
    solve_seconds : wall time of the Ipopt call [s].
    build_seconds : time to build the NLP and the solver [s].
    stats : Ipopt's statistics (return status, timings per function...).
    verification : the independent check of ``trajectory``.
    warm_start : the guess's name.
    log : Ipopt's printed output.
    iterate : the primal-dual solution, to warm-start a neighbouring run (``iterate=``).
    attempts : every attempt of the continuation, in order.
    diagnosis : without a verified solution, the violated constraints of ``trajectory``
        ranked worst first, in words (:mod:`cartpend_ocp.check.diagnose`), then hints.
    fractions : the mesh solved on, each interval's share of ``final_time`` (N,).
    """

    status: str
    message: str
    trajectory: Trajectory | None = None
    objective: float = float("nan")
    final_time: float = float("nan")
    iterations: int = 0
    solve_seconds: float = 0.0
    build_seconds: float = 0.0
    stats: dict[str, Any] = field(default_factory=dict, repr=False)
    verification: Verification | None = None
    warm_start: str = ""
    log: str = field(default="", repr=False)
    iterate: Iterate | None = field(default=None, repr=False)
    attempts: tuple[Attempt, ...] = ()
    diagnosis: tuple[str, ...] = ()
    fractions: tuple[float, ...] = ()

    @property
    def solved(self) -> bool:
        """True for a verified, converged solve."""
        return self.status == "solved"


@dataclass(frozen=True)
class Attempt:
    """One solve attempt of the continuation.

    Attributes
    ----------
    name : what was tried (``analytic``, ``homotopy (5 steps, obstacles to 100%)``...).
    status : the attempt's status, as :attr:`Solution.status`.
    iterations : Ipopt iterations (summed over a homotopy's steps).
    seconds : wall time of the attempt [s].
    objective : its objective (nan without one).
    message : one line from the solver.
    """

    name: str
    status: str
    iterations: int
    seconds: float
    objective: float
    message: str = ""

    @classmethod
    def of(cls, name: str, solution: Solution, seconds: float) -> Attempt:
        """The record of ``solution``, an attempt called ``name`` that took ``seconds``."""
        return cls(
            name,
            solution.status,
            solution.iterations,
            seconds,
            solution.objective,
            solution.message,
        )

    def as_dict(self) -> dict[str, Any]:
        """Plain mapping of the fields."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def solve_scenario(
    scenario: Scenario,
    *,
    guess: Trajectory | str | None = None,
    tolerances: Tolerances = DEFAULT_TOLERANCES,
    feasibility: bool = False,
    continuation: bool = True,
    neighbour: Solution | Iterate | None = None,
) -> Solution:
    """Plan the scenario's trajectory.

    Parameters
    ----------
    scenario : the task, limits, obstacles and settings.
    guess : a trajectory, ``"analytic"``, ``"pumping"``, ``"linear"`` or a
        ``trajectory.csv`` path; default: ``scenario.ocp.warm_start``. The first attempt.
    tolerances : what the verification accepts.
    feasibility : with a zero objective: can the task be done at all?
    continuation : False: only the first attempt (no fallbacks, no refinement): one Ipopt
        solve, or with ``ocp.coarse_meshes`` the ladder of :mod:`cartpend_ocp.solve.ladder`.
    neighbour : a re-plan: the solution (or its :attr:`Solution.iterate`) of a scenario of
        the same structure that differs in its numbers (masses, limits, start and goal,
        obstacle positions...). The first attempt starts from its primal and dual values
        with Ipopt's warm-start options, a few iterations; with ``continuation`` one that is
        not verified gives way to the attempts from ``guess``.

    Raises
    ------
    ScenarioError
        For a scenario (or mapping) that does not validate, one line per problem.
    """
    scenario = validated(scenario)  # bad input is refused here, before CasADi sees it
    if feasibility:
        scenario = feasibility_scenario(scenario)
    if isinstance(neighbour, Solution):
        neighbour = neighbour.iterate
    if continuation:
        from cartpend_ocp.solve.continuation import solve_with_continuation

        return solve_with_continuation(scenario, guess, tolerances, neighbour=neighbour)
    if neighbour is not None:
        return solve_from_neighbour(scenario, neighbour, tolerances)
    name = _guess_name(scenario, guess)
    try:
        start = make_guess(scenario, guess)
    except Exception as err:  # a guess that cannot be made is a failed solve, not a crash
        return Solution("failed", f"warm start {name!r} unavailable: {err}", warm_start=name)
    from cartpend_ocp.solve.ladder import coarse_meshes, solve_on_ladder

    meshes = coarse_meshes(scenario, guess)
    climb = solve_on_ladder(scenario, start, name, tolerances, meshes=meshes)
    return replace(climb.solution, attempts=climb.attempts()) if climb.rungs else climb.solution


def solve_from_neighbour(
    scenario: Scenario, neighbour: Iterate, tolerances: Tolerances = DEFAULT_TOLERANCES
) -> Solution:
    """One solve of ``scenario`` from a neighbouring run's primal-dual point (``failed`` for
    a point of another size)."""
    problem = DEFAULT_CACHE.problem(Structure.of(scenario))
    if neighbour.x.size != problem.size:
        message = f"neighbour's iterate has {neighbour.x.size} variables, the NLP {problem.size}"
        return Solution("failed", message, warm_start="neighbour")
    return solve_problem(problem, scenario, None, "neighbour", tolerances, iterate=neighbour)


def check_feasibility(scenario: Scenario, **options: Any) -> Solution:
    """Can the task be done at all? :func:`solve_scenario` with a zero objective.

    ``status`` is ``solved`` for a verified feasible trajectory; otherwise ``diagnosis``
    says what stays violated. ``options`` go to :func:`solve_scenario`.
    """
    return solve_scenario(scenario, feasibility=True, **options)


def feasibility_scenario(scenario: Scenario) -> Scenario:
    """``scenario`` with both objective weights zero."""
    objective = scenario.ocp.objective.model_copy(update={"effort": 0.0, "time": 0.0})
    return scenario.with_changes(ocp={"objective": objective})


def solve_problem(
    problem: CollocationProblem,
    scenario: Scenario,
    guess: Trajectory,
    name: str = "",
    tolerances: Tolerances = DEFAULT_TOLERANCES,
    *,
    iterate: Iterate | None = None,
    cache: SolverCache = DEFAULT_CACHE,
) -> Solution:
    """Solve an already built problem for a scenario of its structure from ``guess``.

    The Ipopt solver comes from ``cache``, built on first use for the problem and options
    (``build_seconds``: 0 for a cached one, else the problem's and the solver's). With
    ``iterate`` (a neighbouring run's :attr:`Solution.iterate`) the solve starts from its
    primal and dual values, with Ipopt's warm-start options, and ``guess`` is not used.
    """
    built = time.perf_counter()
    jit = scenario.ocp.jit
    entry, cached = cache.solver(problem, _options(scenario), warm=iterate is not None, jit=jit)
    build_seconds = 0.0 if cached else problem.build_seconds + time.perf_counter() - built
    start = iterate.arguments() if iterate else {"x0": _start(problem, scenario, guess)}
    offset = log_size(entry.log_path)
    parameters = scenario_parameters(scenario)
    begin = time.perf_counter()
    result = entry.solver(p=parameters, **start, **problem.bounds(scenario))
    solve_seconds = time.perf_counter() - begin
    stats = _plain(entry.solver.stats())
    variables = problem.split(np.asarray(result["x"]).ravel())
    trajectory = optimal_trajectory(problem, variables)
    check = verify(scenario, trajectory, tolerances)
    status, message = _status(stats, check)
    return Solution(
        status=status,
        message=message,
        trajectory=trajectory,
        objective=float(problem.objective(result["x"], parameters)),  # at the returned x
        final_time=variables.T,
        iterations=int(stats.get("iter_count", 0)),
        solve_seconds=solve_seconds,
        build_seconds=build_seconds,
        stats=stats,
        verification=check,
        warm_start="neighbour" if iterate else name,
        log=read_log(entry.log_path, offset),
        iterate=Iterate.of(result),
        fractions=tuple(float(f) for f in problem.fractions),
    )


@dataclass(frozen=True, eq=False)
class Iterate:
    """A primal-dual point of the NLP: variables, bound and constraint multipliers."""

    x: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray

    @classmethod
    def of(cls, result: dict[str, Any]) -> Iterate:
        """From an ``nlpsol`` result."""
        return cls(*(np.asarray(result[k]).ravel() for k in ("x", "lam_x", "lam_g")))

    def arguments(self) -> dict[str, np.ndarray]:
        """The ``nlpsol`` arguments starting from this point."""
        return {"x0": self.x, "lam_x0": self.lam_x, "lam_g0": self.lam_g}


def _start(problem: CollocationProblem, scenario: Scenario, guess: Trajectory) -> np.ndarray:
    return initial_variables(problem, scenario, guess).vector()


def optimal_trajectory(problem: CollocationProblem, v: Variables) -> Trajectory:
    """The solution on the nodes, with the collocation polynomial as its sampler."""
    s = problem.structure
    N, d = s.intervals, s.degree
    t = problem.node_times(v.T)
    h = np.diff(t)
    taus = np.concatenate([[0.0], s.tau])
    coeffs = np.stack([np.hstack([v.X[:, [k]], v.Xc[:, k * d : (k + 1) * d]]) for k in range(N)])

    def sampler(times: np.ndarray) -> np.ndarray:
        times = np.asarray(times, dtype=float)
        k = np.clip(np.searchsorted(t, times, side="right") - 1, 0, N - 1)
        basis = lagrange_basis(taus, (times - t[k]) / h[k])  # (K, d+1)
        return np.einsum("kij,kj->ki", coeffs[k], basis)

    force = np.append(v.U, v.U[-1])
    return Trajectory(t, v.X.T, force, label="optimal", sampler=sampler)


def converged(solution: Solution) -> bool:
    """True when Ipopt converged (:data:`CONVERGED`), verified or not."""
    return str(solution.stats.get("return_status", "")) in CONVERGED


def _status(stats: dict[str, Any], check: Verification) -> tuple[str, str]:
    ipopt = str(stats.get("return_status", "unknown"))
    if ipopt in CONVERGED:
        if check.passed:
            return "solved", f"Ipopt: {ipopt}; verified (max defect {check.max_defect:.2g})"
        return "failed", f"Ipopt: {ipopt}, but verification failed: " + "; ".join(check.problems)
    return STATUS_OF.get(ipopt, "failed"), f"Ipopt: {ipopt}"


def _options(scenario: Scenario) -> dict[str, Any]:
    """Ipopt's options for the scenario (the output file is the solver cache's)."""
    ipopt = {
        "max_iter": scenario.solver.max_iter,
        "tol": scenario.solver.tol,
        "print_level": 0,
        "file_print_level": 5,
        "max_wall_time": DEFAULT_WALL_TIME,
        "honor_original_bounds": "yes",
        "sb": "yes",
    }
    ipopt.update(scenario.solver.ipopt)
    return ipopt


def _guess_name(scenario: Scenario, guess: Trajectory | str | None) -> str:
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
