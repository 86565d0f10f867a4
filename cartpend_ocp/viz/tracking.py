"""Pictures of a tracking Monte Carlo: the funnel, the errors, the force, the distributions.

Each function returns a :class:`~matplotlib.figure.Figure` on its own Agg canvas (no pyplot)
and writes it to ``path`` when one is given. The Monte Carlo must have kept its runs' states
and forces (``monte_carlo(..., keep=True)``) for the first three. Closed loop is drawn in
blue, open loop in orange, the plan in black.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from cartpend_ocp.control.closed_loop import Runs
from cartpend_ocp.control.gains import GainTable
from cartpend_ocp.control.montecarlo import MonteCarlo
from cartpend_ocp.control.tvlqr import reference_states
from cartpend_ocp.physics.model import FORCE_LABEL, STATE_NAMES, STATE_UNITS
from cartpend_ocp.physics.obstacles import rod_distance
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.viz.geometry import draw_scene, geometry_limits
from cartpend_ocp.viz.style import LIMIT_COLOR, RC, new_figure, save

CLOSED = "#1f5fbf"
OPEN = "#e07b00"
PLAN = "black"
OTHER_FAILURE = "#9e3fbf"
BANDS = ((5, 95, 0.18), (25, 75, 0.35))
"""Percentile bands (low, high, opacity) drawn around the median."""
ZOOM = 0.03
"""Half the side [m] of the funnel's inset around the closest approach."""


def plot_funnel(
    scenario: Scenario, plan: Trajectory, mc: MonteCarlo, path: str | Path | None = None
) -> Figure:
    """Every run's bob path over the obstacles: closed loop above, open loop below.

    Runs that succeed are drawn in the loop's colour, runs whose rod touched an obstacle in
    red, runs that failed otherwise (rail, goal) in purple; the closed loop's panel has an
    inset around its closest approach to an obstacle.
    """
    panels = [("closed loop", mc.closed, CLOSED)]
    if mc.open is not None:
        panels.append(("open loop (feedforward only)", mc.open, OPEN))
    figure = new_figure(9.0, 3.6 * len(panels))
    axes = figure.subplots(len(panels), 1, squeeze=False)[:, 0]
    xlim, ylim = geometry_limits(scenario, [plan])
    for ax, (title, runs, color) in zip(axes, panels, strict=True):
        draw_scene(ax, scenario, xlim, ylim)
        outcome = mc.success.of(runs, mc.goal)
        _draw_paths(ax, runs, _lengths(runs, scenario), color, outcome)
        _draw_plan(ax, plan, scenario.model.rod_length)
        ax.set_title(_funnel_title(title, runs, outcome), fontsize=10)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
    axes[0].legend(loc="upper left", fontsize=8, ncol=2)
    if scenario.obstacles.items:
        _zoom(axes[0], scenario, plan, mc)
    return save(figure, path)


def _funnel_title(title: str, runs: Runs, outcome: dict[str, np.ndarray]) -> str:
    rate = 100 * np.mean(outcome["success"])
    text = f"{title}: {rate:.0f} % of {runs.final.shape[0]} runs succeed"
    if np.all(np.isfinite(runs.clearance)):
        text += f"; least clearance {1000 * np.min(runs.clearance):.1f} mm"
    beyond = -1000 * np.min(runs.rail_margin)
    return text + (f", {beyond:.1f} mm beyond the rail" if beyond > 0 else "")


def _zoom(ax: Axes, scenario: Scenario, plan: Trajectory, mc: MonteCarlo) -> None:
    """An inset around the closed loop's closest approach to an obstacle (at the samples)."""
    runs, shapes = mc.closed, scenario.obstacles.shapes()
    k, lengths = int(np.argmin(runs.clearance)), _lengths(runs, scenario)
    length, states = lengths[k], runs.states[k]
    distance = np.min([rod_distance(o, length, states) for o in shapes], axis=0)
    x, theta = states[int(np.argmin(distance)), :2]
    along = np.linspace(0, 1, 21) * length
    points = np.column_stack([x + along * np.sin(theta), along * np.cos(theta)])
    gaps = np.min([o.point_distance(points[:, 0], points[:, 1]) for o in shapes], axis=0)
    cx, cy = points[int(np.argmin(gaps))]
    inset = ax.inset_axes((0.77, 0.34, 0.22, 0.56))
    draw_scene(inset, scenario, (cx - ZOOM, cx + ZOOM), (cy - ZOOM, cy + ZOOM))
    outcome = mc.success.of(runs, mc.goal)
    _draw_paths(inset, runs, lengths, CLOSED, outcome, rods=k)
    _draw_plan(inset, plan, scenario.model.rod_length)
    inset.set_xticks([])
    inset.set_yticks([])
    inset.set_title(f"closest approach, ±{1000 * ZOOM:.0f} mm", fontsize=8, pad=2)
    ax.indicate_inset_zoom(inset, edgecolor="grey")


