"""The explorer's state and its one step: change some numbers, re-plan from the previous plan.

An :class:`ExploreState` holds the scenario as last asked for, the last verified plan (and the
scenario it solves), the analytic trajectory beside it, the closed-loop funnel of the plan,
the record of every step, and the :class:`~cartpend_ocp.nlp.solvers.SolverCache` the re-plans
share. :func:`replan` is the step: it makes the changed scenario (:func:`.knobs.changed`),
solves it from the previous plan's primal-dual point (``solve_scenario(changed,
neighbour=plan, cache=cache)``), and returns a new state. A re-plan that is verified becomes
the plan; one that is not leaves the last good plan in place, and its :class:`Step` says why
(the diagnosis: what stays violated, where and by how much). Numbers a scenario cannot have
are refused before any solving, and the scenario stays as it was.

Only numbers change between steps, so every re-plan runs on solvers the cache has already
built (the structure, the Ipopt options and the warm-start flag are the same): a step builds
a solver only the first time it needs one (the first start from a previous plan; a fallback
on a mesh not solved before), never the same one twice.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

from cartpend_ocp.check.diagnosis import diagnose
from cartpend_ocp.explore.funnel import Funnel, funnel_of
from cartpend_ocp.explore.knobs import changed
from cartpend_ocp.nlp.solvers import SolverCache
from cartpend_ocp.scenario.errors import ScenarioError
from cartpend_ocp.scenario.loading import validated
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.seed.method import Analytic, analytic_solution
from cartpend_ocp.solve.api import solve_scenario
from cartpend_ocp.solve.result import Solution

REFUSED = "refused"
"""A step's status when its numbers make no valid scenario (nothing was solved)."""


@dataclass(frozen=True)
class ExploreSettings:
    """How the explorer re-plans.

    Attributes
    ----------
    continuation : when the start from the previous plan is not verified, go on with the
        scenario's own attempts (warm starts, obstacle homotopy, coarse mesh) within
        ``time_budget``; False: that one solve alone, answered at once.
    time_budget : most wall time of one re-plan [s] (the scenario's ``solver.time_budget``
        for the re-plans; the first plan has the scenario's own). It does not key the solver
        cache.
    analytic : compute the analytic trajectory (``analytic.method``) beside each plan.
    funnel_runs : Monte Carlo runs of the closed-loop funnel of each new plan (0: none).
    seed : the funnel's seed (the same plants for every plan, so plans compare).
    cache_size : solvers the explorer's cache keeps (enough that none is dropped and built
        again in a session).
    """

    continuation: bool = True
    time_budget: float = 10.0
    analytic: bool = True
    funnel_runs: int = 0
    seed: int = 0
    cache_size: int = 64


@dataclass(frozen=True, eq=False)
class Step:
    """What one step did.

    Attributes
    ----------
    changes : the knobs set (key to value; empty for the first plan).
    status : the solve's status (``solved``, ``infeasible``, ``max_iter``, ``failed``), or
        ``refused`` for numbers no scenario can have.
    message : one line on the solve (or the refusal).
    diagnosis : why it is not verified, worst first (the refusal's problems); empty when
        verified.
    seconds : wall time of the step's solve [s] (0 when refused).
    builds : solvers the cache built during the step.
    solution : the solve's result (None when refused).
    budget : the wall time the solve was allowed [s].
    """

    changes: Mapping[str, float]
    status: str
    message: str
    diagnosis: tuple[str, ...] = ()
    seconds: float = 0.0
    builds: int = 0
    solution: Solution | None = field(default=None, repr=False)
    budget: float = float("inf")

    @property
    def out_of_time(self) -> bool:
        """True when the solve ended because its budget was spent (within 5 %)."""
        return self.seconds >= 0.95 * self.budget

    @property
    def verified(self) -> bool:
        """True when the step's plan was verified (it is the plan now)."""
        return self.status == "solved"

    @property
    def explained(self) -> bool:
        """True when the step was verified or says why not."""
        return self.verified or bool(self.diagnosis)


@dataclass(frozen=True, eq=False)
class ExploreState:
    """Where the exploration stands.

    Attributes
    ----------
    scenario : the numbers as last asked for (and accepted).
    plan : the last verified plan, or None before the first.
    planned : the scenario ``plan`` solves (``scenario`` itself after a verified step).
    analytic : the analytic trajectory of ``scenario`` by its ``analytic.method`` (None when
        switched off).
    funnel : the closed-loop Monte Carlo of ``plan`` (None when switched off or no plan).
    steps : every step so far, the first plan first.
    cache : the solvers built, shared by every step.
    settings : how the steps re-plan.
    """

    scenario: Scenario
    plan: Solution | None
    planned: Scenario | None
    analytic: Analytic | None
    funnel: Funnel | None
    steps: tuple[Step, ...]
    cache: SolverCache = field(repr=False)
    settings: ExploreSettings = ExploreSettings()

    @property
    def last(self) -> Step:
        """The latest step."""
        return self.steps[-1]

    @property
    def stale(self) -> bool:
        """True when the plan on show was made for other numbers than ``scenario``'s."""
        return self.plan is not None and self.planned is not self.scenario


