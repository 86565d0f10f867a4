"""A markdown report of run directories: analytic against optimal, with the pictures.

:func:`write_report` reads each run directory's ``summary.json`` and ``config.yaml`` and writes
one table row per trajectory (status, final time, objective, peak force, rail margin, least
clearance, limit violations; the analytic row names its method and, without a trajectory, why
there is none) and, per scenario, the analytic method's verdict beside the optimum (the two
costs, or why the method does not apply) and the PNGs under ``plots/`` linked by relative path,
so the report can be opened where it lies (CI artefact, local ``report/``).
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from cartpend_ocp.scenario.loading import load_scenario
from cartpend_ocp.scenario.schema import Scenario

COLUMNS = (
    "scenario",
    "trajectory",
    "status",
    "T [s]",
    "objective",
    "peak \\|F\\| [N]",
    "rail margin [mm]",
    "least clearance [mm]",
    "violations",
)
VERIFICATION = ("passed", "max_defect", "min_clearance", "rail_margin", "boundary_error")
"""Entries of ``summary.json``'s ``verification`` quoted under each scenario."""
PICTURES = ("time_series.png", "geometry.png", "phase.png", "friction.png", "animation.gif")


def limit_excess(scenario: Scenario, figures: Mapping[str, Any]) -> dict[str, float]:
    """How far a trajectory's figures break the scenario's limits (0 where they hold).

    Parameters
    ----------
    scenario : the limits: force [N], clearance [m].
    figures : ``max_abs_force`` [N], ``rail_margin`` [m] (negative outside the rail) and
        ``min_clearance`` [m] (least rod-obstacle distance), as in ``summary.json``.

    Returns
    -------
    ``{"rail": m, "force": N, "clearance": m}``, each the excess beyond the limit, >= 0.
    """
    margin = _number(figures.get("rail_margin"))
    force = _number(figures.get("max_abs_force"))
    clearance = _number(figures.get("min_clearance"))
    required = scenario.obstacles.clearance if scenario.obstacles.items else None
    return {
        "rail": max(0.0, -margin) if margin is not None else 0.0,
        "force": max(0.0, force - scenario.limits.force) if force is not None else 0.0,
        "clearance": max(0.0, required - clearance)
        if required is not None and clearance is not None
        else 0.0,
    }


def describe_violations(found: Mapping[str, float], tolerance: float = 5e-5) -> str:
    """``rail +12.3 mm, force +1.2 N`` or ``none`` (amounts below ``tolerance`` ignored)."""
    parts = []
    if found.get("rail", 0.0) > tolerance:
        parts.append(f"rail +{1000 * found['rail']:.1f} mm")
    if found.get("force", 0.0) > tolerance:
        parts.append(f"force +{found['force']:.2f} N")
    if found.get("clearance", 0.0) > tolerance:
        parts.append(f"clearance -{1000 * found['clearance']:.1f} mm")
    if found.get("duration", 0.0) > tolerance:
        parts.append(f"duration {found['duration']:.3f} s outside the bounds")
    if found.get("boundary", 0.0) > 1e-4:
        parts.append(f"start/goal missed by {found['boundary']:.2g} (worst state component, SI)")
    return ", ".join(parts) or "none"


def table_rows(run_dir: str | Path) -> list[tuple[str, ...]]:
    """The optimal and the analytic row of one run directory."""
    run_dir = Path(run_dir)
    scenario = load_scenario(run_dir / "config.yaml")
    summary = json.loads((run_dir / "summary.json").read_text())
    rows = [_row(scenario, "optimal", summary, str(summary.get("status", "?")))]
    analytic = summary.get("analytic")
    if analytic:
        method = analytic.get("method")
        which = f"analytic ({method})" if method else "analytic"
        row = _row(scenario, which, analytic, str(analytic.get("status") or _feasibility(analytic)))
        if method and not analytic.get("phases"):
            row = (*row[:-1], "— (no trajectory)")
        rows.append(row)
    return rows


