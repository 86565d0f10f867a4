"""cartpend_ocp: trajectory planning for the AAU cart-pendulum rig.

Symbolic cart-pendulum dynamics in CasADi, the seed report's analytic three-phase trajectory,
and a direct-collocation NLP solved with Ipopt that keeps the rod clear of obstacles, the cart
on its rail and the force within the motor's limit.

The public API is here::

    from cartpend_ocp import load_scenario, solve_scenario, analytic_trajectory, verify

    scenario = load_scenario("configs/obstacle_course.yaml")
    solution = solve_scenario(scenario)          # a Solution: status, trajectory, figures
    seed = analytic_trajectory(scenario)         # the seed's three-phase trajectory
    check = verify(scenario, seed.trajectory)    # re-simulated between the nodes

The rooms below it (``cartpend_ocp.physics``, ``.scenario``, ``.seed``, ``.nlp``, ``.check``,
``.solve``, ``.viz``, ``.runs``, ``.cli``) are described in ``docs/architecture.md``.
"""

from __future__ import annotations

import importlib
from typing import Any

from cartpend_ocp.check.reversals import Reversal, find_reversals
from cartpend_ocp.check.verification import Tolerances, Verification, verify
from cartpend_ocp.physics.model import STATE_NAMES, CartPendulum, Friction
from cartpend_ocp.physics.obstacles import Box, Circle
from cartpend_ocp.physics.simulation import simulate
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.errors import ScenarioError
from cartpend_ocp.scenario.loading import load_scenario, parse_scenario
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.seed.analytic import AnalyticSolution, analytic_trajectory
from cartpend_ocp.solve.api import check_feasibility, solve_scenario
from cartpend_ocp.solve.result import Attempt, Iterate, Solution

_LAZY = {
    "run_batch": "cartpend_ocp.runs.batch",
    "load_run": "cartpend_ocp.runs.record",
    "plot_run": "cartpend_ocp.runs.record",
    "animate_run": "cartpend_ocp.runs.record",
}
"""Names whose rooms import matplotlib or the worker machinery: loaded on first use."""

__all__ = [
    "STATE_NAMES",
    "AnalyticSolution",
    "Attempt",
    "Box",
    "CartPendulum",
    "Circle",
    "Friction",
    "Iterate",
    "Reversal",
    "Scenario",
    "ScenarioError",
    "Solution",
    "Tolerances",
    "Trajectory",
    "Verification",
    "analytic_trajectory",
    "check_feasibility",
    "find_reversals",
    "load_scenario",
    "parse_scenario",
    "simulate",
    "solve_scenario",
    "verify",
    *_LAZY,
]


def __getattr__(name: str) -> Any:
    """The lazily loaded names of :data:`_LAZY`."""
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'cartpend_ocp' has no attribute {name!r}")
