"""Several starts solved side by side, the best verified one kept (``solver.starts``).

An obstacle course has many local optima, and which one Ipopt reaches depends on where it
starts. With ``solver.starts: K`` (K > 1) :func:`solve_starts` solves up to K different starts
and keeps the verified one of least objective:

* :func:`plan_starts` decides the starts, in a fixed order: the requested warm start, the
  named warm starts made for 0.7 of the nominal duration (:data:`EARLY_SCALE`; ``linear
  x0.7``, ``analytic x0.7``, ``pumping x0.7``), the other named warm starts, the obstacle
  homotopy, then the named warm starts swung the other way (``mirrored``: the pendulum passes
  each obstacle on its other side) and the remaining durations (``x1.4``, ``x0.5``, ``x2``:
  other numbers of swings and other final times). The shorter starts come second because
  they found the best optima far more often than the continuation's own fallbacks did
  (``benchmarks/starts.md``). A start that cannot differ from an earlier one (a fixed
  duration, a task whose start and goal angles differ) is left out, so a scenario may have
  fewer than K.
* every start is one attempt of :mod:`cartpend_ocp.solve.continuation` (by way of the coarse
  meshes, refined when only the dense check fails), or its obstacle homotopy;
* :func:`best_start` picks the result: a pure function of the starts' solutions.

Where the starts run: the caller may pass an executor (``solve_scenario(executor=...)``;
:func:`start_pool` makes one, as ``cartpend-ocp solve`` does). The first start is solved in
this process while the others are queued on the executor's worker processes; whenever this
process is free it takes back a queued start that no worker has begun (``Future.cancel``), so
two cores solve two starts at a time with one worker. Without an executor the starts run one
after another here (a batch's worker process: the batch is parallel across runs, and a run
never starts a pool of its own). Every start counts against ``solver.time_budget``: a start
queued when the budget is used up is not run. When no start is verified, the continuation's
remaining attempts run with what is left of the budget.
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing
import os
import tempfile
import time
from collections.abc import Iterator, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from dataclasses import dataclass, replace
from typing import Any

from cartpend_ocp.check.verification import Tolerances
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.loading import parse_scenario
from cartpend_ocp.scenario.schema import GUESS_NAMES, DurationConfig, Scenario
from cartpend_ocp.solve.context import SolveContext
from cartpend_ocp.solve.continuation import attempt_from, homotopy_alone, solve_with_continuation
from cartpend_ocp.solve.guess import make_guess, mirrored_guess, nominal_duration
from cartpend_ocp.solve.ladder import coarse_meshes
from cartpend_ocp.solve.result import Attempt, Solution

HOMOTOPY = "homotopy"
"""The name of the obstacle homotopy's start."""
TIME_SCALES = (0.7, 1.4, 0.5, 2.0)
"""Factors on the nominal duration of the time-scaled starts, in the order they are tried."""
EARLY_SCALE = 0.7
"""The time scale whose named starts come right after the requested one."""
EARLY_GUESSES = ("linear", "analytic", "pumping")
"""The order of the named starts at :data:`EARLY_SCALE` (the straight line found the best
optima most often, ``benchmarks/starts.md``)."""
SAME = 1e-9
"""Objectives within this relative difference count as equal (the earlier start is kept)."""
PATIENCE = 1.5
"""Once the first start is verified, the others must end by this multiple of its wall time,
counted from the beginning of the solve (measured in ``benchmarks/README.md``)."""


