"""Where friction acts: velocities, friction forces, the mesh and its defects against time.

:func:`plot_friction` draws, for a scenario with friction, the cart velocity and the pendulum
rate with their reversals marked (:func:`~cartpend_ocp.check.reversals.find_reversals`: solid
where the reversal sits on a mesh node, as a reversal mesh pins it, dotted inside an
interval), the friction force on the cart ``B_c(dx)`` [N] and the torque on the pendulum
``B_p(dtheta)`` [mN m] with their Coulomb levels, and the first trajectory's mesh: each
interval's length and its verified defect against the tolerance. Only the first trajectory's
reversals and mesh are drawn; the others' velocities and friction are overlaid.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib as mpl
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from cartpend_ocp.check.reversals import Reversal, find_reversals
from cartpend_ocp.check.verification import DEFAULT_TOLERANCES, interval_defects
from cartpend_ocp.physics.dense import dense_times
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.viz.style import (
    LIMIT_COLOR,
    RC,
    new_figure,
    save,
    trajectory_style,
    unique_legend,
)
from cartpend_ocp.viz.time_series import frame_panel

JOINT_COLORS = {"cart": "#2a9d3f", "pendulum": "#8e44ad"}
"""Colours of each joint's reversal marks and friction curves."""
AT_NODE = 1e-9
"""A reversal within this [s] of a mesh node is drawn as sitting on it."""
UNITS = ("m/s", "rad/s", "N", "mN m")
"""Units of the velocity and friction panels, row by row."""


def plot_friction(
    scenario: Scenario,
    trajectories: Sequence[Trajectory],
    path: str | Path | None = None,
    *,
    defects: Sequence[float] | None = None,
) -> Figure:
    """Velocities with their reversals, friction forces, mesh and defects against time.

    Parameters
    ----------
    scenario : the scenario (friction coefficients and smoothing, tolerances' context).
    trajectories : drawn in order; the first's reversals, mesh and defects are shown.
    path : PNG to write, or None.
    defects : (N,) the first trajectory's verified interval defects (``summary.json``'s
        ``verification.interval_defects``); None: computed here.

    Returns
    -------
    The figure: a 3 x 2 grid of ``dx`` and ``dtheta``, ``B_c(dx)`` and ``B_p(dtheta)``, the
    interval lengths [ms] and the interval defects, against time [s].
    """
    first = trajectories[0]
    found = find_reversals(scenario, first, dense_times(first))  # the pictures' own samples
    if defects is None:
        defects = interval_defects(scenario.model.to_model(), first)
    with mpl.rc_context(RC):
        figure = new_figure(12, 9.5)
        axes = figure.subplots(3, 2, sharex=True)
        styles = [trajectory_style(t, k) for k, t in enumerate(trajectories)]
        shown = [_friction_series(scenario, t) for t in trajectories]
        for (t, values), style in zip(shown, styles, strict=True):
            for ax, series in zip(axes[:2].ravel(), values, strict=True):
                ax.plot(t, series, **style)
        for k, (ax, unit) in enumerate(zip(axes[:2].ravel(), UNITS, strict=True)):
            others = [(v[k], style) for (_, v), style in zip(shown[1:], styles[1:], strict=True)]
            frame_panel(ax, shown[0][1][k], others, unit=unit)
        for column, joint in enumerate(("cart", "pendulum")):
            _mark_reversals(axes[:2, column], first, [r for r in found if r.joint == joint], joint)
        _draw_mesh(axes[2], first, np.asarray(defects, dtype=float), found)
        _label(axes, scenario)
        figure.suptitle(_title(scenario, first, found))
        handles, labels = unique_legend(axes.ravel())
        figure.legend(handles, labels, loc="outside lower center", ncol=min(len(labels), 5))
        return save(figure, path)


