"""Attempts until a verified solution: warm starts, obstacle homotopy, coarse-to-fine mesh.

:func:`solve_with_continuation` runs, in order and within ``solver.time_budget``, until one
attempt ends verified:

1. the requested warm start (``ocp.warm_start`` or the ``guess`` given), by way of the
   coarse meshes of ``ocp.coarse_meshes`` (:mod:`cartpend_ocp.solve.ladder`), as every warm start;
2. the other warm starts, in the order ``analytic``, ``pumping``, ``linear``;
3. an obstacle homotopy: obstacles scaled about their centres and the clearance grown from
   nothing to their real size, each step solved from the last (the geometry and clearance
   are parameters of the one built problem, so every step reuses it), the step halved
   after a failure;
4. mesh continuation: a coarse mesh (``N / 4`` intervals) solved from each warm start in
   turn, its collocation polynomial interpolated onto the fine mesh as the guess.

Every attempt is capped by its share of the budget (``max_wall_time``, at most what is left;
:class:`~cartpend_ocp.solve.context.Budget`).
An attempt that converges but fails the dense check between the nodes is refined
(:mod:`cartpend_ocp.solve.refine`) before the next attempt is tried.

A scenario with Coulomb friction (:func:`~cartpend_ocp.solve.friction.uses_reversal_mesh`)
goes through the same attempts, each solved as :mod:`cartpend_ocp.solve.friction` plans:
every warm start's solve (and the fine solve of the mesh continuation) at larger smoothings
first, then on phases cut at the reversals instead of the bisection refinement; the homotopy
and the coarse mesh at the path's first smoothing, the homotopy's last step followed by the
later smoothings and the phases. Each attempt is recorded
(:class:`~cartpend_ocp.solve.result.Attempt`); without a verified solution the result is the
attempt closest to feasible, with its diagnosis (:mod:`cartpend_ocp.check.diagnosis`), and the
status ``infeasible`` when any attempt at the real obstacles ended with Ipopt declaring
the problem infeasible.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace

from cartpend_ocp.check.diagnosis import diagnose, violations
from cartpend_ocp.check.verification import Tolerances
from cartpend_ocp.nlp.transcription import Structure
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.schema import GUESS_NAMES, ObstacleItem, Scenario
from cartpend_ocp.solve.context import SolveContext
from cartpend_ocp.solve.friction import eased, from_eased, solve_with_friction, uses_reversal_mesh
from cartpend_ocp.solve.guess import make_guess
from cartpend_ocp.solve.ladder import coarse_meshes, solve_on_ladder
from cartpend_ocp.solve.refine import refine
from cartpend_ocp.solve.result import Attempt, Iterate, Solution
from cartpend_ocp.solve.single import converged, solve_from_neighbour, solve_problem

HOMOTOPY_STEP = 0.25
"""First step of the obstacle scale in the homotopy."""
HOMOTOPY_MIN_STEP = 1.0 / 32
"""Smallest step before the homotopy gives up."""
HOMOTOPY_START = 0.02
"""Obstacle scale of the homotopy's first solve (nearly nothing)."""
COARSE_FACTOR = 4
"""The coarse mesh of the mesh continuation has ``N / COARSE_FACTOR`` intervals."""
COARSE_MIN = 8
"""Fewest intervals of the coarse mesh."""
NEIGHBOUR_MAX_ITER = 100
"""Most Ipopt iterations of the attempt from a neighbour's iterate (a neighbour far enough
away to need more is better left to the scenario's own warm start)."""


@dataclass
class Search:
    """What one continuation has done so far: its attempts and their solutions."""

    scenario: Scenario
    context: SolveContext
    attempts: list[Attempt]
    candidates: list[Solution]
    cut_short: bool = False
    """True when the time budget ran out before every attempt was tried."""

    def record(self, name: str, solution: Solution, seconds: float, real: bool = True) -> None:
        """Keep an attempt; ``real``: solved at the real obstacles (a candidate result)."""
        self.attempts.append(Attempt.of(name, solution, seconds))
        if real and solution.trajectory is not None:
            self.candidates.append(solution)

    @property
    def out_of_time(self) -> bool:
        """True when no further attempt may start."""
        return self.context.budget.exhausted


