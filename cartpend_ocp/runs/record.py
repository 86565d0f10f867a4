"""Run directories read back: their scenario, trajectories and summary, and their pictures.

:func:`load_run` reads what :mod:`cartpend_ocp.runs.rundir` wrote into a :class:`RunRecord`;
:func:`plot_run` draws its pictures (:mod:`cartpend_ocp.viz`) into ``plots/``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from cartpend_ocp.physics.dense import with_simulated_sampler
from cartpend_ocp.physics.trajectory import Phase, Trajectory
from cartpend_ocp.scenario.loading import load_scenario
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.viz.animation import animate
from cartpend_ocp.viz.friction import plot_friction
from cartpend_ocp.viz.geometry import plot_geometry
from cartpend_ocp.viz.phase import plot_phase
from cartpend_ocp.viz.time_series import plot_time_series


# --- run directories --------------------------------------------------------------------------
@dataclass(frozen=True)
class RunRecord:
    """The contents of a run directory (``docs/run-directory.md``); absent parts are None/empty."""

    path: Path
    scenario: Scenario
    optimal: Trajectory | None = None
    analytic: Trajectory | None = None
    summary: dict[str, Any] = field(default_factory=dict)

    @property
    def trajectories(self) -> tuple[Trajectory, ...]:
        """The optimal and the analytic trajectory, those present."""
        return tuple(t for t in (self.optimal, self.analytic) if t is not None)


def load_run(run_dir: str | Path) -> RunRecord:
    """Read a run directory: config, trajectories (labelled), summary, analytic phases."""
    run_dir = Path(run_dir)
    scenario = load_scenario(run_dir / "config.yaml")
    summary_file = run_dir / "summary.json"
    summary = json.loads(summary_file.read_text()) if summary_file.exists() else {}
    optimal = _read_trajectory(run_dir / "trajectory.csv", "optimal", scenario)
    analytic = _read_trajectory(run_dir / "analytic.csv", "analytic", scenario)
    if analytic is not None:
        analytic = _with_phases(analytic, scenario, summary)
    return RunRecord(run_dir, scenario, optimal, analytic, summary)


def plot_run(run_dir: str | Path) -> list[Path]:
    """Write ``plots/time_series.png``, ``plots/geometry.png``, ``plots/phase.png``.

    With friction in the model also ``plots/friction.png`` (:func:`plot_run_friction`).

    Returns
    -------
    The paths written, in that order.
    """
    run = load_run(run_dir)
    if not run.trajectories:
        return []
    plots = run.path / "plots"
    written = []
    for name, plot in (
        ("time_series", plot_time_series),
        ("geometry", plot_geometry),
        ("phase", plot_phase),
    ):
        target = plots / f"{name}.png"
        plot(run.scenario, run.trajectories, target)
        written.append(target)
    if has_friction(run.scenario):
        written.append(plot_run_friction(run))
    return written


def has_friction(scenario: Scenario) -> bool:
    """True when any friction coefficient of the scenario's model is not 0."""
    fr = scenario.model.friction
    return any(
        c != 0.0
        for c in (fr.cart_viscous, fr.cart_coulomb, fr.pendulum_viscous, fr.pendulum_coulomb)
    )


def plot_run_friction(run: RunRecord) -> Path:
    """``plots/friction.png``: friction against time, the reversals and the mesh marked.

    The defects are ``summary.json``'s where it has them for the first trajectory drawn.
    """
    target = run.path / "plots" / "friction.png"
    defects = (run.summary.get("verification") or {}).get("interval_defects")
    if run.optimal is None or defects is None or len(defects) != run.optimal.t.size - 1:
        defects = None
    plot_friction(run.scenario, run.trajectories, target, defects=defects)
    return target


def _read_trajectory(path: Path, label: str, scenario: Scenario) -> Trajectory | None:
    if not path.exists():
        return None
    trajectory = Trajectory.read_csv(path, label=label)
    return with_simulated_sampler(scenario.model.to_model(), trajectory)


def _with_phases(analytic: Trajectory, scenario: Scenario, summary: dict) -> Trajectory:
    """The analytic trajectory with its phases: from summary.json, else recomputed."""
    stored = (summary.get("analytic") or {}).get("phases")
    if stored:
        phases = tuple(Phase(p["name"], float(p["start"]), float(p["end"])) for p in stored)
    else:
        phases = _recompute_phases(scenario)
    return replace(analytic, phases=phases)


def _recompute_phases(scenario: Scenario) -> tuple[Phase, ...]:
    try:
        from cartpend_ocp.seed.analytic import analytic_trajectory

        return analytic_trajectory(scenario).trajectory.phases
    except (ImportError, ValueError):
        return ()


def animate_run(
    run_dir: str | Path, *, speed: float = 1.0, fps: float = 25, fmt: str = "gif"
) -> Path:
    """Animate a run directory's optimal trajectory (the analytic one faintly behind it).

    Falls back to the analytic trajectory where no optimal one was written. Writes
    ``RUN_DIR/plots/animation.<fmt>`` and returns its path.
    """
    run = load_run(run_dir)
    if not run.trajectories:
        raise FileNotFoundError(f"{run.path}: neither trajectory.csv nor analytic.csv")
    shown, *others = run.trajectories
    target = run.path / "plots" / f"animation.{fmt}"
    return animate(run.scenario, shown, target, speed=speed, fps=fps, others=others)
