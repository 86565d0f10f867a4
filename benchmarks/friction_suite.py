"""Plans with Coulomb friction: the targets against frictionless twins, and convergence.

``python benchmarks/run.py --suite friction [--quick]`` writes ``friction.json`` and
``friction.md``; the full plan of ``run.py`` runs it too.

- *targets*: every shipped friction scenario (``configs/friction_*.yaml``) solved as
  ``cartpend-ocp solve`` does (``solve_scenario``: its default warm start, the default time
  budget, every fallback), each run in a fresh process with its frictionless twin (the same
  file, every friction coefficient 0) in the next, interleaved, repeated; wall and CPU time of
  the solve including the builds, the medians and their ratio.
- *uniform*: the same scenarios with ``ocp.friction.mesh: uniform`` (the uniform mesh and its
  bisection refinement, as before friction plans): what they reach within the budget.
- *convergence*: the friction swing-up for each base mesh N, the smoothing lowered
  0.1 -> ... -> 0.001, each solve from the last: on N equal intervals (no refinement), and on
  reversal phases (``follow_reversals``, up to 4 rounds, from the last phase solution);
  objective, verified defect and intervals used, and the objective's limit as eps -> 0 by a
  least-squares fit ``J = J0 + a eps + b eps^2`` over the verified phase cells.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np
from measure import in_fresh_process

from cartpend_ocp.nlp.solvers import SolverCache
from cartpend_ocp.nlp.transcription import Structure
from cartpend_ocp.scenario.loading import load_scenario
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.solve.api import solve_scenario
from cartpend_ocp.solve.context import SolveContext
from cartpend_ocp.solve.friction import follow_reversals, with_smoothing
from cartpend_ocp.solve.guess import make_guess
from cartpend_ocp.solve.single import solve_problem

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
SCENARIOS = ("friction_swingup", "friction_course", "friction_window_stiff")
RATIO_TARGET = 3.0
"""Most wall time of a friction plan, in multiples of its frictionless twin's."""


def friction(
    repeats: int, meshes: list[int], smoothings: list[float], uniform: bool = True
) -> dict[str, Any]:
    """Every part of the suite (module docstring)."""
    out: dict[str, Any] = {"targets": targets(repeats)}
    if uniform:
        out["uniform"] = [in_fresh_process(_uniform_point, name) for name in SCENARIOS]
    out["convergence"] = [in_fresh_process(_convergence_column, n, smoothings) for n in meshes]
    return out


# --- targets ---------------------------------------------------------------------------------
def targets(repeats: int) -> list[dict[str, Any]]:
    """Each friction scenario and its twin, ``repeats`` interleaved pairs of fresh processes."""
    rows = []
    for name in SCENARIOS:
        pairs = [
            (in_fresh_process(_plan_point, name, False), in_fresh_process(_plan_point, name, True))
            for _ in range(repeats)
        ]
        rows.append(_target_row(name, pairs))
    return rows


def twin(scenario: Scenario) -> Scenario:
    """``scenario`` without friction (every coefficient 0)."""
    zero = scenario.model.friction.model_copy(
        update={
            k: 0.0 for k in ("cart_viscous", "cart_coulomb", "pendulum_viscous", "pendulum_coulomb")
        }
    )
    return scenario.with_changes(model={"friction": zero})


def _plan_point(name: str, frictionless: bool) -> dict[str, Any]:
    scenario = load_scenario(CONFIGS / f"{name}.yaml")
    if frictionless:
        scenario = twin(scenario)
    wall, cpu = time.perf_counter(), time.process_time()
    solution = solve_scenario(scenario, cache=SolverCache())
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    check = solution.verification
    record = solution.friction
    return {
        "status": solution.status,
        "objective": solution.objective,
        "final_time": solution.final_time,
        "intervals": len(solution.fractions),
        "phases": len(record.phases) if record else 0,
        "iterations": solution.iterations,
        "attempts": len(solution.attempts),
        "max_defect": check.max_defect if check else None,
        "min_clearance": check.min_clearance if check and scenario.obstacles.items else None,
        "wall": wall,
        "cpu": cpu,
        "budget": scenario.solver.time_budget,
    }


