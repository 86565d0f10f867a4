"""The geometry picture: rail.

Obstacles, the bob's path and rod snapshots, the closest approach marked (seed Figs. 2.1-2.2).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib as mpl
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle as CirclePatch
from matplotlib.patches import FancyBboxPatch, Patch, Rectangle

from cartpend_ocp.physics.dense import DENSE_SAMPLES, dense_times
from cartpend_ocp.physics.obstacles import Box, Circle, Obstacle, rod_distance
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.viz.style import (
    LIMIT_COLOR,
    OBSTACLE_EDGE,
    OBSTACLE_FACE,
    RAIL_COLOR,
    RC,
    new_figure,
    save,
    trajectory_style,
    unique_legend,
)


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
        handles, labels = unique_legend(axes)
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


def _obstacle_patch(shape: Obstacle, pad: float, label: str | None) -> Patch:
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


def _draw_bob_path(
    ax: Axes, scenario: Scenario, trajectory: Trajectory, style: dict[str, Any], faint: bool
) -> None:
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


def _draw_snapshots(
    ax: Axes, scenario: Scenario, trajectory: Trajectory, style: dict[str, Any], count: int
) -> None:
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


def _draw_rod(
    ax: Axes,
    scenario: Scenario,
    state: np.ndarray,
    color: str,
    alpha: float,
    label: str | None = None,
    width: float = 1.6,
) -> None:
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


def _draw_closest(ax: Axes, scenario: Scenario, trajectory: Trajectory) -> None:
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
    gaps = clearance_series(scenario, trajectory.state_at(times))
    k = int(np.argmin(gaps))
    near = np.linspace(times[max(k - 1, 0)], times[min(k + 1, times.size - 1)], 41)
    times = np.append(near, times[k])
    states = trajectory.state_at(times)
    gaps = clearance_series(scenario, states)
    k = int(np.argmin(gaps))
    return float(times[k]), states[k], float(gaps[k])


def _geometry_title(scenario: Scenario, trajectory: Trajectory) -> str:
    peak = np.max(np.abs(trajectory.force))
    title = f"{trajectory.label}: T = {trajectory.duration:.2f} s, peak |F| = {peak:.1f} N"
    if scenario.obstacles.items:
        time, _, gap = closest_approach(scenario, trajectory)
        title += f", closest {1000 * gap:.1f} mm at t = {time:.2f} s"
    return title


def clearance_series(scenario: Scenario, states: np.ndarray) -> np.ndarray:
    """Least signed distance [m] from the rod to any obstacle for states (K, 4)."""
    shapes = scenario.obstacles.shapes()
    length = scenario.model.rod_length
    if not shapes:
        return np.full(len(states), np.inf)
    return np.min([rod_distance(shape, length, states) for shape in shapes], axis=0)
