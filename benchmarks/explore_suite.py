"""The explore benchmark (``python benchmarks/run.py --suite explore``): re-plan latency per
slider step of notebook 7's panel.

For Kelly's swing-up and the default obstacle course, a scripted sequence of slider moves: each
knob of :mod:`cartpend_ocp.explore.knobs` in :data:`SEQUENCES` moved by ``STEPS`` slider steps
(a short drag, released) and then back, one :func:`cartpend_ocp.explore.replan` per release,
each from the previous plan, on one solver cache. Per step: the re-plan's solve (wall time),
the whole step (the solve, the analytic trajectory, the status), the two pictures the panel
redraws (geometry and time series, rendered to PNG), Ipopt's iterations, where the solve
started, the solvers built. Reported: median and worst over the sequence, the first step
apart (it builds the warm-start solver), and that no solver was built twice.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path
from typing import Any

from cartpend_ocp.explore import ExploreSettings, knobs_of, rebuilt, replan, start
from cartpend_ocp.explore.figures import geometry_figure, png, series_figure
from cartpend_ocp.scenario.loading import load_scenario

ROOT = Path(__file__).resolve().parents[1]
FILES = {"kelly": "kelly_swingup.yaml", "course": "obstacle_course.yaml"}
SEQUENCES = {
    "kelly": (
        "model.pendulum_mass", "model.cart_mass", "model.rod_length", "limits.force",
        "limits.rail.right", "limits.rail.left",
    ),
    "course": (
        "model.pendulum_mass", "model.cart_mass", "model.rod_length", "limits.force",
        "limits.rail.right", "limits.rail.left", "obstacles.clearance", "obstacles.1.x",
        "obstacles.1.height", "obstacles.2.y", "obstacles.2.radius",
    ),
}  # fmt: skip
"""The knobs moved, in order, per case."""
QUICK = 1
"""Knobs per case in the quick plan (the first of each sequence: the pendulum's mass)."""
STEPS = 5
"""Slider steps per move (a range is 200 steps: a move is 2.5 % of it)."""
TOWARDS_LOW = ("limits.force", "limits.rail.right", "obstacles.2.y")
"""Knobs moved down first (a tighter limit, the ball lowered towards the path)."""
BUDGET = 10.0
"""Seconds a re-plan may take (the panel's default)."""


def explore(quick: bool = False) -> dict[str, Any]:
    """Both cases of the module docstring."""
    return {case: sequence(case, SEQUENCES[case][: QUICK if quick else None]) for case in FILES}


def sequence(case: str, keys: tuple[str, ...]) -> dict[str, Any]:
    """The case's slider moves, each there and back, measured step by step."""
    scenario = load_scenario(ROOT / "configs" / FILES[case])
    begin = time.perf_counter()
    state = start(scenario, ExploreSettings(time_budget=BUDGET))
    first_plan = time.perf_counter() - begin
    knobs = {knob.key: knob for knob in knobs_of(scenario)}
    steps = []
    for key in keys:
        knob = knobs[key]
        delta = STEPS * knob.step * (-1 if key in TOWARDS_LOW else 1)
        for value in (knob.value + delta, knob.value):
            state, row = _timed_step(state, key, value)
            steps.append(row)
    return {
        "first_plan_seconds": first_plan,
        "steps": steps,
        "summary": summary(steps),
        "rebuilt": rebuilt(state.cache),
    }


def _timed_step(state, key: str, value: float):
    began = time.perf_counter()
    state = replan(state, {key: value})
    stepped = time.perf_counter()
    geometry, series = png(geometry_figure(state)), png(series_figure(state))
    drawn = time.perf_counter()
    step = state.last
    solution = step.solution
    row = {
        "key": key,
        "value": value,
        "status": step.status,
        "solve_seconds": step.seconds,
        "step_seconds": stepped - began,
        "draw_seconds": drawn - stepped,
        "iterations": solution.iterations if solution else 0,
        "warm_start": solution.warm_start if solution else "",
        "builds": step.builds,
        "png_bytes": len(geometry) + len(series),
    }
    return state, row


def summary(steps: list[dict[str, Any]]) -> dict[str, Any]:
    """Median and worst of the steps' times; the first step apart."""
    rest = steps[1:]

    def spread(name: str, rows: list[dict[str, Any]]) -> dict[str, float]:
        values = [r[name] for r in rows]
        return {"median": statistics.median(values), "worst": max(values)}

    return {
        "steps": len(steps),
        "verified": sum(r["status"] == "solved" for r in steps),
        "from_neighbour": sum(r["warm_start"] == "neighbour" for r in steps),
        "solve": spread("solve_seconds", steps),
        "solve_after_first": spread("solve_seconds", rest) if rest else None,
        "with_pictures": spread_total(steps),
        "iterations": spread("iterations", steps),
        "first_step": {k: steps[0][k] for k in ("solve_seconds", "builds", "iterations")},
        "builds_after_first": sum(r["builds"] for r in rest),
    }


def spread_total(steps: list[dict[str, Any]]) -> dict[str, float]:
    """Median and worst of a whole slider step: the re-plan's step and its two pictures."""
    totals = [r["step_seconds"] + r["draw_seconds"] for r in steps]
    return {"median": statistics.median(totals), "worst": max(totals)}


# --- the report ------------------------------------------------------------------------------
def markdown(r: dict[str, Any]) -> str:
    """The explore section of the benchmark report."""
    head = [
        "case", "slider steps", "verified", "from the previous plan", "re-plan median [s]",
        "re-plan worst [s]", "worst after the first [s]", "with analytic and pictures: median / "
        "worst [s]", "Ipopt iterations median / worst", "solvers built (first step / after)",
        "built twice",
    ]  # fmt: skip
    rows = []
    for case, c in r.items():
        s = c["summary"]
        after = s["solve_after_first"]["worst"] if s["solve_after_first"] else float("nan")
        rows.append([
            case, s["steps"], s["verified"], s["from_neighbour"], f"{s['solve']['median']:.3f}",
            f"{s['solve']['worst']:.3f}", f"{after:.3f}",
            f"{s['with_pictures']['median']:.2f} / {s['with_pictures']['worst']:.2f}",
            f"{s['iterations']['median']:g} / {s['iterations']['worst']:g}",
            f"{s['first_step']['builds']} / {s['builds_after_first']}", c["rebuilt"],
        ])  # fmt: skip
    lines = ["## Explore (notebook 7): re-plan latency per slider step\n", _table(head, rows)]
    for case, c in r.items():
        worst = max(c["steps"], key=lambda row: row["solve_seconds"])
        lines.append(
            f"\n{case}: first plan {c['first_plan_seconds']:.2f} s; slowest step "
            f"{worst['key']} = {worst['value']:.4g} ({worst['solve_seconds']:.2f} s, "
            f"{worst['iterations']} iterations, {worst['status']})."
        )
    return "\n".join(lines) + "\n"


def _table(head: list[str], rows: list[list[Any]]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    lines += ["| " + " | ".join(str(x) for x in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"