def start(
    scenario: Scenario,
    settings: ExploreSettings = ExploreSettings(),
    cache: SolverCache | None = None,
) -> ExploreState:
    """The first plan of ``scenario`` (the whole continuation), its analytic and its funnel.

    ``cache``: where the solvers are built (default a new one of ``settings.cache_size``).

    Raises
    ------
    ScenarioError
        For a scenario that does not validate.
    """
    scenario = validated(scenario)
    cache = SolverCache(settings.cache_size) if cache is None else cache
    step = _solve(scenario, None, {}, cache, settings.continuation)
    plan = step.solution if step.verified else None
    state = ExploreState(scenario, None, None, None, None, (step,), cache, settings)
    return _with_results(state, scenario, plan)


def replan(state: ExploreState, changes: Mapping[str, float]) -> ExploreState:
    """The state after setting the knobs ``changes`` and re-planning from the last plan.

    Never raises for the numbers: a refused change is a step with status ``refused`` (the
    scenario and the plan stay); a re-plan that is not verified keeps the last good plan and
    records its diagnosis.
    """
    changes = dict(changes)
    try:
        scenario = changed(state.scenario, changes)
    except ScenarioError as err:
        step = Step(changes, REFUSED, "numbers refused: " + "; ".join(err.problems),
                    tuple(err.problems))  # fmt: skip
        return replace(state, steps=(*state.steps, step))
    budgeted = scenario.with_changes(solver={"time_budget": state.settings.time_budget})
    step = _solve(budgeted, state.plan, changes, state.cache, state.settings.continuation)
    state = replace(state, steps=(*state.steps, step))
    return _with_results(state, scenario, step.solution if step.verified else None)


def with_settings(state: ExploreState, **settings: float | bool) -> ExploreState:
    """``state`` with some settings replaced; the funnel made (or dropped) to match."""
    new = replace(state.settings, **settings)
    state = replace(state, settings=new)
    if new.funnel_runs <= 0:
        return replace(state, funnel=None)
    funnel = state.funnel
    asked = (new.funnel_runs, new.seed)
    if state.plan is not None and (funnel is None or (funnel.runs, funnel.seed) != asked):
        funnel = funnel_of(state.planned, state.plan.trajectory, new.funnel_runs, new.seed)
    return replace(state, funnel=funnel)


def builds(cache: SolverCache) -> int:
    """Solvers ``cache`` has built so far (each build counted)."""
    return sum(cache.builds.values())


def rebuilt(cache: SolverCache) -> int:
    """How many times ``cache`` built a solver it had built before (0: none ever rebuilt)."""
    return sum(count - 1 for count in cache.builds.values())


# --- the step's parts --------------------------------------------------------------------------
def _solve(
    scenario: Scenario,
    previous: Solution | None,
    changes: dict[str, float],
    cache: SolverCache,
    continuation: bool,
) -> Step:
    """One solve of ``scenario`` from ``previous`` (None: from its own warm start)."""
    before = builds(cache)
    began = time.perf_counter()
    solution = solve_scenario(scenario, neighbour=previous, cache=cache, continuation=continuation)
    seconds = time.perf_counter() - began
    return Step(
        changes,
        solution.status,
        solution.message,
        () if solution.solved else _explanation(scenario, solution),
        seconds,
        builds(cache) - before,
        solution,
        scenario.solver.time_budget,
    )


def _explanation(scenario: Scenario, solution: Solution) -> tuple[str, ...]:
    """Why ``solution`` is not verified: its diagnosis, else the verification's problems."""
    if solution.diagnosis:
        return solution.diagnosis
    if solution.trajectory is not None:
        found = diagnose(scenario, solution.trajectory)
        if found:
            return found
    if solution.verification is not None and solution.verification.problems:
        return solution.verification.problems
    return (f"{solution.status}: {solution.message}",)


def _with_results(state: ExploreState, scenario: Scenario, plan: Solution | None) -> ExploreState:
    """``state`` at ``scenario``, with ``plan`` as the new plan (None: keep the last)."""
    settings = state.settings
    analytic = analytic_solution(scenario) if settings.analytic else None
    if plan is None:
        return replace(state, scenario=scenario, analytic=analytic)
    funnel = None
    if settings.funnel_runs > 0:
        funnel = funnel_of(scenario, plan.trajectory, settings.funnel_runs, settings.seed)
    return replace(
        state, scenario=scenario, plan=plan, planned=scenario, analytic=analytic, funnel=funnel
    )
