"""Robust planning by tightening: re-plan with the margins the Monte Carlo shows are missing.

Round by round: design the controller along the plan and run the Monte Carlo (the caller's
``evaluate``); where fewer than ``target`` of the runs succeed, raise the planned clearance by
the shortfall of the least clearance at the ``1 - target`` quantile (the runs that fail first),
and pull each rail end in by the shortfall of the rail margin on that side at that quantile,
each plus ``pad``; then re-plan from the previous plan (:func:`replan`). With the same seed in
every round the plants and noise are the same, so rounds differ by their plans alone.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from cartpend_ocp.control.montecarlo import MonteCarlo
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.solve.api import solve_scenario
from cartpend_ocp.solve.context import SolveContext
from cartpend_ocp.solve.refine import refine
from cartpend_ocp.solve.result import Solution
from cartpend_ocp.solve.single import converged, neighbour_structure, solve_problem

Evaluate = Callable[[Scenario, Solution], MonteCarlo]
"""``evaluate(scenario, solution) -> MonteCarlo``: gains along the solution, then the runs,
judged against the real obstacles and rail (not the tightened margins of ``scenario``)."""
Plan = Callable[[Scenario, Solution], Solution]
"""``plan(changed, previous) -> Solution``: a re-plan from a neighbouring solution."""
PAD = 1e-3
"""Added to every shortfall [m]: a 200-run quantile's sampling noise is about this large."""


