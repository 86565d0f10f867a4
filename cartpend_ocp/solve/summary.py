"""The body of ``summary.json``: a solution's figures beside the analytic trajectory's.

Both trajectories are judged by the same code (:func:`cartpend_ocp.check.figures.figures`);
the ``analytic`` block adds what the analytic method says of itself
(:func:`cartpend_ocp.seed.method.describe`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from cartpend_ocp.check.figures import figures
from cartpend_ocp.check.reversals import find_reversals, friction_joints
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.seed.method import describe, phases_of
from cartpend_ocp.solve.result import FrictionRecord, Solution

FUNCTION_TIMERS = ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l", "nlp_grad")
FIGURE_KEYS = (
    "duration",
    "objective",
    "max_abs_force",
    "rail_margin",
    "rail_excursion",
    "min_clearance",
    "max_defect",
    "feasible",
    "violations",
    "problems",
)
"""The keys of :func:`cartpend_ocp.check.figures.figures`: the analytic block has them, null
(``feasible`` false, ``problems`` empty) when the method made no trajectory."""


def summarise(scenario: Scenario, solution: Solution, analytic: Any) -> dict[str, Any]:
    """The body of ``summary.json`` (``docs/run-directory.md``), JSON-ready.

    Plain floats, ``None`` for nan.

    ``analytic`` is what :func:`cartpend_ocp.seed.method.analytic_solution` returns, a bare
    :class:`Trajectory`, or ``None`` (:func:`analytic_block`).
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
        "friction": friction_summary(scenario, solution),
    }
    body["analytic"] = analytic_block(scenario, analytic)
    return json_ready(body)


def analytic_block(scenario: Scenario, analytic: Any) -> dict[str, Any] | None:
    """The ``analytic`` block of ``summary.json`` (``docs/run-directory.md``).

    The method's facts (:func:`~cartpend_ocp.seed.method.describe`: ``method``, ``status``,
    ``reason``, ``forces_from``, phase forces, carry durations...), the trajectory's
    :func:`figures` and its ``phases`` (name, start, end [s], for the pictures). With a
    trajectory ``status`` is the verification's verdict: ``feasible`` when it passed, else
    ``infeasible`` with the reason; without one, the figures are null and ``status`` says
    why (``no_angle``, ``not_applicable``). A bare :class:`Trajectory` gets figures and
    phases only; ``None`` gives ``None``.
    """
    if analytic is None:
        return None
    if isinstance(analytic, Trajectory):
        return {**figures(scenario, analytic), "phases": phases_of(analytic)}
    facts = describe(analytic)
    trajectory = analytic.trajectory
    if trajectory is None:
        judged = {**dict.fromkeys(FIGURE_KEYS), "feasible": False, "problems": []}
    else:
        judged = figures(scenario, trajectory)
        passed = bool(judged["feasible"])
        facts["status"] = "feasible" if passed else "infeasible"
        facts["reason"] = "" if passed else facts["reason"] or "; ".join(judged["problems"])
    head = {key: facts.pop(key) for key in ("method", "status", "reason")}
    return {**head, **judged, "phases": phases_of(trajectory), **facts}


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


def friction_summary(scenario: Scenario, solution: Solution) -> dict[str, Any] | None:
    """How a plan with Coulomb friction was solved, and the reversals of its trajectory.

    ``mesh``, ``smoothing_path``, ``phases``, ``cuts`` (time, joint, layer), ``rounds``
    (:class:`~cartpend_ocp.solve.result.FrictionRecord`) and ``reversals``: every velocity
    reversal of the returned trajectory (time [s], joint, layer [s], ``interior``: False for a
    start or goal at rest). None for a scenario without Coulomb friction.
    """
    if not friction_joints(scenario):
        return None
    record = solution.friction or FrictionRecord(mesh=scenario.ocp.friction.mesh)
    body = record.as_dict()
    found = find_reversals(scenario, solution.trajectory) if solution.trajectory else ()
    body["reversals"] = [
        {"time": r.time, "joint": r.joint, "layer": r.layer, "interior": r.interior} for r in found
    ]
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
