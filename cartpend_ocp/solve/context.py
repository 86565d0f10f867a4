"""What one solve hands down to its attempts.

The solver cache, the time budget, the tolerances.

Nothing in the solve room keeps state of its own: :func:`cartpend_ocp.solve.api.solve_scenario`
makes a :class:`SolveContext` (from the caller's cache, or the process's shared one) and every
attempt, rung and refinement below it takes that context.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

from cartpend_ocp.check.verification import DEFAULT_TOLERANCES, Tolerances
from cartpend_ocp.nlp.interrupts import Interrupt
from cartpend_ocp.nlp.solvers import SolverCache, shared_cache
from cartpend_ocp.scenario.schema import Scenario

ATTEMPT_SECONDS = 120.0
"""Wall time [s] of one attempt unless ``solver.ipopt.max_wall_time`` sets it."""
LEAST_ATTEMPT = 0.5
"""An attempt after the first starts only with at least this much of the budget left [s]."""


@dataclass
class Budget:
    """The wall-time budget of one solve.

    Attributes
    ----------
    total : seconds for all attempts together (``solver.time_budget``).
    per_attempt : seconds one attempt may take.
    started : ``time.perf_counter()`` at the start of the solve [s].
    attempts : attempts started so far.
    stop : when set, asked before every attempt and at every Ipopt iteration: true ends
        the solve as the budget's end does (:mod:`cartpend_ocp.solve.starts` cuts the starts
        after the first this way).
    """

    total: float
    per_attempt: float
    started: float = field(default_factory=time.perf_counter)
    attempts: int = 0
    stop: Callable[[], bool] | None = None

    @classmethod
    def of(cls, scenario: Scenario) -> Budget:
        """``solver.time_budget``, each attempt capped by ``max_wall_time`` or 120 s."""
        cap = float(scenario.solver.ipopt.get("max_wall_time", ATTEMPT_SECONDS))
        return cls(scenario.solver.time_budget, cap)

    @property
    def left(self) -> float:
        """Seconds left of the budget."""
        return self.total - (time.perf_counter() - self.started)

    @property
    def stopped(self) -> bool:
        """True when :attr:`stop` is set and says so."""
        return self.stop is not None and self.stop()

    @property
    def exhausted(self) -> bool:
        """True when no further attempt may start (the first always may), or :attr:`stopped`."""
        return self.stopped or (self.attempts > 0 and self.left < LEAST_ATTEMPT)

    def deadline(self) -> float:
        """The ``time.perf_counter()`` value [s] by which an attempt starting now must end.

        Counts the attempt as started.
        """
        self.attempts += 1
        now = time.perf_counter()
        return now + max(0.0, min(self.per_attempt, self.left))


@dataclass(frozen=True)
class SolveContext:
    """The solver cache, the time budget and the tolerances of one solve.

    Attributes
    ----------
    cache : where built solvers are kept (shared with other solves of the caller).
    budget : the solve's wall-time budget.
    tolerances : what the verification accepts.
    interrupt : a Ctrl-C or SIGTERM (or a caller) asking the solve to stop: every Ipopt call
        stops at its next iteration and raises ``KeyboardInterrupt``
        (:mod:`cartpend_ocp.nlp.interrupts`).
    """

    cache: SolverCache
    budget: Budget
    tolerances: Tolerances = DEFAULT_TOLERANCES
    interrupt: Interrupt = field(default_factory=Interrupt)

    @classmethod
    def start(
        cls,
        scenario: Scenario,
        *,
        cache: SolverCache | None = None,
        tolerances: Tolerances = DEFAULT_TOLERANCES,
        interrupt: Interrupt | None = None,
    ) -> SolveContext:
        """A context for solving ``scenario`` now, with ``cache`` or the process's shared one."""
        budget = Budget.of(scenario)
        return cls(cache or shared_cache(), budget, tolerances, interrupt or Interrupt())
