"""An animation of one closed-loop run of a tracking Monte Carlo beside the plan it tracks.

The run (the one that came closest to an obstacle, else to a rail end) moves as the rig; the
plan's rod and bob move faintly beside it at the same time (the ghost of
:class:`~cartpend_ocp.viz.animation.Scene`), and the plan's bob path is drawn behind.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cartpend_ocp.control.gains import GainTable
from cartpend_ocp.control.montecarlo import MonteCarlo
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.viz.animation import animate


def shown_run(mc: MonteCarlo) -> int:
    """The closed-loop run to animate: the least clearance, else the least rail margin."""
    runs = mc.closed
    if np.all(np.isfinite(runs.clearance)):
        return int(np.argmin(runs.clearance))
    return int(np.argmin(runs.rail_margin))


def run_trajectory(mc: MonteCarlo, table: GainTable, run: int) -> Trajectory:
    """Closed-loop run ``run`` as a trajectory: its states at the samples and the force held."""
    runs = mc.closed
    if runs.states is None or runs.forces is None:
        raise ValueError("the Monte Carlo kept no states: run it with keep=True")
    t = np.append(table.t, table.t[-1] + table.period)
    force = np.append(runs.forces[run], runs.forces[run][-1])
    return Trajectory(t, runs.states[run], force, label=f"closed loop (run {run})")


def animate_closed_loop(
    scenario: Scenario,
    plan: Trajectory,
    mc: MonteCarlo,
    table: GainTable,
    path: str | Path,
    *,
    run: int | None = None,
    fps: float = 25,
    dpi: float = 80,
) -> Path:
    """Write a GIF (or MP4) of closed-loop run ``run`` beside ``plan``; returns its path.

    The run is :func:`shown_run`'s unless given.
    """
    shown = run_trajectory(mc, table, shown_run(mc) if run is None else run)
    plan = plan.with_label("plan")
    return animate(scenario, shown, path, fps=fps, others=(plan,), ghost=plan, dpi=dpi)
