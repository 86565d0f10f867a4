"""Fixtures of the control room's tests: verified plans of Kelly's swing-up and the default
course, and a small Monte Carlo plant."""

from __future__ import annotations

from pathlib import Path

import pytest

from cartpend_ocp.scenario.loading import load_scenario
from cartpend_ocp.solve.api import solve_scenario

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


@pytest.fixture(scope="session")
def kelly():
    """Kelly's swing-up (T = 2 s fixed, 100 intervals of 20 ms: 4 controller periods each)."""
    scenario = load_scenario(CONFIGS / "kelly_swingup.yaml")
    solution = solve_scenario(scenario)
    assert solution.solved
    return scenario, solution


@pytest.fixture(scope="session")
def course():
    """The default obstacle course (frictionless), verified."""
    scenario = load_scenario(CONFIGS / "obstacle_course.yaml")
    solution = solve_scenario(scenario)
    assert solution.solved
    return scenario, solution
