"""Mesh sequencing: the fine mesh solved from the solutions of coarser ones.

With ``ocp.coarse_meshes`` (:func:`coarse_meshes`) a solve from a warm start climbs a ladder
of meshes: the coarsest is solved from the warm start, each finer one from the collocation
polynomial of the last (interpolated onto its nodes and collocation points, the separating
lines re-fitted to it), and the scenario's own mesh last. A coarse solution already has the
shape of the optimum (the number of swings, where the obstacles are passed), so the finer
solves start near their optimum and start Ipopt's barrier parameter low
(:data:`FINER_MU_INIT`); the coarse ones stop at :data:`COARSE_TOL`. How much this saves,
and why the coarsest mesh is :data:`COARSEST`, is measured in ``benchmarks/README.md``.

A coarse solve that does not converge ends the climb: the fine mesh is then solved from the
warm start itself, as without a ladder (the coarse solves' time is still counted).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

from cartpend_ocp.nlp.transcription import Structure
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.schema import GUESS_NAMES, Scenario
from cartpend_ocp.solve.context import SolveContext
from cartpend_ocp.solve.result import Attempt, Solution
from cartpend_ocp.solve.single import converged, solve_problem

COARSEST = 50
"""Fewest intervals of an automatic coarse mesh (``ocp.coarse_meshes: auto``)."""
COARSE_TOL = 1e-4
"""Ipopt's ``tol`` on the coarse meshes (unless ``solver.tol`` is looser): their solutions are
only starts, the last digits would be recomputed on the finer mesh anyway."""
FINER_MU_INIT = 1e-3
"""Ipopt's initial barrier parameter on every mesh started from a coarser solution (unless
``solver.ipopt`` sets ``mu_init``; measured in ``benchmarks/README.md``)."""


@dataclass(frozen=True)
class Rung:
    """One coarse solve of a ladder: its mesh, solution and wall time [s]."""

    intervals: int
    solution: Solution
    seconds: float


def coarse_meshes(scenario: Scenario, guess: Trajectory | str | None = None) -> tuple[int, ...]:
    """The interval counts solved before ``ocp.intervals``, coarsest first.

    From the warm start ``guess`` (default ``ocp.warm_start``).

    ``ocp.coarse_meshes: auto``: with obstacles and a named warm start (``analytic``,
    ``pumping``, ``linear``), ``N / 2``, ``N / 4``... (rounded up) while at least
    :data:`COARSEST`, so none below N = 100. None without obstacles (Kelly's swing-up takes 13
    iterations directly, and its ladder is slower), nor from a trajectory (a previous run's
    ``trajectory.csv``, a :class:`Trajectory`): that is a start meant for the real mesh.
    Otherwise the list given.
    """
    setting = scenario.ocp.coarse_meshes
    if setting != "auto":
        return tuple(setting)
    start = scenario.ocp.warm_start if guess is None else guess
    if not scenario.obstacles.items or not (isinstance(start, str) and start in GUESS_NAMES):
        return ()
    meshes, intervals = [], scenario.ocp.intervals
    while (intervals := math.ceil(intervals / 2)) >= COARSEST:
        meshes.append(intervals)
    return tuple(reversed(meshes))


def on_mesh(scenario: Scenario, intervals: int, *, coarse: bool, from_coarser: bool) -> Scenario:
    """``scenario`` on ``intervals`` intervals with a rung's Ipopt settings."""
    ipopt = dict(scenario.solver.ipopt)
    if from_coarser:
        ipopt.setdefault("mu_init", FINER_MU_INIT)
    solver = {"ipopt": ipopt}
    if coarse:
        solver["tol"] = max(scenario.solver.tol, COARSE_TOL)
    return scenario.with_changes(ocp={"intervals": intervals}, solver=solver)


