"""Pictures of trajectories and run directories: time series, geometry, phase portrait.

Every figure is built with matplotlib's object API (:class:`~matplotlib.figure.Figure` on an
Agg canvas), never pyplot, so the library changes no global state. The same functions serve the
command line (:func:`plot_run` on a run directory), the notebooks and CI.

Colours are fixed by label: the optimal trajectory blue and solid, the analytic one orange and
dashed, anything else from the default cycle.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import matplotlib as mpl
import matplotlib.image
import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle as CirclePatch
from matplotlib.patches import FancyBboxPatch, Rectangle
from matplotlib.ticker import FuncFormatter, MultipleLocator

from cartpend_ocp.physics.dense import DENSE_SAMPLES, dense_times, with_simulated_sampler
from cartpend_ocp.physics.model import FORCE_LABEL, STATE_LABELS, STATE_UNITS
from cartpend_ocp.physics.obstacles import Box, Circle, Obstacle, rod_distance
from cartpend_ocp.physics.trajectory import Phase, Trajectory
from cartpend_ocp.scenario.schema import Scenario, load_scenario

RC = {
    "font.size": 11,
    "axes.titlesize": 12,
    "axes.labelsize": 11,
    "legend.fontsize": 10,
    "axes.grid": True,
    "grid.alpha": 0.3,
}
"""Matplotlib settings applied (in a context, not globally) while a figure is built."""

STYLES: dict[str, dict[str, Any]] = {
    "optimal": {"color": "#1f5fbf", "linestyle": "-", "linewidth": 2.0},
    "analytic": {"color": "#e07b00", "linestyle": "--", "linewidth": 2.0},
}
"""Line styles by trajectory label; other labels take the default colour cycle."""

OBSTACLE_FACE = "#8c8c8c"
OBSTACLE_EDGE = "#404040"
LIMIT_COLOR = "#b2182b"
RAIL_COLOR = "#505050"


def trajectory_style(trajectory: Trajectory, index: int = 0) -> dict[str, Any]:
    """Line keywords (colour, style, width, label) for a trajectory."""
    style = STYLES.get(trajectory.label)
    if style is None:
        cycle = mpl.rcParams["axes.prop_cycle"].by_key()["color"]
        style = {"color": cycle[(index + 2) % len(cycle)], "linestyle": "-", "linewidth": 1.8}
    return {**style, "label": trajectory.label or f"trajectory {index + 1}"}


def new_figure(
    width: float, height: float, dpi: float = 100, layout: str | None = "constrained"
) -> Figure:
    """A figure on its own Agg canvas (no pyplot), sized to whole pixels."""
    size = (round(width * dpi) / dpi, round(height * dpi) / dpi)
    figure = Figure(figsize=size, dpi=dpi, layout=layout)
    FigureCanvasAgg(figure)
    return figure


def save(figure: Figure, path: str | Path | None) -> Figure:
    """Write ``figure`` to ``path`` (parents created) unless ``path`` is None.

    A PNG is rendered once on the Agg canvas and its pixels written as they are (the same
    pixels and metadata as ``savefig`` gives, without its second pass through every artist,
    and compressed at zlib level 3 rather than 6: a few percent larger, faster to write).
    """
    if path is None:
        return figure
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() != ".png":
        figure.savefig(path)
        return figure
    canvas = figure.canvas
    if not isinstance(canvas, FigureCanvasAgg):
        canvas = FigureCanvasAgg(figure)
    canvas.draw()
    pixels = np.asarray(canvas.buffer_rgba())
    mpl.image.imsave(path, pixels, dpi=figure.dpi, pil_kwargs={"compress_level": 3})
    return figure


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
    against time [s], with the rail, force and clearance limits drawn. Each state and force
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
        _label_series(axes, scenario)
        figure.suptitle(f"{scenario.name}: states and force against time")
        handles, labels = _unique_legend(axes)
        if scenario.obstacles.items:
            figure.legend(handles, labels, loc="outside lower center", ncol=min(len(labels), 5))
        else:
            axes[5].legend(handles, labels, loc="center", frameon=False)
        return save(figure, path)


def least_clearance(scenario: Scenario, states: np.ndarray) -> np.ndarray:
    """Least signed distance [m] from the rod to any obstacle for states (K, 4)."""
    shapes = scenario.obstacles.shapes()
    length = scenario.model.rod_length
    if not shapes:
        return np.full(len(states), np.inf)
    return np.min([rod_distance(shape, length, states) for shape in shapes], axis=0)


def _draw_series(axes: np.ndarray, scenario: Scenario, trajectory: Trajectory, style) -> None:
    t = dense_times(trajectory)
    states = trajectory.state_at(t)
    for column in range(4):
        axes[column].plot(t, states[:, column], **style)
    axes[4].step(trajectory.t, trajectory.force, where="post", **style)
    if scenario.obstacles.items:
        axes[5].plot(t, 1000 * least_clearance(scenario, states), **style)


def _series_values(trajectory: Trajectory) -> list[np.ndarray]:
    """What the x, theta, dx, dtheta and force panels show of a trajectory."""
    states = trajectory.state_at(dense_times(trajectory))
    return [*states.T, trajectory.force]


def _frame_series(axes: np.ndarray, scenario: Scenario, trajectories, styles) -> None:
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
    _pi_ticks(axes[1], np.ptp(axes[1].get_ylim()))
    for ax in bottom:
        ax.set_xlabel("time t [s]")
        ax.xaxis.set_tick_params(labelbottom=True)


def _pi_ticks(ax: Axes, span: float) -> None:
    """Angle ticks at multiples of pi/4 (pi/2, pi for wide ranges), labelled as such.

    A range too narrow for three such ticks keeps matplotlib's decimal ticks [rad].
    """
    if span < 0.55 * math.pi:
        return
    step = (
        math.pi / 4 if span <= 1.6 * math.pi else math.pi / 2 if span <= 3.2 * math.pi else math.pi
    )
    ax.yaxis.set_major_locator(MultipleLocator(step))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: _pi_label(v)))


def _pi_label(value: float) -> str:
    quarters = round(value / (math.pi / 4))
    if quarters == 0:
        return "0"
    num, den = quarters, 4
    while num % 2 == 0 and den > 1:
        num, den = num // 2, den // 2
    head = {1: "π", -1: "-π"}.get(num, f"{num}π")
    return head if den == 1 else f"{head}/{den}"


def _unique_legend(axes: Sequence[Axes]) -> tuple[list, list[str]]:
    seen: dict[str, Any] = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            seen.setdefault(label, handle)
    return list(seen.values()), list(seen)


# --- geometry ---------------------------------------------------------------------------------
def plot_geometry(
    scenario: Scenario,
    trajectories: Sequence[Trajectory],
    path: str | Path | None = None,
    *,
    snapshots: int = 13,
) -> Figure:
    """The pendulum's plane: rail, obstacles, clearance zones, rod snapshots and bob paths.

    Parameters
    ----------
    scenario : the scenario.
    trajectories : one panel each, showing its rod at ``snapshots`` equally spaced times
        (light to dark as time goes on) over the bob paths of all trajectories; each panel
        spans the rail and its own trajectory's reach, at equal scale in x and y.
    path : PNG to write, or None.
    """
    shown = list(trajectories) or [None]
    limits = [geometry_limits(scenario, [t] if t is not None else []) for t in shown]
    ratios = [(y1 - y0) / (x1 - x0) for (x0, x1), (y0, y1) in limits]
    with mpl.rc_context(RC):
        figure = new_figure(11, 1.6 + sum(9.8 * r + 0.8 for r in ratios))
        axes = figure.subplots(len(shown), 1, squeeze=False, height_ratios=ratios).ravel()
        for index, (ax, (xlim, ylim)) in enumerate(zip(axes, limits, strict=True)):
            draw_scene(ax, scenario, xlim, ylim)
            for other, trajectory in enumerate(trajectories):
                style = trajectory_style(trajectory, other)
                _draw_bob_path(ax, scenario, trajectory, style, faint=other != index)
            if shown[index] is not None:
                style = trajectory_style(shown[index], index)
                _draw_snapshots(ax, scenario, shown[index], style, snapshots)
                ax.set_title(_geometry_title(scenario, shown[index]))
            ax.set_xlabel("x [m]")
            ax.set_ylabel("y [m]")
        figure.suptitle(f"{scenario.name}: rod and bob in the x-y plane")
        handles, labels = _unique_legend(axes)
        figure.legend(handles, labels, loc="outside lower center", ncol=4)
        return save(figure, path)


def geometry_limits(
    scenario: Scenario, trajectories: Sequence[Trajectory], margin: float = 0.06
) -> tuple[tuple[float, float], tuple[float, float]]:
    """Axis limits [m] holding every cart position, the rod's reach and the near rail ends.

    A rail end far from all motion (more than ``max(2 l, span / 4)`` away) is left out of
    view, so a long rail does not shrink the picture of a short move.
    """
    length = scenario.model.rod_length
    xs = [scenario.task.start.x]
    for trajectory in trajectories:
        xs.extend([trajectory.states[:, 0].min(), trajectory.states[:, 0].max()])
    if not trajectories:
        xs.extend(scenario.limits.rail)
    near = max(2 * length, (max(xs) - min(xs)) / 4)
    low, high = min(xs), max(xs)
    xs.extend(end for end in scenario.limits.rail if low - near <= end <= high + near)
    reach = length + margin
    return (min(xs) - reach, max(xs) + reach), (-reach, reach)


def draw_scene(
    ax: Axes, scenario: Scenario, xlim: tuple[float, float], ylim: tuple[float, float]
) -> None:
    """Rail, obstacles (filled) and their clearance zones (dashed outlines) on ``ax``.

    ``xlim`` and ``ylim`` are the axis limits [m], e.g. from :func:`geometry_limits`.
    """
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_aspect("equal")
    clearance = scenario.obstacles.clearance
    for index, shape in enumerate(scenario.obstacles.shapes()):
        first = index == 0
        ax.add_patch(_obstacle_patch(shape, 0.0, label="obstacles" if first else None))
        if clearance > 0:
            ax.add_patch(
                _obstacle_patch(shape, clearance, label="clearance zone" if first else None)
            )
    _draw_goal(ax, scenario)
    low, high = scenario.limits.rail
    ax.plot(
        [low, high],
        [0, 0],
        color=RAIL_COLOR,
        linewidth=4,
        solid_capstyle="butt",
        label="rail (cart-centre limits)",
        zorder=2,
    )
    ax.plot(
        [low, high],
        [0, 0],
        linestyle="none",
        marker="|",
        markersize=16,
        markeredgewidth=2.5,
        color=RAIL_COLOR,
        zorder=2,
    )


def _draw_goal(ax: Axes, scenario: Scenario) -> None:
    """The goal's bob position (where the goal fixes x and theta) as a hollow diamond."""
    goal = scenario.task.goal
    if goal.x is None or goal.theta is None:
        return
    bob = bob_path(scenario, np.array([[goal.x, goal.theta, 0.0, 0.0]]))[0]
    ax.plot(
        *bob,
        "D",
        markerfacecolor="none",
        markeredgecolor="#1b7837",
        markersize=13,
        markeredgewidth=2,
        zorder=7,
        label="goal",
    )