def solve_with_continuation(
    scenario: Scenario,
    guess: Trajectory | str | None,
    context: SolveContext,
    *,
    neighbour: Iterate | None = None,
) -> Solution:
    """The first verified solution of the attempts in the module docstring, or the closest.

    The returned :class:`Solution` carries ``attempts`` (every attempt, in order) and, when
    not solved, ``diagnosis`` (ranked violated constraints of its trajectory, then hints).
    Its ``warm_start`` is ``neighbour`` when the attempt from ``neighbour`` was the one
    verified.
    """
    search = Search(scenario, context, [], [])
    unreadable = _unreadable_file(scenario, guess)
    if unreadable is not None:
        return unreadable
    if neighbour is not None:
        solution = _from_neighbour(search, neighbour)
        if solution.solved:
            return replace(solution, attempts=tuple(search.attempts))
    for attempt in _attempts(search, guess):
        if search.out_of_time:
            search.cut_short = True
            break
        solution = attempt()
        if solution is not None and solution.solved:
            return replace(solution, attempts=tuple(search.attempts))
    return _failure(search)


def attempt_from(
    scenario: Scenario,
    start: Trajectory,
    name: str,
    context: SolveContext,
    meshes: tuple[int, ...] = (),
) -> tuple[Solution | None, tuple[Attempt, ...]]:
    """One attempt alone: from ``start`` by way of ``meshes``, refined on a dense failure.

    Its solution (None when the budget left none) and its attempt records.
    """
    search = Search(scenario, context, [], [])
    return _solve(search, name, scenario, start, meshes), tuple(search.attempts)


def homotopy_alone(
    scenario: Scenario, context: SolveContext
) -> tuple[Solution | None, tuple[Attempt, ...]]:
    """The obstacle homotopy alone (attempt 3), refined on a dense failure; and its records."""
    search = Search(scenario, context, [], [])
    return _homotopy(search), tuple(search.attempts)


def _unreadable_file(scenario: Scenario, guess: Trajectory | str | None) -> Solution | None:
    """A failed solution when the warm start names a file that cannot be read, else None.

    That is bad input, not a hard problem: no fallbacks.
    """
    name = scenario.ocp.warm_start if guess is None else guess
    if isinstance(name, Trajectory) or name in GUESS_NAMES:
        return None
    try:
        make_guess(scenario, name)
    except ValueError as err:
        return Solution("failed", f"warm start {name!r} unavailable: {err}", warm_start=name)
    return None


def _attempts(search: Search, guess: Trajectory | str | None) -> Iterator[Callable[[], Solution]]:
    """The attempts in order, each a call returning its solution (or None if skipped)."""
    first = search.scenario.ocp.warm_start if guess is None else guess
    yield lambda: _warm(search, first)
    for name in GUESS_NAMES:
        if name != first:
            yield lambda name=name: _warm(search, name)
    yield lambda: _homotopy(search)
    yield lambda: _coarse_to_fine(search)


def _from_neighbour(search: Search, neighbour: Iterate) -> Solution:
    """One solve from a neighbouring run's primal-dual point.

    No refinement: a neighbour start that is not verified at once gives way to the scenario's
    own warm start.
    """
    began = time.perf_counter()
    scenario = _fewer_iterations(search.scenario, NEIGHBOUR_MAX_ITER)
    solution = solve_from_neighbour(scenario, neighbour, search.context)
    search.record("neighbour", solution, time.perf_counter() - began)
    return solution


def _fewer_iterations(scenario: Scenario, most: int) -> Scenario:
    if scenario.solver.max_iter <= most:
        return scenario
    return scenario.with_changes(solver={"max_iter": most})


def _label(guess: Trajectory | str) -> str:
    return guess.label or "trajectory" if isinstance(guess, Trajectory) else str(guess)