def analytic_verdict(summary: Mapping[str, Any]) -> str:
    """One sentence on the analytic trajectory of a run beside its optimum.

    Its method and status with both costs when it has a trajectory; otherwise why the method
    does not apply (the block's ``reason``). Empty without an ``analytic`` block.
    """
    analytic = summary.get("analytic") or {}
    if not analytic:
        return ""
    method = analytic.get("method")
    named = f"Analytic trajectory ({method} method)" if method else "Analytic trajectory"
    if method and not analytic.get("phases"):
        return f"{named}: none, {analytic.get('status')}: {analytic.get('reason')}."
    mine, theirs = _number(summary.get("objective")), _number(analytic.get("objective"))
    text = f"{named}: {analytic.get('status') or _feasibility(analytic)}"
    if mine is not None and theirs is not None:
        text += f", objective {theirs:.4g} against the optimum's {mine:.4g}"
        if mine > 0:
            text += f" ({theirs / mine:.2f} times)"
    reason = analytic.get("reason")
    return f"{text}: {reason}." if reason else f"{text}."


def _feasibility(analytic: Mapping[str, Any]) -> str:
    return {True: "feasible", False: "infeasible"}.get(analytic.get("feasible"), "computed")


def write_report(run_dirs: Iterable[str | Path], path: str | Path) -> Path:
    """Write the markdown report of ``run_dirs`` to ``path`` and return the path.

    Parameters
    ----------
    run_dirs : run directories (``docs/run-directory.md``), one per scenario.
    path : the markdown file; its parent is created. Pictures are linked relative to it.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    run_dirs = [Path(d) for d in run_dirs]
    lines = ["# cartpend_ocp: analytic against optimal", "", *_table(run_dirs), ""]
    for run_dir in run_dirs:
        lines.extend(_section(run_dir, path.parent))
    path.write_text("\n".join(lines) + "\n")
    return path


def _row(
    scenario: Scenario, which: str, figures: Mapping[str, Any], status: str
) -> tuple[str, ...]:
    found = {**limit_excess(scenario, figures), **(figures.get("violations") or {})}
    duration = figures.get("final_time", figures.get("duration"))
    return (
        scenario.name,
        which,
        status,
        _format(duration, "{:.3f}"),
        _format(figures.get("objective"), "{:.4g}"),
        _format(figures.get("max_abs_force"), "{:.2f}"),
        _format(_scaled(figures.get("rail_margin")), "{:.1f}"),
        _format(_scaled(figures.get("min_clearance")), "{:.1f}"),
        describe_violations(found),
    )


def _table(run_dirs: list[Path]) -> list[str]:
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for run_dir in run_dirs:
        lines.extend("| " + " | ".join(row) + " |" for row in table_rows(run_dir))
    return lines


def _section(run_dir: Path, base: Path) -> list[str]:
    summary = json.loads((run_dir / "summary.json").read_text())
    lines = [f"## {summary.get('name', run_dir.name)}", ""]
    verification = summary.get("verification") or {}
    if verification:
        described = ", ".join(
            f"{key} = {_format(verification.get(key), '{:.3g}')}" for key in VERIFICATION
        )
        lines += [f"Verification of the optimum by re-simulation: {described}.", ""]
    verdict = analytic_verdict(summary)
    if verdict:
        lines += [verdict, ""]
    for name in PICTURES:
        picture = run_dir / "plots" / name
        if picture.exists():
            relative = Path(os.path.relpath(picture, base)).as_posix()
            lines += [f"![{summary.get('name', run_dir.name)}: {picture.stem}]({relative})", ""]
    return lines


def _number(value: Any) -> float | None:
    return float(value) if isinstance(value, int | float) and not isinstance(value, bool) else None


def _scaled(value: Any, factor: float = 1000.0) -> float | None:
    number = _number(value)
    return None if number is None else number * factor


def _format(value: Any, pattern: str) -> str:
    number = _number(value)
    if number is None:
        return "—" if value is None else str(value)
    return pattern.format(number)