def _obstacle_patch(shape: Obstacle, pad: float, label: str | None):
    """A filled obstacle (pad 0) or its clearance zone outline (the shape grown by pad)."""
    if pad == 0:
        style = {
            "facecolor": OBSTACLE_FACE,
            "edgecolor": OBSTACLE_EDGE,
            "linewidth": 1.2,
            "zorder": 1,
        }
    else:
        style = {
            "facecolor": "none",
            "edgecolor": OBSTACLE_EDGE,
            "linestyle": "--",
            "linewidth": 1.0,
            "zorder": 1,
        }
    if isinstance(shape, Circle):
        return CirclePatch(shape.center, shape.radius + pad, label=label, **style)
    assert isinstance(shape, Box)
    (x0, x1), (y0, y1) = shape.x, shape.y
    if pad == 0:
        return Rectangle((x0, y0), x1 - x0, y1 - y0, label=label, **style)
    boxstyle = f"round,pad={pad},rounding_size={pad}"
    return FancyBboxPatch((x0, y0), x1 - x0, y1 - y0, boxstyle=boxstyle, label=label, **style)


def bob_path(scenario: Scenario, states: np.ndarray) -> np.ndarray:
    """Bob positions (K, 2) [m] for states (K, 4)."""
    return np.column_stack(scenario.model.to_model().bob_position(states))


