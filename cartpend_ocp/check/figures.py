"""A trajectory's figures, and two trajectories side by side (analytic against optimal).

Both are judged by the same code (:func:`cartpend_ocp.check.verification.verify`) and under
the same objective ``effort * integral F^2 dt + time * T`` (the force held constant between
nodes, so the integral is exact).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cartpend_ocp.check.verification import verify
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.schema import Scenario


def objective_of(scenario: Scenario, trajectory: Trajectory) -> float:
    """``effort * integral F^2 dt + time * T`` of a trajectory, force held between nodes."""
    weights = scenario.ocp.objective
    effort = float(np.sum(np.diff(trajectory.t) * trajectory.force[:-1] ** 2))
    return weights.effort * effort + weights.time * trajectory.duration


def figures(scenario: Scenario, trajectory: Trajectory) -> dict[str, Any]:
    """Duration, objective, peak force, rail, clearance, defect and violations of a trajectory.

    Violations are non-negative amounts: rail [m] beyond the rail, force [N] beyond the
    limit, clearance [m] short of the required clearance, duration [s] outside the bounds,
    boundary: largest error at the fixed start and goal components.
    """
    check = verify(scenario, trajectory)
    duration = scenario.task.duration
    clearance = scenario.obstacles.clearance
    violations = {
        "rail": max(0.0, -check.rail_margin),
        "force": max(0.0, check.max_abs_force - scenario.limits.force),
        "clearance": max(0.0, clearance - check.min_clearance),
        "duration": max(0.0, duration.min - check.duration, check.duration - duration.max),
        "boundary": check.boundary_error,
    }
    return {
        "duration": check.duration,
        "objective": objective_of(scenario, trajectory),
        "max_abs_force": check.max_abs_force,
        "rail_margin": check.rail_margin,
        "rail_excursion": violations["rail"],
        "min_clearance": check.min_clearance,
        "max_defect": check.max_defect,
        "feasible": check.passed,
        "violations": violations,
        "problems": list(check.problems),
    }


def compare(scenario: Scenario, optimal: Trajectory, analytic: Trajectory) -> dict[str, Any]:
    """Figures of both trajectories on the same scenario: ``{"analytic": ..., "optimal": ...}``."""
    return {"analytic": figures(scenario, analytic), "optimal": figures(scenario, optimal)}
