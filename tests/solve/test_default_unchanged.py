"""The defaults (``solver.backend: ipopt``, ``solver.starts: 1``) solve as before they existed.

The numbers are those of the package before the backends and the starts were added (commit
5b47abf, this machine kind, CasADi 3.8.2): the objective, Ipopt iterations and attempts of the
quick shipped scenarios (every shipped scenario was compared once, ``benchmarks/README.md``).
A change here is a change of the default behaviour.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from cartpend_ocp.scenario.loading import load_scenario
from cartpend_ocp.solve.api import solve_scenario

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
BEFORE = {
    "kelly_swingup.yaml": (58.888282952786355, 13, [("linear", "solved", 13)]),
    "no_obstacles.yaml": (3.012593312715267, 13, [("linear", "solved", 13)]),
    "obstacle_course.yaml": (
        27.487587210069982,
        86,
        [("analytic on N=50", "converged", 60), ("analytic via N=50", "solved", 26)],
    ),
}
"""Objective, iterations and attempts (name, status, iterations) before, per shipped file."""
SLOW = {"obstacle_course.yaml"}


@pytest.mark.parametrize(
    "name", [pytest.param(n, marks=[pytest.mark.slow] if n in SLOW else []) for n in BEFORE]
)
def test_default_solve_is_unchanged(name):
    scenario = load_scenario(CONFIGS / name)
    assert scenario.solver.backend == "ipopt" and scenario.solver.starts == 1
    solution = solve_scenario(scenario)
    objective, iterations, attempts = BEFORE[name]
    assert solution.solved
    assert solution.objective == pytest.approx(objective, rel=1e-9)
    assert solution.iterations == iterations
    assert [(a.name, a.status, a.iterations) for a in solution.attempts] == attempts
    assert solution.starts == ()