def _draw_bob_path(ax: Axes, scenario, trajectory: Trajectory, style, faint: bool) -> None:
    bob = bob_path(scenario, trajectory.state_at(dense_times(trajectory)))
    label = f"{style['label']} bob path"
    if faint:
        ax.plot(
            *bob.T,
            color=style["color"],
            linestyle=style["linestyle"],
            linewidth=1.2,
            alpha=0.45,
            label=label,
            zorder=3,
        )
    else:
        ax.plot(*bob.T, **{**style, "label": label}, zorder=4)


def _draw_snapshots(ax: Axes, scenario, trajectory: Trajectory, style, count: int) -> None:
    times = np.linspace(trajectory.t[0], trajectory.t[-1], count)
    states = trajectory.state_at(times)
    for k, state in enumerate(states):
        alpha = 0.25 + 0.75 * k / max(count - 1, 1)
        label = f"{style['label']} rod" if k == count - 1 else None
        _draw_rod(ax, scenario, state, style["color"], alpha, label)
    if scenario.obstacles.items:
        _draw_closest(ax, scenario, trajectory)
    first, last = bob_path(scenario, states[[0, -1]])
    ax.plot(
        *first,
        "o",
        markerfacecolor="white",
        markeredgecolor="black",
        markersize=9,
        zorder=7,
        label="start",
    )
    ax.plot(*last, "*", color="black", markersize=13, zorder=7, label="end")


