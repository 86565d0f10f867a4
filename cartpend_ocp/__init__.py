"""cartpend_ocp: trajectory planning for the AAU cart-pendulum rig.

Symbolic cart-pendulum dynamics in CasADi, the seed report's analytic three-phase trajectory
and its completion to five phases that end at rest at the goal, and a direct-collocation NLP
solved with Ipopt that keeps the rod clear of obstacles, the cart on its rail and the force
within the motor's limit.

The public API is here::

    from cartpend_ocp import load_scenario, solve_scenario, analytic_trajectory, verify

    scenario = load_scenario("configs/obstacle_course.yaml")
    solution = solve_scenario(scenario)          # a Solution: status, trajectory, figures
    seed = analytic_trajectory(scenario)         # the seed's three-phase trajectory
    check = verify(scenario, seed.trajectory)    # re-simulated between the nodes
    done = complete_trajectory(scenario)         # five phases, or its status and reason

The rooms below it (``cartpend_ocp.physics``, ``.scenario``, ``.seed``, ``.nlp``, ``.check``,
``.solve``, ``.control``, ``.identify``, ``.viz``, ``.explore``, ``.runs``, ``.cli``) are
described in ``docs/architecture.md``: the rig's tracking controller is ``cartpend_ocp.control``
(``docs/tracking.md``), the estimation of its cart mass and frictions from logs
``cartpend_ocp.identify`` (``docs/identification.md``), interactive re-planning
``cartpend_ocp.explore`` (``docs/notebooks.md``).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

_API = {
    "Reversal": "cartpend_ocp.check.reversals",
    "find_reversals": "cartpend_ocp.check.reversals",
    "Tolerances": "cartpend_ocp.check.verification",
    "Verification": "cartpend_ocp.check.verification",
    "verify": "cartpend_ocp.check.verification",
    "STATE_NAMES": "cartpend_ocp.physics.model",
    "CartPendulum": "cartpend_ocp.physics.model",
    "Friction": "cartpend_ocp.physics.model",
    "Box": "cartpend_ocp.physics.obstacles",
    "Circle": "cartpend_ocp.physics.obstacles",
    "simulate": "cartpend_ocp.physics.simulation",
    "Trajectory": "cartpend_ocp.physics.trajectory",
    "ScenarioError": "cartpend_ocp.scenario.errors",
    "load_scenario": "cartpend_ocp.scenario.loading",
    "parse_scenario": "cartpend_ocp.scenario.loading",
    "Scenario": "cartpend_ocp.scenario.schema",
    "AnalyticSolution": "cartpend_ocp.seed.analytic",
    "analytic_trajectory": "cartpend_ocp.seed.analytic",
    "CompleteSolution": "cartpend_ocp.seed.complete",
    "complete_trajectory": "cartpend_ocp.seed.complete",
    "analytic_solution": "cartpend_ocp.seed.method",
    "check_feasibility": "cartpend_ocp.solve.api",
    "solve_scenario": "cartpend_ocp.solve.api",
    "Attempt": "cartpend_ocp.solve.result",
    "Iterate": "cartpend_ocp.solve.result",
    "Solution": "cartpend_ocp.solve.result",
    "run_batch": "cartpend_ocp.runs.batch",
    "load_run": "cartpend_ocp.runs.record",
    "plot_run": "cartpend_ocp.runs.record",
    "animate_run": "cartpend_ocp.runs.record",
    "track_run": "cartpend_ocp.runs.tracking",
}
"""Each public name and the module it lives in, imported on first use: importing the package
(as the command line does first) loads neither CasADi nor numpy, so a Ctrl-C at start-up is
caught by the command line rather than shown as a traceback."""

if TYPE_CHECKING:  # for type checkers and editors: the same names, imported
    from cartpend_ocp.check.reversals import Reversal, find_reversals
    from cartpend_ocp.check.verification import Tolerances, Verification, verify
    from cartpend_ocp.physics.model import STATE_NAMES, CartPendulum, Friction
    from cartpend_ocp.physics.obstacles import Box, Circle
    from cartpend_ocp.physics.simulation import simulate
    from cartpend_ocp.physics.trajectory import Trajectory
    from cartpend_ocp.runs.batch import run_batch
    from cartpend_ocp.runs.record import animate_run, load_run, plot_run
    from cartpend_ocp.runs.tracking import track_run
    from cartpend_ocp.scenario.errors import ScenarioError
    from cartpend_ocp.scenario.loading import load_scenario, parse_scenario
    from cartpend_ocp.scenario.schema import Scenario
    from cartpend_ocp.seed.analytic import AnalyticSolution, analytic_trajectory
    from cartpend_ocp.seed.complete import CompleteSolution, complete_trajectory
    from cartpend_ocp.seed.method import analytic_solution
    from cartpend_ocp.solve.api import check_feasibility, solve_scenario
    from cartpend_ocp.solve.result import Attempt, Iterate, Solution

__all__ = [
    "STATE_NAMES",
    "analytic_solution",
    "analytic_trajectory",
    "AnalyticSolution",
    "animate_run",
    "Attempt",
    "Box",
    "CartPendulum",
    "check_feasibility",
    "Circle",
    "complete_trajectory",
    "CompleteSolution",
    "find_reversals",
    "Friction",
    "Iterate",
    "load_run",
    "load_scenario",
    "parse_scenario",
    "plot_run",
    "Reversal",
    "run_batch",
    "Scenario",
    "ScenarioError",
    "simulate",
    "Solution",
    "solve_scenario",
    "Tolerances",
    "track_run",
    "Trajectory",
    "Verification",
    "verify",
]


def __getattr__(name: str) -> Any:
    """The public names of :data:`_API`, imported on first use."""
    if name in _API:
        return getattr(importlib.import_module(_API[name]), name)
    raise AttributeError(f"module 'cartpend_ocp' has no attribute {name!r}")


def __dir__() -> list[str]:
    """The public names, as ``dir(cartpend_ocp)`` lists them."""
    return sorted({*globals(), *_API})
