"""The entry points: plan a scenario (:func:`solve_scenario`).

Or ask whether it can be done at all (:func:`check_feasibility`).

:func:`solve_scenario` never raises for a solver failure: it returns a
:class:`~cartpend_ocp.solve.result.Solution` whose ``status`` is ``solved`` only when Ipopt
converged *and* the independent verification passed. It runs the attempts of
:mod:`cartpend_ocp.solve.continuation` (warm starts, obstacle homotopy, coarse mesh,
refinement) until one is verified, all within one :class:`~cartpend_ocp.solve.context.SolveContext`.
"""

from __future__ import annotations

from concurrent.futures import Executor
from dataclasses import replace
from typing import Any

from cartpend_ocp.check.verification import DEFAULT_TOLERANCES, Tolerances
from cartpend_ocp.nlp.interrupts import Interrupt, watch_interrupts
from cartpend_ocp.nlp.solvers import SolverCache
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.loading import validated
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.solve.context import SolveContext
from cartpend_ocp.solve.continuation import solve_with_continuation
from cartpend_ocp.solve.friction import solve_with_friction, uses_reversal_mesh
from cartpend_ocp.solve.guess import make_guess
from cartpend_ocp.solve.ladder import coarse_meshes, solve_on_ladder
from cartpend_ocp.solve.result import Iterate, Solution
from cartpend_ocp.solve.single import guess_name, solve_from_neighbour
from cartpend_ocp.solve.starts import solve_starts


def solve_scenario(
    scenario: Scenario | dict[str, Any],
    *,
    guess: Trajectory | str | None = None,
    tolerances: Tolerances = DEFAULT_TOLERANCES,
    feasibility: bool = False,
    continuation: bool = True,
    neighbour: Solution | Iterate | None = None,
    cache: SolverCache | None = None,
    interrupt: Interrupt | None = None,
    executor: Executor | None = None,
) -> Solution:
    """Plan the scenario's trajectory.

    Parameters
    ----------
    scenario : the task, limits, obstacles and settings (or a mapping of them).
    guess : a trajectory, ``"analytic"``, ``"pumping"``, ``"linear"`` or a
        ``trajectory.csv`` path; default: ``scenario.ocp.warm_start``. The first attempt.
    tolerances : what the verification accepts.
    feasibility : with a zero objective: can the task be done at all?
    continuation : False: only the first attempt (no fallbacks, no refinement): one Ipopt
        solve, or with ``ocp.coarse_meshes`` the ladder of :mod:`cartpend_ocp.solve.ladder`;
        with Coulomb friction the plan of :mod:`cartpend_ocp.solve.friction` from ``guess``
        (the eased solves and the phases).
    neighbour : a re-plan: the solution (or its :attr:`Solution.iterate`) of a scenario of
        the same structure that differs in its numbers (masses, limits, start and goal,
        obstacle positions...). The first attempt starts from its primal and dual values
        with Ipopt's warm-start options, a few iterations; with ``continuation`` one that is
        not verified gives way to the attempts from ``guess``.
    cache : where built solvers are kept and looked up (default: the process's shared
        cache, :func:`cartpend_ocp.nlp.solvers.shared_cache`).
    interrupt : set it (from another thread, say) to stop the solve; a Ctrl-C or SIGTERM
        sets it too (:func:`cartpend_ocp.nlp.interrupts.watch_interrupts`). The solve then
        stops at Ipopt's next iteration and raises ``KeyboardInterrupt``.
    executor : with ``solver.starts`` > 1 (and ``continuation``, no ``neighbour``), where
        the starts after the first are solved (:mod:`cartpend_ocp.solve.starts`; e.g.
        :func:`~cartpend_ocp.solve.starts.start_pool`); None: one after another here.

    Returns
    -------
    Solution
        Its ``status``, ``message``, trajectory, figures, verification and attempts.

    Raises
    ------
    ScenarioError
        For a scenario (or mapping) that does not validate, one line per problem.
    KeyboardInterrupt
        When interrupted: no fallback is tried after it.
    """
    scenario = validated(scenario)  # bad input is refused here, before CasADi sees it
    if feasibility:
        scenario = feasibility_scenario(scenario)
    if isinstance(neighbour, Solution):
        neighbour = neighbour.iterate
    with watch_interrupts(interrupt) as watched:
        context = SolveContext.start(
            scenario, cache=cache, tolerances=tolerances, interrupt=watched
        )
        return _solve(scenario, guess, context, continuation, neighbour, executor)


def _solve(
    scenario: Scenario,
    guess: Trajectory | str | None,
    context: SolveContext,
    continuation: bool,
    neighbour: Iterate | None,
    executor: Executor | None,
) -> Solution:
    """:func:`solve_scenario` of a validated scenario within ``context``."""
    if continuation and scenario.solver.starts > 1 and neighbour is None:
        return solve_starts(scenario, guess, context, executor)
    if continuation:
        return solve_with_continuation(scenario, guess, context, neighbour=neighbour)
    if neighbour is not None:
        return solve_from_neighbour(scenario, neighbour, context)
    name = guess_name(scenario, guess)
    try:
        start = make_guess(scenario, guess)
    except Exception as err:  # a guess that cannot be made is a failed solve, not a crash
        return Solution("failed", f"warm start {name!r} unavailable: {err}", warm_start=name)
    meshes = coarse_meshes(scenario, guess)
    if uses_reversal_mesh(scenario):
        plan = solve_with_friction(scenario, start, name, context, meshes=meshes)
        return replace(plan.solution, attempts=plan.attempts)
    climb = solve_on_ladder(scenario, start, name, context, meshes=meshes)
    return replace(climb.solution, attempts=climb.attempts()) if climb.rungs else climb.solution


def check_feasibility(scenario: Scenario | dict[str, Any], **options: Any) -> Solution:
    """Can the task be done at all? :func:`solve_scenario` with a zero objective.

    ``status`` is ``solved`` for a verified feasible trajectory; otherwise ``diagnosis``
    says what stays violated. ``options`` go to :func:`solve_scenario`.
    """
    return solve_scenario(scenario, feasibility=True, **options)


def feasibility_scenario(scenario: Scenario) -> Scenario:
    """``scenario`` with both objective weights zero."""
    objective = scenario.ocp.objective.model_copy(update={"effort": 0.0, "time": 0.0})
    return scenario.with_changes(ocp={"objective": objective})