def _warm(search: Search, guess: Trajectory | str) -> Solution | None:
    """A solve from a warm start (by way of the coarse meshes of :mod:`cartpend_ocp.solve.ladder`).

    Refined when only the dense check fails.
    """
    name = _label(guess)
    try:
        start = make_guess(search.scenario, guess)
    except Exception as err:  # a guess that cannot be made is a failed attempt
        failed = Solution("failed", f"warm start {name!r} unavailable: {err}", warm_start=name)
        search.record(name, failed, 0.0, real=False)
        return None
    return _solve(search, name, search.scenario, start, coarse_meshes(search.scenario, guess))


def _solve(
    search: Search, name: str, scenario: Scenario, start: Trajectory, meshes: tuple[int, ...] = ()
) -> Solution | None:
    """Solve the real scenario from ``start`` by way of ``meshes`` (the ladder).

    Refine on a dense failure. With Coulomb friction: :func:`_with_friction`.
    """
    if uses_reversal_mesh(scenario):
        return _with_friction(search, name, scenario, start, meshes)
    climb = solve_on_ladder(scenario, start, name, search.context, meshes=meshes)
    search.attempts.extend(climb.attempts())
    solution = climb.solution
    if solution is None:
        return None
    if solution.trajectory is not None:
        search.candidates.append(solution)
    if converged(solution) and not solution.solved:
        return _refined(search, name, solution)
    return solution


def _with_friction(
    search: Search, name: str, scenario: Scenario, start: Trajectory, meshes: tuple[int, ...]
) -> Solution | None:
    """A plan with friction from ``start`` (:mod:`cartpend_ocp.solve.friction`)."""
    plan = solve_with_friction(scenario, start, name, search.context, meshes=meshes)
    search.attempts.extend(plan.attempts)
    search.candidates.extend(plan.candidates)
    return plan.solution


def _refined(search: Search, name: str, solution: Solution) -> Solution | None:
    """Mesh refinement of a converged solution that fails between the nodes."""
    if search.out_of_time:
        return None
    began = time.perf_counter()
    refined = refine(search.scenario, solution, search.context)
    search.record(f"{name} + refinement", refined, time.perf_counter() - began)
    return refined


def _homotopy(search: Search) -> Solution | None:
    """Grow the obstacles and the clearance from nearly nothing, each step from the last."""
    began, steps, iterations = time.perf_counter(), 0, 0
    scale, step, start = 0.0, HOMOTOPY_STEP, make_guess(search.scenario, "linear")
    current, last = HOMOTOPY_START, None
    base = eased(search.scenario)  # the scenario itself without Coulomb friction
    problem = search.context.cache.problem(Structure.of(base))
    while step >= HOMOTOPY_MIN_STEP and not search.out_of_time:
        scaled = scaled_obstacles(base, current)
        solution = solve_problem(problem, scaled, start, "homotopy", search.context)
        steps, iterations = steps + 1, iterations + solution.iterations
        if converged(solution):
            scale, start, last = current, solution.trajectory, solution
            if scale >= 1.0:
                break
            current = min(1.0, scale + step)
        else:
            step /= 2
            current = scale + step
    return _homotopy_result(search, last, scale, steps, iterations, time.perf_counter() - began)


def _homotopy_result(
    search: Search,
    last: Solution | None,
    scale: float,
    steps: int,
    iterations: int,
    seconds: float,
) -> Solution | None:
    name = f"homotopy ({steps} steps, obstacles to {scale:.0%})"
    if last is None:
        failed = Solution("failed", "homotopy: no step converged", warm_start="homotopy")
        search.attempts.append(Attempt(name, "failed", iterations, seconds, float("nan")))
        return failed
    if scale < 1.0:
        search.attempts.append(Attempt(name, "failed", iterations, seconds, float("nan")))
        return None
    solution = replace(last, iterations=iterations, warm_start="homotopy")
    if uses_reversal_mesh(search.scenario):
        return _followed(search, name, solution, seconds)
    search.record(name, solution, seconds)
    if not solution.solved:
        return _refined(search, "homotopy", solution)
    return solution