@dataclass(frozen=True)
class Climb:
    """What :func:`solve_on_ladder` did.

    Attributes
    ----------
    solution : the fine mesh's solution, its iterations, solve and build times summed over
        every rung; None when the time budget left none for it.
    rungs : the coarse solves, in order (the last one not converged if the climb broke).
    name : the warm start's name.
    fine_seconds : wall time of the fine solve alone [s].
    """

    solution: Solution | None
    rungs: tuple[Rung, ...]
    name: str
    fine_seconds: float = 0.0

    @property
    def climbed(self) -> bool:
        """True when the fine mesh started from a coarse solution."""
        return bool(self.rungs) and converged(self.rungs[-1].solution)

    def attempts(self) -> tuple[Attempt, ...]:
        """Every solve as an attempt.

        ``analytic on N=50`` (``converged`` or its status), then the fine one, ``analytic via N=50``
        (or ``analytic`` after a broken climb), each with its own iterations and wall time.
        """
        out = [_rung_attempt(self.name, rung) for rung in self.rungs]
        if self.solution is not None:
            fine = Attempt.of(self._fine_name(), self.solution, self.fine_seconds)
            own = self.solution.iterations - sum(r.solution.iterations for r in self.rungs)
            out.append(replace(fine, iterations=own))
        return tuple(out)

    def _fine_name(self) -> str:
        if not self.climbed:
            return self.name
        return f"{self.name} via N=" + ",".join(str(r.intervals) for r in self.rungs)


def solve_on_ladder(
    scenario: Scenario,
    start: Trajectory,
    name: str,
    context: SolveContext,
    *,
    meshes: tuple[int, ...] | None = None,
) -> Climb:
    """Solve ``scenario`` from ``start`` by way of ``meshes``.

    ``start`` is a warm start called ``name``; ``meshes`` default to :func:`coarse_meshes`;
    each solve is within the context's budget.
    """
    meshes = coarse_meshes(scenario) if meshes is None else meshes
    rungs = _climb(scenario, meshes, start, name, context)
    climb = Climb(None, rungs, name)
    if context.budget.exhausted:
        return climb
    fine = on_mesh(scenario, scenario.ocp.intervals, coarse=False, from_coarser=climb.climbed)
    began = time.perf_counter()
    problem = context.cache.problem(Structure.of(fine))
    first = rungs[-1].solution.trajectory if climb.climbed else start
    solution = solve_problem(problem, fine, first, name, context)
    seconds = time.perf_counter() - began
    return replace(climb, solution=_summed(solution, rungs, name), fine_seconds=seconds)


def _rung_attempt(name: str, rung: Rung) -> Attempt:
    attempt = Attempt.of(f"{name} on N={rung.intervals}", rung.solution, rung.seconds)
    return replace(attempt, status="converged") if converged(rung.solution) else attempt


def _climb(
    scenario: Scenario,
    meshes: tuple[int, ...],
    start: Trajectory,
    name: str,
    context: SolveContext,
) -> tuple[Rung, ...]:
    """The coarse solves, each from the last; stops after the first that does not converge."""
    rungs: list[Rung] = []
    for intervals in meshes:
        if context.budget.exhausted:
            break
        coarse = on_mesh(scenario, intervals, coarse=True, from_coarser=bool(rungs))
        began = time.perf_counter()
        problem = context.cache.problem(Structure.of(coarse))
        solution = solve_problem(problem, coarse, start, name, context)
        rungs.append(Rung(intervals, solution, time.perf_counter() - began))
        if not converged(solution):
            break
        start = solution.trajectory
    return tuple(rungs)


def _summed(fine: Solution, rungs: tuple[Rung, ...], name: str) -> Solution:
    """``fine`` with the rungs' iterations.

    Solve and build times added, and their Ipopt output before its own (each under a line naming its
    mesh).
    """
    if not rungs:
        return fine
    logs = [f"=== {name} on N={r.intervals} ===\n{r.solution.log}" for r in rungs]
    logs.append(f"=== {name} on N={len(fine.fractions) or '?'} ===\n{fine.log}")
    return replace(
        fine,
        iterations=fine.iterations + sum(r.solution.iterations for r in rungs),
        solve_seconds=fine.solve_seconds + sum(r.solution.solve_seconds for r in rungs),
        build_seconds=fine.build_seconds + sum(r.solution.build_seconds for r in rungs),
        log="\n".join(logs),
    )