def _target_row(name: str, pairs: list[tuple[dict, dict]]) -> dict[str, Any]:
    friction_runs, twins = [p[0] for p in pairs], [p[1] for p in pairs]
    row = {"scenario": name, "friction": friction_runs[-1], "twin": twins[-1]}
    for key in ("wall", "cpu"):
        ours = statistics.median(r[key] for r in friction_runs)
        theirs = statistics.median(r[key] for r in twins)
        row[key] = {
            "friction": ours,
            "twin": theirs,
            "ratio": ours / theirs,
            "paired": [a[key] / b[key] for a, b in pairs],
            "runs": [r[key] for r in friction_runs],
        }
    row["all_solved"] = all(r["status"] == "solved" for r in friction_runs)
    row["within_budget"] = all(r["wall"] <= r["budget"] for r in friction_runs)
    return row


# --- the uniform mesh ------------------------------------------------------------------------
def _uniform_point(name: str) -> dict[str, Any]:
    scenario = load_scenario(CONFIGS / f"{name}.yaml")
    uniform = scenario.ocp.friction.model_copy(update={"mesh": "uniform"})
    scenario = scenario.with_changes(ocp={"friction": uniform})
    wall = time.perf_counter()
    solution = solve_scenario(scenario, cache=SolverCache())
    check = solution.verification
    return {
        "scenario": name,
        "status": solution.status,
        "objective": solution.objective,
        "max_defect": check.max_defect if check else None,
        "intervals": len(solution.fractions),
        "attempts": len(solution.attempts),
        "wall": time.perf_counter() - wall,
    }


# --- convergence in N and eps -----------------------------------------------------------------
def _convergence_column(intervals: int, smoothings: list[float]) -> dict[str, Any]:
    """One base mesh: the uniform chain and the phase chain down the smoothings."""
    base = load_scenario(CONFIGS / "friction_swingup.yaml").with_changes(
        ocp={"intervals": intervals}
    )
    cache = SolverCache()
    uniform = phased = None
    cells = []
    for eps in smoothings:
        scenario = with_smoothing(base, eps)
        began = time.process_time()
        uniform = _uniform_cell(scenario, uniform, cache)
        cells.append(_cell("uniform", intervals, eps, uniform, time.process_time() - began))
        began = time.process_time()
        context = SolveContext.start(scenario, cache=cache)
        plan = follow_reversals(scenario, phased or uniform, "chain", context)
        phased = plan.solution if plan.solution and plan.solution.trajectory else phased
        rounds = len(plan.attempts)
        cells.append(
            _cell("phases", intervals, eps, plan.solution, time.process_time() - began, rounds)
        )
    return {"intervals": intervals, "cells": cells}


def _uniform_cell(scenario: Scenario, previous: Any, cache: SolverCache) -> Any:
    """N equal intervals, from the previous cell's solution (the analytic start at first)."""
    context = SolveContext.start(scenario, cache=cache)
    problem = cache.problem(Structure.of(scenario))
    if previous is None:
        return solve_problem(
            problem, scenario, make_guess(scenario, "analytic"), "analytic", context
        )
    warm = scenario.with_changes(solver={"ipopt": {"mu_init": 1e-4}})
    return solve_problem(problem, warm, previous.trajectory, "chain", context)


def _cell(kind: str, intervals: int, eps: float, solution: Any, cpu: float, rounds: int = 0):
    check = solution.verification if solution else None
    return {
        "kind": kind,
        "N": intervals,
        "eps": eps,
        "status": solution.status if solution else "failed",
        "objective": solution.objective if solution else float("nan"),
        "max_defect": check.max_defect if check else None,
        "intervals": len(solution.fractions) if solution else 0,
        "final_time": solution.final_time if solution else float("nan"),
        "iterations": solution.iterations if solution else 0,
        "rounds": rounds,
        "cpu": cpu,
    }


