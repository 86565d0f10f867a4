"""The benchmark problems: Kelly's swing-up and the default obstacle course, and their variants.

Every case is a :class:`~cartpend_ocp.scenario.schema.Scenario` loaded from ``configs/`` and
changed only in the keys a benchmark varies (mesh, degree, warm start, a swept parameter).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from cartpend_ocp.scenario.loading import load_scenario
from cartpend_ocp.scenario.schema import Scenario

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
CASES = {
    "kelly": "kelly_swingup.yaml",
    "course": "obstacle_course.yaml",
    "course-direct": "obstacle_course.yaml",
    "course-dual": "obstacle_course.yaml",
}
CASE_OCP = {"course-direct": {"coarse_meshes": ()}, "course-dual": {"separation": "dual"}}
"""``ocp`` keys a case sets on top of its file: the course solved on its own mesh alone (no
coarse meshes first), and the course with the dual form of its box."""
TIMING = {"print_timing_statistics": "yes"}
"""Ipopt options added to every benchmark solve: Ipopt's own timing table in the log."""


def scenario(case: str, **ocp: Any) -> Scenario:
    """The case's scenario with ``ocp`` keys replaced and Ipopt's timing statistics on."""
    base = load_scenario(CONFIGS / CASES[case])
    ipopt = {**base.solver.ipopt, **TIMING}
    return base.with_changes(ocp={**CASE_OCP.get(case, {}), **ocp}, solver={"ipopt": ipopt})


def with_model(base: Scenario, **model: Any) -> Scenario:
    """``base`` with model keys (masses, length...) replaced."""
    return base.with_changes(model=model)


def with_limits(base: Scenario, **limits: Any) -> Scenario:
    """``base`` with limit keys (rail, force) replaced."""
    return base.with_changes(limits=limits)


def neighbour(case: str, base: Scenario) -> Scenario:
    """A neighbouring run of a sweep: the pendulum 3 % heavier."""
    return with_model(base, pendulum_mass=base.model.pendulum_mass * 1.03)


def sweep(case: str, runs: int, **ocp: Any) -> list[Scenario]:
    """``runs`` scenarios of one structure: pendulum mass and force limit varied on a grid."""
    base = scenario(case, **ocp)
    masses = [base.model.pendulum_mass * (0.8 + 0.4 * i / 9) for i in range(10)]
    forces = [base.limits.force * (1.0 + 0.5 * j / 9) for j in range(10)]
    grid = [(m, f) for f in forces for m in masses][:runs]
    return [with_limits(with_model(base, pendulum_mass=m), force=f) for m, f in grid]
