"""Pictures of trajectories and run directories: time series, geometry, phase portrait.

Every figure is built with matplotlib's object API (:class:`~matplotlib.figure.Figure` on an
Agg canvas), never pyplot, so the library changes no global state. The same functions serve the
command line (:func:`plot_run` on a run directory), the notebooks and CI.

Colours are fixed by label: the optimal trajectory blue and solid, the analytic one orange and
dashed, anything else from the default cycle.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib as mpl
import matplotlib.image
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from cartpend_ocp.check.reversals import VELOCITY_COLUMNS, find_reversals
from cartpend_ocp.physics.dense import dense_times
from cartpend_ocp.physics.model import FORCE_LABEL, STATE_LABELS, STATE_UNITS
from cartpend_ocp.physics.trajectory import Phase, Trajectory
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.viz.geometry import clearance_series
from cartpend_ocp.viz.style import (
    LIMIT_COLOR,
    RC,
    new_figure,
    pi_ticks,
    save,
    trajectory_style,
    unique_legend,
)


# --- time series ------------------------------------------------------------------------------
def plot_time_series(
    scenario: Scenario, trajectories: Sequence[Trajectory], path: str | Path | None = None
) -> Figure:
    """States, force and rod clearance against time, trajectories overlaid.

    Parameters
    ----------
    scenario : the scenario (limits, obstacles, model).
    trajectories : drawn in order; phase boundaries are marked for those that carry phases.
    path : PNG to write, or None.

    Returns
    -------
    The figure: a 3 x 2 grid of x, theta, dx, dtheta, F and the least rod clearance [mm]
    against time [s], with the rail, force and clearance limits drawn, and with Coulomb
    friction the first trajectory's velocity reversals marked. Each state and force
    panel is scaled to the first trajectory (see :func:`frame_panel`); without obstacles the
    clearance panel holds the legend and says so.
    """
    with mpl.rc_context(RC):
        figure = new_figure(12, 9.5)
        axes = figure.subplots(3, 2, sharex=True).ravel()
        panels = axes if scenario.obstacles.items else axes[:5]
        styles = [trajectory_style(t, k) for k, t in enumerate(trajectories)]
        for trajectory, style in zip(trajectories, styles, strict=True):
            _draw_series(axes, scenario, trajectory, style)
        _frame_series(axes, scenario, trajectories, styles)
        _draw_limits(axes, scenario)
        for trajectory, style in zip(trajectories, styles, strict=True):
            _mark_phases(panels, trajectory, style["color"])
        if trajectories:
            _mark_reversals(axes, scenario, trajectories[0], styles[0]["color"])
        _label_series(axes, scenario)
        figure.suptitle(f"{scenario.name}: states and force against time")
        handles, labels = unique_legend(axes)
        if scenario.obstacles.items:
            figure.legend(handles, labels, loc="outside lower center", ncol=min(len(labels), 5))
        else:
            axes[5].legend(handles, labels, loc="center", frameon=False)
        return save(figure, path)


def _draw_series(
    axes: np.ndarray, scenario: Scenario, trajectory: Trajectory, style: dict[str, Any]
) -> None:
    t = dense_times(trajectory)
    states = trajectory.state_at(t)
    for column in range(4):
        axes[column].plot(t, states[:, column], **style)
    axes[4].step(trajectory.t, trajectory.force, where="post", **style)
    if scenario.obstacles.items:
        axes[5].plot(t, 1000 * clearance_series(scenario, states), **style)


def _series_values(trajectory: Trajectory) -> list[np.ndarray]:
    """What the x, theta, dx, dtheta and force panels show of a trajectory."""
    states = trajectory.state_at(dense_times(trajectory))
    return [*states.T, trajectory.force]


def _frame_series(
    axes: np.ndarray,
    scenario: Scenario,
    trajectories: Sequence[Trajectory],
    styles: Sequence[dict[str, Any]],
) -> None:
    if not trajectories:
        return
    shown = [_series_values(t) for t in trajectories]
    force = scenario.limits.force
    for column in (0, 2, 4):  # x, dx, F: where a cart that never stops runs away
        frame_panel(
            axes[column],
            shown[0][column],
            [(values[column], style) for values, style in zip(shown[1:], styles[1:], strict=True)],
            unit=STATE_UNITS[column] if column < 4 else "N",
            always=scenario.limits.rail if column == 0 else (),
            optional={"force limit": (-force, force)} if column == 4 else {},
            reach=2.0 if column == 4 else 0.6,
        )


def frame_panel(
    ax: Axes,
    reference: np.ndarray,
    others: Sequence[tuple[np.ndarray, dict[str, Any]]] = (),
    *,
    unit: str = "",
    always: Sequence[float] = (),
    optional: dict[str, Sequence[float]] | None = None,
    reach: float = 0.6,
) -> None:
    """Scale a panel to the values that matter and say what is left out.

    The y range holds all of ``reference`` (the first trajectory's values) and the levels in
    ``always``; the ``others`` (values, line style) and the named ``optional`` levels widen it
    by at most ``reach`` times the reference's span on either side. What lies beyond is
    named in a note inside the panel, e.g. *analytic up to 3.07 m* or *force limit ±30 N off
    the scale*, so that a trajectory running away (off the rail) does not squash the other.
    """
    low, high = float(np.min(reference)), float(np.max(reference))
    for level in always:
        low, high = min(low, level), max(high, level)
    span = max(high - low, 0.05 * max(abs(low), abs(high)), 1e-6)
    floor, ceiling = low - reach * span, high + reach * span
    notes = []
    for values, style in others:
        low, high = min(low, max(np.min(values), floor)), max(high, min(np.max(values), ceiling))
        least, most = float(np.min(values)), float(np.max(values))
        words = {
            (True, False): f"down to {least:.3g}",
            (False, True): f"up to {most:.3g}",
            (True, True): f"from {least:.3g} to {most:.3g}",
        }.get((least < floor, most > ceiling))
        if words:
            notes.append((f"{style['label']} {words} {unit}", style["color"]))
    for name, levels in (optional or {}).items():
        if all(floor <= level <= ceiling for level in levels):
            low, high = min(low, *levels), max(high, *levels)
        else:
            shown = (
                f"±{max(abs(v) for v in levels):g}"
                if _symmetric(levels)
                else " and ".join(f"{v:g}" for v in levels)
            )
            notes.append((f"{name} {shown} {unit} off the scale", LIMIT_COLOR))
    pad = 0.06 * (high - low or 1.0)
    ax.set_ylim(low - pad, high + pad)
    _note(ax, notes)


def _symmetric(levels: Sequence[float]) -> bool:
    return len(levels) == 2 and math.isclose(levels[0], -levels[1])


def _note(ax: Axes, notes: Sequence[tuple[str, str]]) -> None:
    """Lines of text, each in its colour, where they hide the least data (a handle-less legend)."""
    if not notes:
        return
    texts, colors = zip(*notes, strict=True)
    blank = [Line2D([], [], linestyle="none") for _ in notes]
    legend = ax.legend(
        blank,
        texts,
        loc="best",
        handlelength=0,
        handletextpad=0,
        labelcolor=list(colors),
        fontsize=9.5,
        framealpha=0.85,
        edgecolor="none",
    )
    legend.set_zorder(8)


def _draw_limits(axes: np.ndarray, scenario: Scenario) -> None:
    limit = {"color": LIMIT_COLOR, "linestyle": ":", "linewidth": 1.6, "label": "limits"}
    for bound in scenario.limits.rail:
        axes[0].axhline(bound, **limit)
    _shade_beyond(axes[0], *scenario.limits.rail)
    for sign in (-1, 1):
        axes[4].axhline(sign * scenario.limits.force, **limit)
    _shade_beyond(axes[4], -scenario.limits.force, scenario.limits.force)
    if scenario.obstacles.items:
        required = 1000 * scenario.obstacles.clearance
        _clip_top(axes[5], 2000 * scenario.model.rod_length)
        axes[5].axhline(required, **limit)
        axes[5].axhline(0.0, color="black", linewidth=0.8)
        _shade_beyond(axes[5], required, math.inf)
    for which in ("start", "goal"):
        theta = getattr(scenario.task, which).theta
        if theta is not None:
            axes[1].axhline(theta, color="0.5", linewidth=0.8)


def _shade_beyond(ax: Axes, low: float, high: float) -> None:
    """Shade the values below ``low`` and above ``high`` as forbidden, keeping the limits."""
    bottom, top = ax.get_ylim()
    shade = {"color": LIMIT_COLOR, "alpha": 0.08, "linewidth": 0, "label": "outside the limits"}
    if bottom < low:
        ax.axhspan(bottom, low, **shade)
    if top > high:
        ax.axhspan(high, top, **shade)
    ax.set_ylim(bottom, top)


def _clip_top(ax: Axes, top: float) -> None:
    """Cap the y range at ``top`` (curves beyond leave the panel: nothing to see there)."""
    values = np.concatenate([np.asarray(line.get_ydata(), float) for line in ax.get_lines()])
    if values.size and values.max() > top:
        bottom = min(values.min(), 0.0)
        ax.set_ylim(bottom - 0.05 * (top - bottom), top)


def _mark_phases(axes: np.ndarray, trajectory: Trajectory, color: str) -> None:
    if not trajectory.phases:
        return
    boundaries = sorted({p.start for p in trajectory.phases} | {p.end for p in trajectory.phases})
    inner = [b for b in boundaries if trajectory.t[0] < b < trajectory.t[-1]]
    for ax in axes:
        for boundary in inner:
            ax.axvline(
                boundary,
                color=color,
                linestyle="-.",
                linewidth=1.0,
                alpha=0.8,
                label=f"{trajectory.label} phase boundaries",
            )
    span = np.ptp(axes[0].get_xlim())
    for ax in axes[:2]:
        for phase in (p for p in trajectory.phases if p.end > p.start):
            _phase_label(ax, phase, color, narrow=(phase.end - phase.start) < 0.08 * span)


def _mark_reversals(
    axes: np.ndarray, scenario: Scenario, trajectory: Trajectory, color: str
) -> None:
    """Open circles where the cart's or the pendulum's velocity reverses (Coulomb friction flips).

    On the ``dx`` and ``dtheta`` panels, for the joints with Coulomb friction only.
    """
    for reversal in find_reversals(scenario, trajectory, dense_times(trajectory)):
        if reversal.interior:
            axes[VELOCITY_COLUMNS[reversal.joint]].plot(
                reversal.time,
                0.0,
                "o",
                markerfacecolor="white",
                markeredgecolor=color,
                markersize=6,
                zorder=6,
                label="velocity reversals (Coulomb friction flips)",
            )


def _phase_label(ax: Axes, phase: Phase, color: str, narrow: bool) -> None:
    """The phase's name above the panel, upright, or vertical inside it where narrow."""
    where = {"y": 1.01, "va": "bottom", "rotation": 0}
    if narrow:
        where = {"y": 0.98, "va": "top", "rotation": 90}
    ax.text(
        (phase.start + phase.end) / 2,
        s=phase.name,
        color=color,
        transform=ax.get_xaxis_transform(),
        ha="center",
        fontsize=10,
        **where,
    )


def _label_series(axes: np.ndarray, scenario: Scenario) -> None:
    for ax, label in zip(axes[:4], STATE_LABELS, strict=True):
        ax.set_ylabel(label)
    axes[4].set_ylabel(FORCE_LABEL)
    axes[5].set_ylabel("least rod clearance [mm]")
    bottom = axes[4:]
    if not scenario.obstacles.items:
        axes[5].axis("off")
        axes[5].text(
            0.5,
            0.92,
            "no obstacles: no clearance to show",
            ha="center",
            va="top",
            transform=axes[5].transAxes,
            color="0.35",
            style="italic",
        )
        bottom = axes[[3, 4]]
    pi_ticks(axes[1], np.ptp(axes[1].get_ylim()))
    for ax in bottom:
        ax.set_xlabel("time t [s]")
        ax.xaxis.set_tick_params(labelbottom=True)