@dataclass(frozen=True)
class Start:
    """One start: a warm start (named, or the scenario's own), or the obstacle homotopy.

    Attributes
    ----------
    guess : ``analytic``, ``pumping``, ``linear``, :data:`HOMOTOPY`, or ``""`` for the warm
        start the solve was asked for (a ``trajectory.csv`` path or a trajectory).
    scale : factor on the nominal duration the guess is made for (1: its own).
    mirrored : the pendulum swung the other way (``theta -> 2 theta_start - theta``).
    label : the requested warm start's name, for :attr:`name`.
    """

    guess: str
    scale: float = 1.0
    mirrored: bool = False
    label: str = ""

    @property
    def name(self) -> str:
        """``analytic``, ``pumping mirrored x0.7``, ``homotopy``..."""
        parts = [self.guess or self.label or "requested"]
        parts += ["mirrored"] if self.mirrored else []
        parts += [f"x{self.scale:g}"] if self.scale != 1.0 else []
        return " ".join(parts)


def plan_starts(
    scenario: Scenario, count: int, requested: Trajectory | str | None = None
) -> tuple[Start, ...]:
    """The first ``count`` starts of the fixed order (module docstring) that differ."""
    first = scenario.ocp.warm_start if requested is None else requested
    named = isinstance(first, str) and first in GUESS_NAMES
    label = first if isinstance(first, str) else first.label or "trajectory"
    plan = [Start(first if named else "", label=label if not named else "")]
    scales = TIME_SCALES if _free_duration(scenario) else ()
    plan += [Start(g, EARLY_SCALE) for g in EARLY_GUESSES if EARLY_SCALE in scales]
    plan += [Start(g) for g in GUESS_NAMES if g != first]
    if scenario.obstacles.items:
        plan.append(Start(HOMOTOPY))
    plan += [Start(g, mirrored=True) for g in GUESS_NAMES if _can_mirror(scenario, g)]
    for scale in scales:
        for mirrored in (False, True):
            plan += [Start(g, scale, mirrored) for g in GUESS_NAMES
                     if not mirrored or _can_mirror(scenario, g)]  # fmt: skip
    return tuple(_distinct(scenario, plan))[:count]


def _can_mirror(scenario: Scenario, guess: str) -> bool:
    """True when swinging ``guess`` the other way gives another start.

    Not for the straight line (its angle is constant for a rest-to-rest task), nor when the
    goal angle differs from the start's (the mirrored swing would end elsewhere).
    """
    goal = scenario.task.goal.theta
    return guess != "linear" and (goal is None or goal == scenario.task.start.theta)


def _free_duration(scenario: Scenario) -> bool:
    return not scenario.task.duration.fixed


def _distinct(scenario: Scenario, plan: list[Start]) -> list[Start]:
    """``plan`` without starts whose guess is made for the same duration as an earlier one's."""
    seen, out = set(), []
    for start in plan:
        key = (start.guess, start.label, start.mirrored, round(_duration(scenario, start), 9))
        if key not in seen:
            seen.add(key)
            out.append(start)
    return out


def _duration(scenario: Scenario, start: Start) -> float:
    """The duration [s] a start's guess is made for, within the duration bounds."""
    bounds = scenario.task.duration
    return min(max(start.scale * nominal_duration(scenario), bounds.min), bounds.max)


def start_guess(
    scenario: Scenario, start: Start, requested: Trajectory | str | None = None
) -> Trajectory:
    """The trajectory a (non-homotopy) start begins from."""
    if not start.guess:
        return make_guess(scenario, requested)
    made_for = scenario
    if start.scale != 1.0:
        seconds = _duration(scenario, start)
        made_for = scenario.with_changes(
            task={"duration": DurationConfig(min=seconds, max=seconds)}
        )
    guess = make_guess(made_for, start.guess)
    return mirrored_guess(scenario, guess) if start.mirrored else guess


def solve_start(
    scenario: Scenario,
    start: Start,
    context: SolveContext,
    requested: Trajectory | str | None = None,
) -> tuple[Solution | None, tuple[Attempt, ...]]:
    """One start's attempt (or the homotopy) and its attempt records."""
    if start.guess == HOMOTOPY:
        return homotopy_alone(scenario, context)
    try:
        guess = start_guess(scenario, start, requested)
    except Exception as err:  # a guess that cannot be made is a failed start
        return Solution("failed", f"start {start.name!r} unavailable: {err}"), ()
    meshes = coarse_meshes(scenario, start.guess or requested)
    return attempt_from(scenario, guess, start.name, context, meshes)