def _lengths(runs: Runs, scenario: Scenario) -> np.ndarray:
    """Each run's rod length (R,) [m]: the plant's, else the scenario's."""
    if runs.lengths is not None:
        return runs.lengths
    return np.full(runs.final.shape[0], scenario.model.rod_length)


def _draw_paths(
    ax: Axes,
    runs: Runs,
    lengths: np.ndarray,
    color: str,
    outcome: dict[str, np.ndarray],
    rods: int | None = None,
) -> None:
    """Every run's bob path, failures drawn last; with ``rods``, that run's rod faintly."""
    states = runs.states
    kinds = np.where(outcome["success"], 0, np.where(outcome["clear"], 1, 2))
    styles = {0: (color, 0.25), 1: (OTHER_FAILURE, 0.4), 2: (LIMIT_COLOR, 0.6)}
    for k in np.argsort(kinds, kind="stable"):
        x, theta = states[k, :, 0], states[k, :, 1]
        bob = (x + lengths[k] * np.sin(theta), lengths[k] * np.cos(theta))
        tint, alpha = styles[int(kinds[k])]
        ax.plot(*bob, linewidth=0.6, zorder=3, color=tint, alpha=alpha)
    if rods is not None:
        x, theta, length = states[rods, :, 0], states[rods, :, 1], lengths[rods]
        ends = np.stack([x, 0 * x, x + length * np.sin(theta), length * np.cos(theta)])
        ax.plot(ends[[0, 2]], ends[[1, 3]], color="grey", alpha=0.15, linewidth=0.5, zorder=2)
    ax.plot([], [], color=color, label="runs that succeed")
    ax.plot([], [], color=OTHER_FAILURE, label="fail: rail or goal")
    ax.plot([], [], color=LIMIT_COLOR, label="fail: rod touches")


def _draw_plan(ax: Axes, plan: Trajectory, length: float) -> None:
    s = plan.state_at(np.linspace(plan.t[0], plan.t[-1], 2000))
    bob = (s[:, 0] + length * np.sin(s[:, 1]), length * np.cos(s[:, 1]))
    ax.plot(*bob, color=PLAN, linewidth=1.2, linestyle="--", zorder=4, label="plan")


def plot_tracking_errors(
    mc: MonteCarlo,
    table: GainTable,
    plan: Trajectory,
    path: str | Path | None = None,
    *,
    open_loop: bool = False,
) -> Figure:
    """Error from the plan of each state component over time, with percentile bands.

    ``s(t_i) - s_plan(t_i)`` (the goal after the plan's end) of the closed-loop runs (and of
    the open loop's with ``open_loop``): the median, the 25-75 % and the 5-95 % bands. From
    the plan itself, not from the table's reference, which may be delayed or hold
    differenced rates.
    """
    truth = reference_states(plan, mc.goal, table.t)
    figure = new_figure(9.0, 7.0)
    axes = figure.subplots(4, 1, sharex=True)
    loops = [("closed loop", mc.closed, CLOSED)]
    if open_loop and mc.open is not None:
        loops.append(("open loop", mc.open, OPEN))
    for j, ax in enumerate(axes):
        scale, unit = _scaled_unit(j)
        for label, runs, color in loops:
            error = runs.states[:, :-1, j] - truth[None, :, j]
            _bands(ax, table.t, error * scale, color, label)
        ax.axvline(table.final_time, color="grey", linewidth=0.8, linestyle=":")
        ax.set_ylabel(f"{STATE_NAMES[j]} [{unit}]")
        ax.grid(alpha=RC["grid.alpha"])
    axes[0].legend(loc="upper left", fontsize=8, ncol=3)
    axes[-1].set_xlabel("t [s]  (dotted: the plan's final time)")
    figure.suptitle("error from the plan s(t) - s_plan(t): median, 25-75 % and 5-95 % of the runs")
    return save(figure, path)