def limits(columns: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """``J0`` of ``J = J0 + a eps + b eps^2`` fitted to each N's verified phase cells."""
    out = []
    for column in columns:
        cells = [c for c in column["cells"] if c["kind"] == "phases" and c["status"] == "solved"]
        if len(cells) < 3:
            continue
        eps = np.array([c["eps"] for c in cells])
        objective = np.array([c["objective"] for c in cells])
        b, a, j0 = np.polyfit(eps, objective, 2)
        out.append({"N": column["intervals"], "J0": j0, "a": a, "b": b, "eps": list(eps)})
    return out


# --- the report --------------------------------------------------------------------------------
def markdown(r: dict[str, Any]) -> str:
    """``friction.md``: the tables of every part."""
    parts = ["## Targets: friction plans against their frictionless twins\n", _targets_table(r)]
    if r.get("uniform"):
        parts += ["\n## The same on the uniform mesh (`ocp.friction.mesh: uniform`)\n"]
        parts += [_uniform_table(r["uniform"])]
    parts += ["\n## Convergence in N and eps (friction swing-up)\n", _convergence_tables(r)]
    return "\n".join(parts) + "\n"


def _targets_table(r: dict[str, Any]) -> str:
    lines = [
        "| scenario | status | J | N (phases) | max defect | clearance mm | wall s (twin) | "
        "wall ratio | CPU s (twin) | CPU ratio | paired wall ratios | met |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in r["targets"]:
        f, w, c = row["friction"], row["wall"], row["cpu"]
        clearance = "–" if f["min_clearance"] is None else f"{1000 * f['min_clearance']:.2f}"
        met = row["all_solved"] and row["within_budget"] and w["ratio"] <= RATIO_TARGET
        paired = ", ".join(f"{x:.1f}" for x in w["paired"])
        lines.append(
            f"| {row['scenario']} | {f['status']} | {f['objective']:.3f} | "
            f"{f['intervals']} ({f['phases']}) | {f['max_defect']:.1e} | {clearance} | "
            f"{w['friction']:.2f} ({w['twin']:.2f}) | {w['ratio']:.2f} | "
            f"{c['friction']:.2f} ({c['twin']:.2f}) | {c['ratio']:.2f} | {paired} | "
            f"{'yes' if met else 'no'} |"
        )
    return "\n".join(lines)


def _uniform_table(rows: list[dict[str, Any]]) -> str:
    lines = ["| scenario | status | closest J | its max defect | N | attempts | wall s |"]
    lines.append("|---|---|---|---|---|---|---|")
    for row in rows:
        defect = "–" if row["max_defect"] is None else f"{row['max_defect']:.1e}"
        lines.append(
            f"| {row['scenario']} | {row['status']} | {row['objective']:.3f} | {defect} | "
            f"{row['intervals']} | {row['attempts']} | {row['wall']:.1f} |"
        )
    return "\n".join(lines)


def _convergence_tables(r: dict[str, Any]) -> str:
    columns = r["convergence"]
    meshes = [c["intervals"] for c in columns]
    smoothings = sorted({c["eps"] for col in columns for c in col["cells"]}, reverse=True)
    out = []
    for kind, title in (("uniform", "N equal intervals"), ("phases", "reversal phases")):
        out += [f"**{title}**: J (verified defect, intervals used) ✓ verified\n"]
        out += ["| eps \\ N | " + " | ".join(map(str, meshes)) + " |"]
        out += ["|---|" + "---|" * len(meshes)]
        for eps in smoothings:
            cells = []
            for col in columns:
                cell = next(c for c in col["cells"] if c["kind"] == kind and c["eps"] == eps)
                defect = "–" if cell["max_defect"] is None else f"{cell['max_defect']:.0e}"
                mark = "✓" if cell["status"] == "solved" else "✗"
                cells.append(f"{cell['objective']:.3f} ({defect}, {cell['intervals']}) {mark}")
            out.append(f"| {eps:g} | " + " | ".join(cells) + " |")
        out.append("")
    out.append(
        "**eps -> 0** (least squares `J = J0 + a eps + b eps^2` over the verified phase cells)\n"
    )
    for fit in limits(columns):
        used = ", ".join(f"{e:g}" for e in fit["eps"])
        out.append(f"- N = {fit['N']}: J0 = {fit['J0']:.3f}, a = {fit['a']:.2f} (eps = {used})")
    return "\n".join(out)