def best_start(solutions: Sequence[Solution | None]) -> int | None:
    """The index of the verified solution of least objective (the earliest of equal ones).

    None when no solution is verified.
    """
    best = None
    for i, solution in enumerate(solutions):
        if solution is None or not solution.solved or not math.isfinite(solution.objective):
            continue
        if best is None or solution.objective < solutions[best].objective * (1 - SAME) - SAME:
            best = i
    return best


# --- running them ------------------------------------------------------------------------
@dataclass(frozen=True)
class StartTask:
    """What a worker process needs for one start (picklable).

    Attributes
    ----------
    scenario : the scenario as a mapping.
    start : the start.
    seconds : the time budget [s] left for it when it was queued.
    tolerances : what the verification accepts.
    deadline : the file of the :class:`SharedDeadline` of its solve.
    """

    scenario: dict[str, Any]
    start: Start
    seconds: float
    tolerances: Tolerances
    deadline: str


@dataclass(frozen=True)
class SharedDeadline:
    """A wall-clock deadline that one process sets and others read: a number in a file.

    Attributes
    ----------
    path : the file; absent or unreadable means no deadline.
    """

    path: str

    @classmethod
    @contextlib.contextmanager
    def created(cls) -> Iterator[SharedDeadline]:
        """A new deadline, none set yet; its file removed after."""
        handle, path = tempfile.mkstemp(prefix="cartpend-starts-", suffix=".txt")
        os.close(handle)
        try:
            yield cls(path)
        finally:
            with contextlib.suppress(OSError):
                os.unlink(path)

    def set(self, when: float) -> None:
        """Set the deadline to ``when`` (``time.time()`` [s])."""
        partial = f"{self.path}.partial"
        with open(partial, "w") as f:
            f.write(repr(when))
        os.replace(partial, self.path)

    def passed(self) -> bool:
        """True once the deadline is set and ``time.time()`` is past it."""
        try:
            with open(self.path) as f:
                return time.time() > float(f.read() or "inf")
        except (OSError, ValueError):
            return False


def run_start(task: StartTask) -> tuple[Solution | None, tuple[Attempt, ...], float]:
    """Solve one start in a worker process (its own solver cache, reused by later starts).

    The solution, its attempts and the wall time [s].
    """
    began = time.perf_counter()
    scenario = parse_scenario(task.scenario)
    scenario = scenario.with_changes(solver={"time_budget": max(task.seconds, 0.0)})
    context = SolveContext.start(scenario, tolerances=task.tolerances)
    context.budget.stop = SharedDeadline(task.deadline).passed
    if context.budget.stop():
        return None, (), 0.0
    solution, attempts = solve_start(scenario, task.start, context)
    return solution, attempts, time.perf_counter() - began


def start_pool(scenario: Scenario) -> ProcessPoolExecutor | None:
    """Worker processes for the scenario's starts, or None for a single start.

    One fewer than the cores (at most one fewer than the starts): the calling process solves
    starts too. The workers are forked from a server process that has imported the solve room
    (``forkserver``), so each starts in milliseconds. The caller owns (and shuts down) the pool.
    """
    if scenario.solver.starts <= 1:
        return None
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    workers = max(1, min(scenario.solver.starts, cores or 1) - 1)
    methods = multiprocessing.get_all_start_methods()
    context = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
    if context.get_start_method() == "forkserver":
        context.set_forkserver_preload([__name__])
    return ProcessPoolExecutor(max_workers=workers, mp_context=context)