def _friction_series(
    scenario: Scenario, trajectory: Trajectory
) -> tuple[np.ndarray, list[np.ndarray]]:
    """Dense times and ``dx``, ``dtheta``, ``B_c(dx)`` [N], ``B_p(dtheta)`` [mN m] there."""
    t = dense_times(trajectory)
    states = trajectory.state_at(t)
    friction = scenario.model.to_model().friction
    dx, dtheta = states[:, 2], states[:, 3]
    return t, [dx, dtheta, friction.cart(dx), 1000 * friction.pendulum(dtheta)]


def _mark_reversals(
    axes: Sequence[Axes], trajectory: Trajectory, found: Sequence[Reversal], joint: str
) -> None:
    """A vertical line per reversal: solid on a mesh node, dotted inside an interval."""
    for reversal in found:
        on_node = np.min(np.abs(trajectory.t - reversal.time)) <= AT_NODE
        style = {
            "color": JOINT_COLORS[joint],
            "linewidth": 1.0,
            "alpha": 0.75,
            "linestyle": "-" if on_node else ":",
            "label": f"{joint} reversal " + ("on a node" if on_node else "inside an interval"),
        }
        for ax in axes:
            ax.axvline(reversal.time, **style)


def _draw_mesh(
    axes: Sequence[Axes], trajectory: Trajectory, defects: np.ndarray, found: Sequence[Reversal]
) -> None:
    """Interval lengths [ms] and verified defects, each at its interval, log scales."""
    t = trajectory.t
    lengths = 1000 * np.diff(t)
    axes[0].stairs(lengths, t, color="0.25", linewidth=1.2, label="mesh interval")
    axes[0].set_yscale("log")
    axes[0].set_ylim(0.5 * lengths.min(), 2.0 * lengths.max())  # a uniform mesh: a flat line
    middles = 0.5 * (t[1:] + t[:-1])
    tolerance = DEFAULT_TOLERANCES.defect
    bad = defects > tolerance
    shown = np.maximum(defects, 1e-12)
    axes[1].semilogy(middles[~bad], shown[~bad], ".", color="0.25", markersize=3.5)
    if bad.any():
        axes[1].semilogy(middles[bad], shown[bad], "x", color=LIMIT_COLOR, label="defect too large")
    axes[1].axhline(tolerance, color=LIMIT_COLOR, linestyle=":", linewidth=1.6, label="tolerance")
    for reversal in found:
        for ax in axes:
            ax.axvline(reversal.time, color=JOINT_COLORS[reversal.joint], linewidth=0.6, alpha=0.4)


def _label(axes: np.ndarray, scenario: Scenario) -> None:
    fr = scenario.model.friction
    axes[0, 0].set_ylabel("cart velocity dx [m/s]")
    axes[0, 1].set_ylabel("pendulum rate dθ [rad/s]")
    axes[1, 0].set_ylabel("cart friction B_c(dx) [N]")
    axes[1, 1].set_ylabel("pendulum friction B_p(dθ) [mN m]")
    axes[2, 0].set_ylabel("interval length [ms]")
    axes[2, 1].set_ylabel("interval defect")
    for ax in axes[0]:
        ax.axhline(0.0, color="black", linewidth=0.8)
    for ax, level in ((axes[1, 0], fr.cart_coulomb), (axes[1, 1], 1000 * fr.pendulum_coulomb)):
        ax.axhline(0.0, color="black", linewidth=0.8)
        for sign in (-1, 1):
            if level > 0:
                ax.axhline(sign * level, color="0.5", linestyle="--", linewidth=0.9)
    for ax in axes[2]:
        ax.set_xlabel("time t [s]")


def _title(scenario: Scenario, trajectory: Trajectory, found: Sequence[Reversal]) -> str:
    inner = [r for r in found if r.interior]
    on_nodes = sum(np.min(np.abs(trajectory.t - r.time)) <= AT_NODE for r in inner)
    eps = scenario.model.friction.smoothing
    return (
        f"{scenario.name}: friction against time ({len(inner)} velocity reversals, "
        f"{on_nodes} on mesh nodes; Coulomb smoothing {eps:g}, {trajectory.t.size - 1} intervals)"
    )