def _draw_rod(ax: Axes, scenario, state, color, alpha: float, label=None, width=1.6) -> None:
    end = bob_path(scenario, state[None, :])[0]
    ax.plot(
        [state[0], end[0]],
        [0, end[1]],
        color=color,
        alpha=alpha,
        linewidth=width,
        zorder=5,
        label=label,
    )
    ax.plot(*end, "o", color=color, alpha=alpha, markersize=6, zorder=6)
    ax.plot(state[0], 0, "s", color="black", alpha=alpha, markersize=4, zorder=6)


def _draw_closest(ax: Axes, scenario, trajectory: Trajectory) -> None:
    """The rod at its closest approach to an obstacle, drawn bold in the limit colour."""
    time, state, gap = closest_approach(scenario, trajectory)
    _draw_rod(ax, scenario, state, LIMIT_COLOR, 1.0, "rod at closest approach", width=2.4)


def closest_approach(
    scenario: Scenario, trajectory: Trajectory, samples: int = DENSE_SAMPLES
) -> tuple[float, np.ndarray, float]:
    """Time [s], state (4,) and rod-obstacle distance [m] where the rod comes closest.

    The least clearance on the :func:`~cartpend_ocp.physics.dense.dense_times` for ``samples``,
    refined on 41 times spanning the sample spacing on either side of it.
    """
    times = dense_times(trajectory, samples)
    gaps = least_clearance(scenario, trajectory.state_at(times))
    k = int(np.argmin(gaps))
    near = np.linspace(times[max(k - 1, 0)], times[min(k + 1, times.size - 1)], 41)
    times = np.append(near, times[k])
    states = trajectory.state_at(times)
    gaps = least_clearance(scenario, states)
    k = int(np.argmin(gaps))
    return float(times[k]), states[k], float(gaps[k])


def _geometry_title(scenario: Scenario, trajectory: Trajectory) -> str:
    peak = np.max(np.abs(trajectory.force))
    title = f"{trajectory.label}: T = {trajectory.duration:.2f} s, peak |F| = {peak:.1f} N"
    if scenario.obstacles.items:
        time, _, gap = closest_approach(scenario, trajectory)
        title += f", closest {1000 * gap:.1f} mm at t = {time:.2f} s"
    return title