def _followed(search: Search, name: str, solution: Solution, seconds: float) -> Solution | None:
    """The homotopy's last step, at the eased smoothing, followed to the scenario's own."""
    search.record(name, replace(solution, status="converged"), seconds, real=False)
    if search.out_of_time:
        return None
    plan = from_eased(search.scenario, solution, "homotopy", search.context)
    search.attempts.extend(plan.attempts)
    search.candidates.extend(plan.candidates)
    return plan.solution


def _coarse_to_fine(search: Search) -> Solution | None:
    """Solve on a coarse mesh from each warm start; the first that converges seeds the fine."""
    ocp = search.scenario.ocp
    intervals = max(COARSE_MIN, ocp.intervals // COARSE_FACTOR)
    if intervals >= ocp.intervals:
        return None
    coarse = eased(search.scenario).with_changes(ocp={"intervals": intervals})
    problem = search.context.cache.problem(Structure.of(coarse))
    for name in GUESS_NAMES:
        if search.out_of_time:
            return None
        began = time.perf_counter()
        try:
            solution = solve_problem(
                problem, coarse, make_guess(coarse, name), name, search.context
            )
        except ValueError:
            continue
        label = f"coarse N={intervals} from {name}"
        search.record(label, solution, time.perf_counter() - began, real=False)
        if converged(solution):
            return _solve(search, f"fine from {label}", search.scenario, solution.trajectory)
    return None


def scaled_obstacles(scenario: Scenario, scale: float) -> Scenario:
    """``scenario`` with every obstacle scaled about its centre and the clearance by ``scale``."""
    items = tuple(_scaled_item(item, scale) for item in scenario.obstacles.items)
    clearance = scenario.obstacles.clearance * scale
    obstacles = scenario.obstacles.model_copy(update={"items": items, "clearance": clearance})
    return scenario.model_copy(update={"obstacles": obstacles})


def _scaled_item(item: ObstacleItem, scale: float) -> ObstacleItem:
    if item.box is not None:
        box = item.box
        spans = {k: _scaled_span(getattr(box, k), scale) for k in ("x", "y")}
        return item.model_copy(update={"box": box.model_copy(update=spans)})
    circle = item.circle.model_copy(update={"radius": item.circle.radius * scale})
    return item.model_copy(update={"circle": circle})


def _scaled_span(span: tuple[float, float], scale: float) -> tuple[float, float]:
    centre, half = 0.5 * (span[0] + span[1]), 0.5 * (span[1] - span[0])
    return (centre - scale * half, centre + scale * half)


def _failure(search: Search) -> Solution:
    """The attempt closest to feasible, with its diagnosis; ``infeasible`` if Ipopt said so."""
    attempts = tuple(search.attempts)
    if not search.candidates:
        message = "no attempt produced a trajectory: " + "; ".join(a.message for a in attempts)
        return Solution("failed", message + _budget_note(search), attempts=attempts)
    tolerances = search.context.tolerances
    best = min(search.candidates, key=lambda s: _worst(search.scenario, s, tolerances))
    said_infeasible = any(c.status == "infeasible" for c in search.candidates)
    status = "infeasible" if said_infeasible else best.status
    diagnosis = diagnose(search.scenario, best.trajectory, tolerances)
    message = (
        f"no verified solution after {len(attempts)} attempts "
        f"({', '.join(a.name + ': ' + a.status for a in attempts)}); closest: "
        f"{best.warm_start}, {best.message}"
    )
    message += _budget_note(search)
    return replace(best, status=status, message=message, diagnosis=diagnosis, attempts=attempts)


def _budget_note(search: Search) -> str:
    """Why the fallbacks were not all tried, when the time budget cut the search short."""
    if not search.cut_short:
        return ""
    budget, tried = search.context.budget, len(search.attempts)
    return (
        f"; the time budget of {budget.total:g} s (solver.time_budget) was used up after "
        f"{tried} attempt{'s' if tried != 1 else ''}, so the other fallbacks were not tried"
    )


def _worst(scenario: Scenario, solution: Solution, tolerances: Tolerances) -> float:
    """The largest violation severity of a solution's trajectory (0 when none)."""
    found = violations(scenario, solution.trajectory, tolerances)
    return max((v.severity for v in found), default=0.0)