def solve_starts(
    scenario: Scenario,
    guess: Trajectory | str | None,
    context: SolveContext,
    executor: Executor | None = None,
) -> Solution:
    """The best verified of the scenario's starts (module docstring), every start recorded.

    The result's ``starts`` holds one :class:`Attempt` per start planned (name, status,
    objective, iterations, seconds), in the order of :func:`plan_starts`; its ``attempts`` are
    the chosen start's.
    """
    plan = plan_starts(scenario, scenario.solver.starts, guess)
    with SharedDeadline.created() as deadline:
        began = time.time()
        futures = _queue(scenario, plan, context, executor, deadline)
        outcomes: list[Any] = [None] * len(plan)
        outcomes[0] = _here(scenario, plan[0], context, guess)
        if outcomes[0][0] is not None and outcomes[0][0].solved:
            deadline.set(began + PATIENCE * (time.time() - began))
        context.budget.stop = deadline.passed
        rest = range(1, len(plan))
        for i in reversed(rest) if futures else rest:  # take back what no worker has begun
            if context.budget.exhausted:
                break
            if i not in futures or futures[i].cancel():
                outcomes[i] = _here(scenario, plan[i], context)
        for i, future in futures.items():
            if outcomes[i] is None:
                outcomes[i] = _collected(future, context)
        context.budget.stop = None
    return _chosen(scenario, guess, context, plan, outcomes)


def _queue(
    scenario: Scenario,
    plan: tuple[Start, ...],
    context: SolveContext,
    executor: Executor | None,
    deadline: SharedDeadline,
) -> dict[int, Future]:
    if executor is None:
        return {}
    body, left = scenario.to_dict(), context.budget.left
    tasks = [StartTask(body, s, left, context.tolerances, deadline.path) for s in plan]
    return {i: executor.submit(run_start, task) for i, task in enumerate(tasks) if i > 0}


def _here(
    scenario: Scenario, start: Start, context: SolveContext, guess: Any = None
) -> tuple[Solution | None, tuple[Attempt, ...], float]:
    began = time.perf_counter()
    solution, attempts = solve_start(scenario, start, context, guess)
    return solution, attempts, time.perf_counter() - began


def _collected(future: Future, context: SolveContext) -> tuple[Solution | None, tuple, float]:
    """A worker's outcome; a start cancelled, out of time or lost with its worker as failed."""
    if context.budget.exhausted and future.cancel():
        return None, (), 0.0
    try:
        return future.result()
    except Exception as err:  # a worker that died or raised: the start failed, the rest stand
        return (
            Solution("failed", f"the start's worker failed: {type(err).__name__}: {err}"),
            (),
            0.0,
        )


def _chosen(
    scenario: Scenario,
    guess: Trajectory | str | None,
    context: SolveContext,
    plan: tuple[Start, ...],
    outcomes: list[tuple[Solution | None, tuple[Attempt, ...], float]],
) -> Solution:
    """The best verified start's solution with every start's record; else the continuation's."""
    outcomes = [outcome or (None, (), 0.0) for outcome in outcomes]  # None: never run
    records = tuple(_record(start, *outcome) for start, outcome in zip(plan, outcomes, strict=True))
    best = best_start([solution for solution, _, _ in outcomes])
    if best is not None:
        solution, attempts, _ = outcomes[best]
        return replace(solution, attempts=attempts, starts=records)
    if context.budget.exhausted:
        solution = next((s for s, _, _ in outcomes if s is not None and s.trajectory), None)
        solution = solution or Solution("failed", "no start produced a trajectory")
        return replace(solution, starts=records)
    fallback = solve_with_continuation(scenario, guess, context)
    return replace(fallback, starts=records)


def _record(
    start: Start, solution: Solution | None, attempts: tuple[Attempt, ...], seconds: float
) -> Attempt:
    if solution is None:
        message = "stopped: the starts' time was used up" if seconds else "not run: out of time"
        return Attempt(start.name, "failed", sum(a.iterations for a in attempts), seconds,
                       float("nan"), message)  # fmt: skip
    return Attempt.of(start.name, solution, seconds)