# --- phase portrait ---------------------------------------------------------------------------
def plot_phase(
    scenario: Scenario,
    trajectories: Sequence[Trajectory],
    path: str | Path | None = None,
    *,
    force: float | None = None,
) -> Figure:
    """The (theta, dtheta) phase portrait with the trajectories overlaid (seed Fig. 2.3).

    Parameters
    ----------
    scenario : the scenario (its model).
    trajectories : overlaid on the portrait.
    path : PNG to write, or None.
    force : the constant force [N] of the portrait's vector field; by default the force of
        the first 'raise' phase found among the trajectories (seed Fig. 2.3), else 0.
    """
    from cartpend_ocp.seed.portrait import DEFAULT_THETA_RANGE, plot_portrait

    if force is None:
        force = raise_force_of(trajectories)
    model = scenario.model.to_model()
    window = portrait_window(trajectories, DEFAULT_THETA_RANGE)
    with mpl.rc_context(RC):
        figure = plot_portrait(model, force, trajectories=tuple(trajectories), theta_range=window)
        _restyle_portrait(figure, trajectories, scenario)
        return save(figure, path)


def portrait_window(
    trajectories: Sequence[Trajectory], default: tuple[float, float], margin: float = 0.3
) -> tuple[float, float]:
    """Angle window [rad]: the portrait's default one, widened to hold every trajectory."""
    lows = [default[0], *(t.column("theta").min() - margin for t in trajectories)]
    highs = [default[1], *(t.column("theta").max() + margin for t in trajectories)]
    return float(min(lows)), float(max(highs))


def _restyle_portrait(figure: Figure, trajectories: Sequence[Trajectory], scenario) -> None:
    """Give the trajectories' lines the styles of the other plots."""
    ax = figure.axes[0]
    by_label = {t.label: trajectory_style(t, k) for k, t in enumerate(trajectories)}
    for line in ax.get_lines():
        if line.get_label() in by_label:
            line.set(**{**by_label[line.get_label()], "linewidth": 2.4}, zorder=4)
    ax.legend(loc="upper right", framealpha=0.9)
    figure.suptitle(f"{scenario.name}: (θ, θ̇) phase portrait with the trajectories")
    FigureCanvasAgg(figure)


def raise_force_of(trajectories: Sequence[Trajectory]) -> float:
    """The force [N] held during the first trajectory's 'raise' phase, else 0."""
    for trajectory in trajectories:
        for phase in trajectory.phases:
            if phase.name == "raise":
                return float(trajectory.force_at(0.5 * (phase.start + phase.end)))
    return 0.0


# --- run directories --------------------------------------------------------------------------
@dataclass(frozen=True)
class Run:
    """The contents of a run directory (``CONTRACT.md`` §3); absent parts are None/empty."""

    path: Path
    scenario: Scenario
    optimal: Trajectory | None = None
    analytic: Trajectory | None = None
    summary: dict[str, Any] = field(default_factory=dict)

    @property
    def trajectories(self) -> tuple[Trajectory, ...]:
        """The optimal and the analytic trajectory, those present."""
        return tuple(t for t in (self.optimal, self.analytic) if t is not None)


def load_run(run_dir: str | Path) -> Run:
    """Read a run directory: config, trajectories (labelled), summary, analytic phases."""
    run_dir = Path(run_dir)
    scenario = load_scenario(run_dir / "config.yaml")
    summary_file = run_dir / "summary.json"
    summary = json.loads(summary_file.read_text()) if summary_file.exists() else {}
    optimal = _read_trajectory(run_dir / "trajectory.csv", "optimal", scenario)
    analytic = _read_trajectory(run_dir / "analytic.csv", "analytic", scenario)
    if analytic is not None:
        analytic = _with_phases(analytic, scenario, summary)
    return Run(run_dir, scenario, optimal, analytic, summary)


def plot_run(run_dir: str | Path) -> list[Path]:
    """Write ``plots/time_series.png``, ``plots/geometry.png``, ``plots/phase.png``.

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
    return written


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