@dataclass(frozen=True)
class Round:
    """One round of :func:`tighten`.

    Attributes
    ----------
    clearance : the planned clearance [m].
    rail : the planned rail ``(min, max)`` [m].
    status : the plan's status (only ``solved`` plans are evaluated).
    message : the plan's one-line explanation.
    warm_start : where the plan started from (``neighbour``, ``previous plan``, ...).
    iterations : the plan's Ipopt iterations (0 for a plan read from a run directory).
    objective : the plan's objective.
    success_rate : the closed loop's (nan when not evaluated).
    clearance_quantile : the least clearance at the ``1 - target`` quantile of the runs [m].
    rail_quantile : the rail margins (lower, upper) at that quantile [m].
    plan_seconds, evaluate_seconds : wall times [s] of the re-plan and the evaluation.
    """

    clearance: float
    rail: tuple[float, float]
    status: str
    message: str
    warm_start: str
    iterations: int
    objective: float
    success_rate: float
    clearance_quantile: float
    rail_quantile: tuple[float, float]
    plan_seconds: float
    evaluate_seconds: float

    def as_dict(self) -> dict[str, Any]:
        """Plain mapping for ``summary.json``."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


@dataclass(frozen=True, eq=False)
class Tightened:
    """The outcome of :func:`tighten`.

    Attributes
    ----------
    rounds : every round, the first being the plan as given.
    scenario, solution, monte_carlo : the last plan that was evaluated (solved), with its
        scenario and its runs.
    reached : True when its success rate reached the target.
    """

    rounds: tuple[Round, ...]
    scenario: Scenario
    solution: Solution
    monte_carlo: MonteCarlo
    reached: bool


def shortfalls(mc: MonteCarlo, target: float, pad: float) -> tuple[float, float, float]:
    """What to add to the clearance and to pull in at the rail's lower and upper ends [m].

    Each quantity's shortfall at the ``1 - target`` quantile of the closed-loop runs plus
    ``pad``, 0 where there is none.
    """
    q = 100 * (1 - target)
    clearance = np.percentile(mc.closed.clearance, q)
    rails = np.percentile(mc.closed.rail_margins, q, axis=0)
    need = [mc.success.contact - clearance, -rails[0], -rails[1]]
    return tuple(float(n + pad) if n > -pad else 0.0 for n in need)


def tighten(
    scenario: Scenario,
    solution: Solution,
    evaluate: Evaluate,
    *,
    target: float = 0.95,
    rounds: int = 5,
    pad: float = PAD,
    plan: Plan | None = None,
    clock: Callable[[], float] = time.perf_counter,
) -> Tightened:
    """Tighten the plan's margins until ``target`` of the runs succeed, or ``rounds`` end.

    Parameters
    ----------
    scenario, solution : the scenario and its verified plan: round 0.
    evaluate : gains and Monte Carlo of a plan (the same seed each round).
    target : the success rate to reach, in (0, 1].
    rounds : re-plans at most.
    pad : added to each shortfall [m], so that rounds do not creep up on the target.
    plan : how a changed scenario is re-planned (default :func:`replan`).
    clock : wall clock [s].

    Raises
    ------
    ValueError
        When the first solution is not solved (there is nothing to evaluate).
    """
    if not solution.solved:
        raise ValueError(f"tighten: the plan is not verified ({solution.status})")
    plan = plan or replan
    history, plan_seconds = [], 0.0
    best = (scenario, solution, None)
    for round_number in range(rounds + 1):
        begin = clock()
        mc = evaluate(scenario, solution) if solution.solved else None
        history.append(_round(scenario, solution, mc, target, plan_seconds, clock() - begin))
        if mc is None:
            break
        best = (scenario, solution, mc)
        if mc.rate() >= target or round_number == rounds:
            break
        scenario = tightened(scenario, shortfalls(mc, target, pad))
        begin = clock()
        solution = plan(scenario, solution)
        plan_seconds = clock() - begin
    last_scenario, last_solution, last_mc = best
    reached = last_mc.rate() >= target
    return Tightened(tuple(history), last_scenario, last_solution, last_mc, reached)


def replan(changed: Scenario, previous: Solution) -> Solution:
    """Re-plan ``changed`` from ``previous``, on ``previous``'s mesh (refined or not).

    From its primal-dual point (``solve_scenario(changed, neighbour=previous)``) or, for a
    plan read from a run directory (no point), from its trajectory on the mesh of its nodes;
    refined where it converges but does not verify; failing that, the whole continuation of
    :func:`~cartpend_ocp.solve.api.solve_scenario` from the previous trajectory.
    """
    if previous.iterate is not None:
        first = solve_scenario(changed, neighbour=previous, continuation=False)
    else:
        first = solve_on_mesh(changed, previous.trajectory)
    if first.solved:
        return first
    if converged(first):
        refined = refine(changed, first, SolveContext.start(changed))
        if refined.solved:
            return refined
    return solve_scenario(changed, guess=previous.trajectory)


def solve_on_mesh(scenario: Scenario, plan: Trajectory) -> Solution:
    """One solve of ``scenario`` warm-started from ``plan``'s trajectory.

    On the mesh of ``plan``'s nodes when that refines the scenario's own, else on the
    scenario's own.
    """
    structure = neighbour_structure(scenario, np.diff(plan.t) / plan.duration)
    context = SolveContext.start(scenario)
    problem = context.cache.problem(structure)
    return solve_problem(problem, scenario, plan, "previous plan", context)


def tightened(scenario: Scenario, needs: tuple[float, float, float]) -> Scenario:
    """``scenario`` with its clearance raised and its rail ends pulled in by ``needs`` [m]."""
    raise_by, low_in, high_in = needs
    low, high = scenario.limits.rail
    return scenario.with_changes(
        obstacles={"clearance": scenario.obstacles.clearance + raise_by},
        limits={"rail": (low + low_in, high - high_in)},
    )


def _round(
    scenario: Scenario,
    solution: Solution,
    mc: MonteCarlo | None,
    target: float,
    plan_seconds: float,
    evaluate_seconds: float,
) -> Round:
    q = 100 * (1 - target)
    if mc is None:
        rate, clearance, rails = float("nan"), float("nan"), (float("nan"), float("nan"))
    else:
        rate = mc.rate()
        clearance = float(np.percentile(mc.closed.clearance, q))
        rails = tuple(float(v) for v in np.percentile(mc.closed.rail_margins, q, axis=0))
    return Round(
        clearance=scenario.obstacles.clearance,
        rail=tuple(scenario.limits.rail),
        status=solution.status,
        message=solution.message,
        warm_start=solution.warm_start,
        iterations=solution.iterations,
        objective=solution.objective,
        success_rate=rate,
        clearance_quantile=clearance,
        rail_quantile=rails,
        plan_seconds=plan_seconds,
        evaluate_seconds=evaluate_seconds,
    )