def plot_force(mc: MonteCarlo, table: GainTable, path: str | Path | None = None) -> Figure:
    """The force applied: the feedforward, the closed-loop runs' median and bands, the limits.

    Below, the share of runs saturated at each sample.
    """
    figure = new_figure(9.0, 5.0)
    top, bottom = figure.subplots(2, 1, sharex=True, height_ratios=(3, 1))
    forces, limit = mc.closed.forces, table.force_limit
    _bands(top, table.t, forces, CLOSED, "closed loop")
    top.step(table.t, table.feedforward, where="post", color=PLAN, linewidth=1.0, label="plan")
    for sign in (-1, 1):
        top.axhline(sign * limit, color=LIMIT_COLOR, linewidth=1.0, linestyle="--")
    spread = max(np.max(np.abs(np.percentile(forces, [1, 99], axis=0))), 1.0)
    top.set_ylim(-1.2 * min(spread, limit), 1.2 * min(spread, limit))
    top.set_ylabel(FORCE_LABEL)
    top.legend(loc="upper right", fontsize=8, ncol=3)
    saturated = np.mean(np.abs(forces) >= limit * (1 - 1e-12), axis=0)
    bottom.fill_between(table.t, 100 * saturated, step="post", color=LIMIT_COLOR, alpha=0.6)
    bottom.set_ylabel("saturated [%]")
    bottom.set_ylim(0, max(5.0, 110 * saturated.max()))
    bottom.set_xlabel("t [s]")
    top.set_title(f"force: the feedforward of the plan, the closed loop; limit ±{limit:g} N")
    return save(figure, path)


def plot_distributions(mc: MonteCarlo, path: str | Path | None = None) -> Figure:
    """Histograms of the least clearance and of the final position error, both loops."""
    figure = new_figure(9.0, 3.4)
    left, right = figure.subplots(1, 2)
    loops = [("closed", mc.closed, CLOSED)] + ([("open", mc.open, OPEN)] if mc.open else [])
    for label, runs, color in loops:
        if np.all(np.isfinite(runs.clearance)):
            clearance = 1000 * np.clip(runs.clearance, -0.2, None)
            left.hist(clearance, bins=30, color=color, alpha=0.6, label=label)
        error = 1000 * np.abs(runs.final[:, 0] - mc.goal[0])
        right.hist(np.log10(np.maximum(error, 1e-4)), bins=30, color=color, alpha=0.6, label=label)
    left.axvline(1000 * mc.success.contact, color=LIMIT_COLOR, linestyle="--", label="contact")
    left.set_xlabel("least rod-obstacle distance [mm]")
    tolerance = np.log10(1000 * mc.success.x)
    right.axvline(tolerance, color=LIMIT_COLOR, linestyle="--", label="tolerance")
    right.set_xlabel("log10 final |x - x_goal| [mm]")
    for ax in (left, right):
        ax.set_ylabel("runs")
        ax.legend(fontsize=8)
    return save(figure, path)


def _bands(ax: Axes, t: np.ndarray, values: np.ndarray, color: str, label: str) -> None:
    for low, high, alpha in BANDS:
        lo, hi = np.percentile(values, [low, high], axis=0)
        ax.fill_between(t, lo, hi, color=color, alpha=alpha, linewidth=0, step="post")
    median = np.median(values, axis=0)
    ax.step(t, median, where="post", color=color, linewidth=1.0, label=f"{label} median")


def _scaled_unit(j: int) -> tuple[float, str]:
    """Scale and unit of state component ``j`` in the error plot: mm and mrad for positions."""
    unit = STATE_UNITS[j]
    return (1000.0, {"m": "mm", "rad": "mrad"}[unit]) if unit in ("m", "rad") else (1.0, unit)
