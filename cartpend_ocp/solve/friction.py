"""Plans with Coulomb friction: eased solves first, then a mesh that follows the reversals.

Smoothed Coulomb friction ``b tanh(v / eps)`` flips within ``eps / |dv/dt|`` (0.3-6 ms) at every
velocity reversal. On a uniform mesh of 20-50 ms intervals the collocation polynomial cannot
follow the flip: the interval defect is about ``flip h / 2`` there, falls only like ``h`` under
bisection, and every finer mesh moves the optimum's reversals again (``docs/method.md``).
:func:`solve_with_friction` does instead, from one warm start:

1. **Eased solves** (continuation in the smoothing, ``ocp.friction.smoothing_path``): the
   scenario's own ladder (:mod:`cartpend_ocp.solve.ladder`) at the path's first smoothing
   (0.1), then a primal-dual step to each later one (0.03) on the same uniform mesh and
   solver. At 0.1 the flips take 3-40 ms, which the uniform mesh nearly follows: the solve
   finds the trajectory's swings and reversals in frictionless-like iteration counts.
2. **Reversal phases** (:func:`follow_reversals`): the mesh is cut at the velocity reversals
   of that solution into phases whose shares of ``T`` are variables, the reversing joint's
   velocity pinned to 0 at each cut, the intervals graded towards the cuts
   (:mod:`cartpend_ocp.solve.phase_mesh`), and solved at the scenario's own smoothing from the
   eased solution (:mod:`cartpend_ocp.solve.phases`). The flips then sit at a node between two
   short intervals however far the optimum moves them. A round that fails the dense check is
   designed again from its own reversals with its failing intervals halved (and those of
   every earlier round), up to ``ocp.friction.rounds``.

The continuation (:mod:`cartpend_ocp.solve.continuation`) calls this for every warm start of
a scenario with Coulomb friction (:func:`uses_reversal_mesh`), and :func:`from_eased` after its
obstacle homotopy, which it runs at the eased smoothing (:func:`eased`). Scenarios without
Coulomb friction, or with ``ocp.friction.mesh: uniform``, never come here.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from cartpend_ocp.check.verification import verify
from cartpend_ocp.nlp.transcription import Structure
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.solve.context import SolveContext
from cartpend_ocp.solve.ladder import solve_on_ladder
from cartpend_ocp.solve.phase_mesh import Layout, design_phases, failed_spans
from cartpend_ocp.solve.phases import solve_on_phases
from cartpend_ocp.solve.refine import offending_intervals
from cartpend_ocp.solve.result import Attempt, Cut, FrictionRecord, Round, Solution
from cartpend_ocp.solve.single import converged, solve_problem

PHASE_MU_INIT = 1e-4
"""Ipopt's initial barrier parameter of a phase solve (it starts from a converged solution's
polynomial), unless ``solver.ipopt`` sets ``mu_init``."""
PHASE_MAX_ITER = 500
"""Most Ipopt iterations of a phase solve (unless ``solver.max_iter`` is lower): from a
converged solution they take 20-150; more means a layout that does not fit, better designed
again than pursued."""


def uses_reversal_mesh(scenario: Scenario) -> bool:
    """True for a scenario with Coulomb friction whose ``ocp.friction.mesh`` is ``reversals``."""
    return scenario.model.friction.coulomb and scenario.ocp.friction.mesh == "reversals"


def smoothing_path(scenario: Scenario) -> tuple[float, ...]:
    """The smoothings of ``ocp.friction.smoothing_path`` above the scenario's, largest first.

    Empty for a scenario that does not use the reversal mesh.
    """
    if not uses_reversal_mesh(scenario):
        return ()
    own = scenario.model.friction.smoothing
    return tuple(sorted({e for e in scenario.ocp.friction.smoothing_path if e > own}, reverse=True))


def with_smoothing(scenario: Scenario, smoothing: float) -> Scenario:
    """``scenario`` with its Coulomb smoothing set to ``smoothing`` [m/s or rad/s]."""
    friction = scenario.model.friction.model_copy(update={"smoothing": smoothing})
    return scenario.with_changes(model={"friction": friction})


def eased(scenario: Scenario) -> Scenario:
    """``scenario`` at the first smoothing of its :func:`smoothing_path` (itself without one)."""
    path = smoothing_path(scenario)
    return with_smoothing(scenario, path[0]) if path else scenario


@dataclass(frozen=True, eq=False)
class FrictionPlan:
    """What one plan with friction did.

    Attributes
    ----------
    solution : its result (``solved`` when verified at the scenario's own smoothing), with
        iterations and times summed over its solves and its :class:`FrictionRecord`; None
        when the time budget left no solve.
    attempts : every solve, as the continuation records them.
    candidates : its solutions at the scenario's own smoothing (for the closest result).
    """

    solution: Solution | None
    attempts: tuple[Attempt, ...] = ()
    candidates: tuple[Solution, ...] = ()


@dataclass
class _Progress:
    """The solves of one plan so far: ``(label, solution, smoothing)`` each, and their records."""

    scenario: Scenario
    name: str
    solves: list[tuple[str, Solution, float]]
    attempts: list[Attempt]
    rounds: list[Round]

    def add(
        self,
        label: str,
        solution: Solution,
        seconds: float,
        smoothing: float,
        *,
        phases: int = 1,
        attempts: Sequence[Attempt] | None = None,
    ) -> None:
        """Record a solve (``attempts``: its records, if not one of its own).

        One at an eased smoothing that converged is ``converged``: a step, not a result.
        """
        status = solution.status
        if smoothing != self.own and converged(solution):
            status = "converged"
        records = list(attempts or [Attempt.of(label, solution, seconds)])
        records[-1] = replace(records[-1], status=status)
        self.solves.append((label, solution, smoothing))
        self.attempts.extend(records)
        self.rounds.append(_round(label, solution, seconds, phases, status, smoothing))

    @property
    def own(self) -> float:
        """The scenario's own smoothing [m/s or rad/s]."""
        return self.scenario.model.friction.smoothing


def solve_with_friction(
    scenario: Scenario,
    start: Trajectory,
    name: str,
    context: SolveContext,
    *,
    meshes: tuple[int, ...] | None = None,
) -> FrictionPlan:
    """The eased solves from ``start`` (a warm start called ``name``), then the phases.

    ``meshes``: the ladder's coarse meshes (default
    :func:`~cartpend_ocp.solve.ladder.coarse_meshes`). See the module docstring.
    """
    easy = eased(scenario)
    smoothing = easy.model.friction.smoothing
    label = _at(name, smoothing, scenario)
    began = time.perf_counter()
    climb = solve_on_ladder(easy, start, label, context, meshes=meshes)
    progress = _Progress(scenario, name, [], [], [])
    if climb.solution is None:
        return FrictionPlan(None, climb.attempts())
    seconds = time.perf_counter() - began
    progress.add(label, climb.solution, seconds, smoothing, attempts=climb.attempts())
    return _onwards(progress, context)


def from_eased(
    scenario: Scenario, solution: Solution, name: str, context: SolveContext
) -> FrictionPlan:
    """The plan from ``solution``, converged at the :func:`eased` scenario (its first smoothing).

    The later smoothings of the path, then the phases, as :func:`solve_with_friction`
    continues after its ladder; ``solution``'s own solve is counted in the totals.
    """
    smoothing = eased(scenario).model.friction.smoothing
    seconds = solution.solve_seconds + solution.build_seconds
    first = _round(_at(name, smoothing, scenario), solution, seconds, 1, "converged", smoothing)
    progress = _Progress(scenario, name, [(name, solution, smoothing)], [], [first])
    return _onwards(progress, context)


def _onwards(progress: _Progress, context: SolveContext) -> FrictionPlan:
    """The smoothing steps after the last solve, then :func:`follow_reversals`."""
    scenario = progress.scenario
    _, current, smoothing = progress.solves[-1]
    if not converged(current) or (smoothing == progress.own and current.solved):
        return _plan(progress, None)
    for smoothing in smoothing_path(scenario)[1:]:
        if context.budget.exhausted:
            return _plan(progress, None)
        began = time.perf_counter()
        current = _smoothing_step(with_smoothing(scenario, smoothing), current, context)
        label = _at(progress.name, smoothing, scenario)
        progress.add(label, current, time.perf_counter() - began, smoothing)
        if not converged(current):
            return _plan(progress, None)
    return _plan(progress, _follow(progress, current, context))


def _smoothing_step(scenario: Scenario, previous: Solution, context: SolveContext) -> Solution:
    """``scenario`` on the uniform mesh of ``previous``, from its primal-dual point."""
    problem = context.cache.problem(Structure.of(scenario))
    return solve_problem(problem, scenario, None, "", context, iterate=previous.iterate)


def follow_reversals(
    scenario: Scenario, solution: Solution, name: str, context: SolveContext
) -> FrictionPlan:
    """The phase rounds alone, from ``solution`` (converged, at any smoothing, on any mesh).

    As :func:`solve_with_friction` ends; the result's totals are the rounds' own.
    """
    progress = _Progress(scenario, name, [], [], [])
    layout = _follow(progress, solution, context)
    return _plan(progress, layout) if progress.solves else FrictionPlan(None)


def _follow(progress: _Progress, solution: Solution, context: SolveContext) -> Layout | None:
    """Phase solves at the scenario's smoothing, until one is verified.

    Each designed from the last converged solution's reversals, the failing intervals of
    every earlier round halved, at most ``ocp.friction.rounds``; the last layout solved on.
    """
    scenario = progress.scenario
    current, caps, layout = solution, [], None
    for index in range(scenario.ocp.friction.rounds):
        if context.budget.exhausted:
            break
        tolerance, base = context.tolerances.defect, scenario.ocp.intervals
        layout = design_phases(scenario, current.trajectory, base, tolerance, caps=caps)
        began = time.perf_counter()
        found = _solve_layout(scenario, layout, current.trajectory, progress.name, context)
        label = f"{progress.name} on reversal phases ({index + 1})"
        seconds = time.perf_counter() - began
        progress.add(label, found, seconds, progress.own, phases=len(layout.counts))
        if not converged(found) or found.solved:
            break
        current = found
        marked = offending_intervals(scenario, found.trajectory, context.tolerances)
        caps += failed_spans(found.trajectory, marked)
    return layout


def _solve_layout(
    scenario: Scenario, layout: Layout, start: Trajectory, name: str, context: SolveContext
) -> Solution:
    """One solve on ``layout`` from the trajectory ``start``."""
    phased = phase_scenario(scenario, layout.intervals)
    structure = replace(Structure.of(phased), phases=layout.counts)
    problem = context.cache.problem(structure)
    return solve_on_phases(problem, layout.design, phased, start, name, context)


def phase_scenario(scenario: Scenario, intervals: int) -> Scenario:
    """``scenario`` on ``intervals`` intervals with a phase solve's Ipopt settings."""
    ipopt = dict(scenario.solver.ipopt)
    ipopt.setdefault("mu_init", PHASE_MU_INIT)
    solver = {"ipopt": ipopt, "max_iter": min(scenario.solver.max_iter, PHASE_MAX_ITER)}
    return scenario.with_changes(ocp={"intervals": intervals}, solver=solver)


# --- the plan's result ------------------------------------------------------------------------
def _plan(progress: _Progress, layout: Layout | None) -> FrictionPlan:
    """The plan's result: the last solve at the real smoothing, or the last eased one."""
    scenario = progress.scenario
    real = [s for _, s, e in progress.solves if e == progress.own and s.trajectory is not None]
    _, last_solve, smoothing = progress.solves[-1]
    last = real[-1] if real else _reverified(scenario, last_solve, smoothing)
    record = FrictionRecord(
        mesh="reversals",
        smoothing_path=smoothing_path(scenario),
        phases=layout.counts if layout else (),
        cuts=tuple(Cut(c.time, c.joint, c.layer) for c in layout.cuts) if layout else (),
        rounds=tuple(progress.rounds),
    )
    result = replace(_totalled(last, progress.solves), warm_start=progress.name, friction=record)
    candidates = (result,) if result.trajectory is not None else ()
    return FrictionPlan(result, tuple(progress.attempts), candidates)


def _reverified(scenario: Scenario, solution: Solution, smoothing: float) -> Solution:
    """An eased solution judged at the scenario's own smoothing: ``failed``, with that check."""
    if solution.trajectory is None:
        return solution
    check = verify(scenario, solution.trajectory)
    message = f"converged only at the smoothing {smoothing:g}: " + (
        "; ".join(check.problems) or "not solved at the scenario's own"
    )
    return replace(solution, status="failed", message=message, verification=check)


def _totalled(solution: Solution, solves: Sequence[tuple[str, Solution, float]]) -> Solution:
    """``solution`` with the iterations, times and logs of every solve of the plan."""
    return replace(
        solution,
        iterations=sum(s.iterations for _, s, _ in solves),
        solve_seconds=sum(s.solve_seconds for _, s, _ in solves),
        build_seconds=sum(s.build_seconds for _, s, _ in solves),
        log="\n".join(f"=== {label} ===\n{s.log}" for label, s, _ in solves),
    )


def _round(
    label: str, solution: Solution, seconds: float, phases: int, status: str, smoothing: float
) -> Round:
    check = solution.verification
    defect = float(np.max(check.interval_defects)) if check is not None else float("nan")
    return Round(
        name=label,
        smoothing=smoothing,
        intervals=len(solution.fractions),
        phases=phases,
        status=status,
        objective=solution.objective,
        max_defect=defect,
        iterations=solution.iterations,
        seconds=seconds,
    )


def _at(name: str, smoothing: float, scenario: Scenario) -> str:
    """``analytic at smoothing 0.1``; the warm start's name alone at the scenario's own."""
    if smoothing == scenario.model.friction.smoothing:
        return name
    return f"{name} at smoothing {smoothing:g}"
