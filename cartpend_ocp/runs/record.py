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
from cartpend_ocp.physics.files import read_limited
from cartpend_ocp.physics.trajectory import Phase, Trajectory
from cartpend_ocp.runs.layout import CONFIG, MAX_SUMMARY_BYTES, PLOTS, SUMMARY
from cartpend_ocp.scenario.errors import ScenarioError, in_file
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


class DamagedRunError(ValueError):
    """A run directory whose files cannot be read back; ``problems`` names each file."""

    def __init__(self, problems: list[str]) -> None:
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


def load_run(run_dir: str | Path) -> RunRecord:
    """Read a run directory: config, trajectories (labelled), summary, analytic phases.

    Raises
    ------
    DamagedRunError
        Naming the file, for a ``config.yaml`` that is not a valid scenario, a ``summary.json``
        that is not a JSON object, a trajectory CSV that does not read.
    """
    run_dir = Path(run_dir)
    config = run_dir / CONFIG
    try:
        scenario = load_scenario(config)
    except ScenarioError as err:
        raise DamagedRunError([in_file(config, line) for line in err.problems]) from None
    summary = _read_summary(run_dir / SUMMARY)
    try:
        optimal = _read_trajectory(run_dir / "trajectory.csv", "optimal", scenario)
        analytic = _read_trajectory(run_dir / "analytic.csv", "analytic", scenario)
    except ValueError as err:  # the message names the file and the line
        raise DamagedRunError([str(err)]) from None
    if analytic is not None:
        analytic = _with_phases(analytic, scenario, summary)
    return RunRecord(run_dir, scenario, optimal, analytic, summary)


def _read_summary(path: Path) -> dict[str, Any]:
    """``summary.json`` as a mapping ({} when absent); :class:`DamagedRunError` when unreadable."""
    if not path.exists():
        return {}
    try:
        data = json.loads(read_limited(path, MAX_SUMMARY_BYTES, "summary.json"))
    except json.JSONDecodeError as err:
        raise DamagedRunError([f"{path}: line {err.lineno}: {err.msg} (not valid JSON)"]) from None
    except (OSError, ValueError, RecursionError) as err:
        reason = getattr(err, "strerror", None) or str(err).removeprefix(f"{path}: ")
        raise DamagedRunError([f"{path}: cannot be read ({reason})"]) from None
    if not isinstance(data, dict):
        raise DamagedRunError([f"{path}: not a JSON object"])
    return data


def plots_folder(run: RunRecord) -> Path:
    """The run's ``plots/`` (:class:`DamagedRunError` when a file has its name)."""
    plots = run.path / PLOTS
    if plots.exists() and not plots.is_dir():
        raise DamagedRunError([f"{plots}: exists and is not a folder"])
    return plots


def plot_run(run_dir: str | Path) -> list[Path]:
    """Write ``plots/time_series.png``, ``plots/geometry.png``, ``plots/phase.png``.

    With friction in the model also ``plots/friction.png`` (:func:`plot_run_friction`).

    Returns
    -------
    The paths written, in that order; none when the run has no trajectory.

    Raises
    ------
    DamagedRunError
        For a run directory whose files cannot be read back (:func:`load_run`), or a file
        where ``plots/`` should be.
    """
    run = load_run(run_dir)
    if not run.trajectories:
        return []
    plots = plots_folder(run)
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
    """The seed's three phases, for a run directory whose summary does not list them.

    Only run directories from before the summary stored the phases lack them, and those were
    written by the seed's three-phase method.
    """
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
    target = plots_folder(run) / f"animation.{fmt}"
    return animate(run.scenario, shown, target, speed=speed, fps=fps, others=others)
