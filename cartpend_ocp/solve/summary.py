"""The body of ``summary.json``: a solution's figures beside the analytic trajectory's.

Both trajectories are judged by the same code (:func:`cartpend_ocp.check.figures.figures`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from cartpend_ocp.check.figures import figures
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.solve.result import Solution

FUNCTION_TIMERS = ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l", "nlp_grad")


def summarise(scenario: Scenario, solution: Solution, analytic: Any) -> dict[str, Any]:
    """The body of ``summary.json`` (``docs/run-directory.md``), JSON-ready.

    Plain floats, ``None`` for nan.

    ``analytic`` is an ``AnalyticSolution``, a :class:`Trajectory`, or ``None``; its block
    also lists the trajectory's ``phases`` (``raise``, ``carry``, ``lower``: name, start, end
    [s]), so that pictures of a run directory can mark them.
    """
    check = solution.verification
    body: dict[str, Any] = {
        "name": scenario.name,
        "status": solution.status,
        "message": solution.message,
        "objective": solution.objective,
        "final_time": solution.final_time,
        "iterations": solution.iterations,
        "solve_seconds": solution.solve_seconds,
        "build_seconds": solution.build_seconds,
        "warm_start": solution.warm_start,
        "mesh": mesh_summary(scenario, solution),
        "attempts": [a.as_dict() for a in solution.attempts],
        "starts": [a.as_dict() for a in solution.starts],
        "diagnosis": list(solution.diagnosis),
        "max_abs_force": check.max_abs_force if check else None,
        "min_clearance": check.min_clearance if check else None,
        "rail_margin": check.rail_margin if check else None,
        "verification": _verification(check),
        "ipopt": ipopt_summary(solution.stats),
    }
    trajectory = getattr(analytic, "trajectory", analytic)
    body["analytic"] = _analytic_figures(scenario, trajectory) if trajectory is not None else None
    return json_ready(body)


def _analytic_figures(scenario: Scenario, trajectory: Trajectory) -> dict[str, Any]:
    """:func:`figures` of the analytic trajectory plus its ``phases`` (name, start, end [s])."""
    body = figures(scenario, trajectory)
    body["phases"] = [{"name": p.name, "start": p.start, "end": p.end} for p in trajectory.phases]
    return body


def mesh_summary(scenario: Scenario, solution: Solution) -> dict[str, Any]:
    """The mesh the solution ended on: intervals, degree, scheme, interval lengths [s].

    ``refined`` lists the start times [s] of intervals shorter than the uniform mesh's.
    """
    fractions = np.asarray(solution.fractions, dtype=float)
    body: dict[str, Any] = {
        "intervals": int(fractions.size) if fractions.size else scenario.ocp.intervals,
        "degree": scenario.ocp.degree,
        "collocation": scenario.ocp.collocation,
        "uniform": bool(fractions.size == 0 or np.ptp(fractions) < 1e-12),
    }
    if fractions.size and math.isfinite(solution.final_time):
        lengths = solution.final_time * fractions
        starts = np.concatenate([[0.0], np.cumsum(lengths)[:-1]])
        coarse = solution.final_time / scenario.ocp.intervals
        body["interval_lengths"] = [float(h) for h in lengths]
        body["refined"] = [float(t) for t in starts[lengths < coarse * (1 - 1e-9)]]
    return body


def ipopt_summary(stats: dict[str, Any]) -> dict[str, Any]:
    """Return status, iterations and wall time in function evaluations vs. in the solver [s]."""
    total = float(stats.get("t_wall_total", math.nan))
    functions = sum(float(stats.get(f"t_wall_{name}", 0.0)) for name in FUNCTION_TIMERS)
    return {
        "return_status": stats.get("return_status"),
        "iterations": stats.get("iter_count"),
        "wall_seconds": total,
        "function_seconds": functions,
        "solver_seconds": total - functions,
    }


def _verification(check: Any) -> dict[str, Any] | None:
    if check is None:
        return None
    body = check.figures()
    body.update(passed=check.passed, problems=list(check.problems))
    body["interval_defects"] = [float(v) for v in check.interval_defects]
    return body


def json_ready(value: Any) -> Any:
    """Plain Python values for strict JSON.

    Tuples and arrays as lists, numpy scalars as Python ones, non-finite floats as ``None``.
    """
    if isinstance(value, dict):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple | np.ndarray):
        return [json_ready(v) for v in value]
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        return float(value) if math.isfinite(value) else None
    return value
