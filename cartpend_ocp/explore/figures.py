"""The explorer's pictures of a state, drawn by the viz room, and their PNG bytes.

- :func:`geometry_figure`: the rod and the bob in the x-y plane, the obstacles where the
  knobs put them now, the plan on show and the analytic trajectory beside it;
- :func:`series_figure`: their states, force and clearance against time;
- :func:`funnel_figure`: the plan's closed-loop runs over the obstacles;
- :func:`png`: a figure's PNG bytes, for an image widget redrawn in place.

A plan made for other numbers than the scenario's (after a re-plan that was not verified)
is drawn over the scenario as it is now, and the title says so: where the plan now cuts a
moved obstacle, the picture shows it.
"""

from __future__ import annotations

import io

import matplotlib as mpl
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from cartpend_ocp.explore.state import ExploreState
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.viz.geometry import plot_geometry
from cartpend_ocp.viz.style import new_figure
from cartpend_ocp.viz.time_series import plot_time_series
from cartpend_ocp.viz.tracking import plot_funnel

STALE_NOTE = "the last verified plan, made for other numbers"
"""Added to a picture's title when the plan on show is not the scenario's."""
PNG_COMPRESSION = 1
"""zlib level of the PNGs (fast: they are redrawn at every step, never stored)."""


def shown(state: ExploreState) -> list[Trajectory]:
    """The trajectories on show: the plan, then the analytic one (those that exist)."""
    found = []
    if state.plan is not None and state.plan.trajectory is not None:
        found.append(state.plan.trajectory)
    if state.analytic is not None and state.analytic.trajectory is not None:
        found.append(state.analytic.trajectory)
    return found


def geometry_figure(state: ExploreState) -> Figure:
    """Rod snapshots and bob paths over the scenario's obstacles (the scene alone without)."""
    figure = plot_geometry(state.scenario, shown(state))
    return _noted(figure, state)


def series_figure(state: ExploreState) -> Figure:
    """States, force and clearance against time; a note when there is nothing to draw."""
    trajectories = shown(state)
    if not trajectories:
        return _empty("no plan and no analytic trajectory to draw")
    return _noted(plot_time_series(state.scenario, trajectories), state)


def funnel_figure(state: ExploreState) -> Figure:
    """The plan's closed-loop runs over its obstacles; a note when there are none."""
    funnel = state.funnel
    if funnel is None or funnel.mc is None:
        why = "closed-loop funnel switched off" if funnel is None else funnel.reason
        return _empty(why)
    return plot_funnel(state.planned, state.plan.trajectory, funnel.mc)


def png(figure: Figure) -> bytes:
    """The PNG bytes of ``figure``, rendered once on its Agg canvas."""
    canvas = figure.canvas
    if not isinstance(canvas, FigureCanvasAgg):
        canvas = FigureCanvasAgg(figure)
    canvas.draw()
    pixels = np.asarray(canvas.buffer_rgba())
    out = io.BytesIO()
    mpl.image.imsave(
        out, pixels, format="png", dpi=figure.dpi, pil_kwargs={"compress_level": PNG_COMPRESSION}
    )
    return out.getvalue()


def _noted(figure: Figure, state: ExploreState) -> Figure:
    """``figure`` with :data:`STALE_NOTE` in its title when the plan is stale."""
    if state.stale and figure.get_suptitle():
        figure.suptitle(f"{figure.get_suptitle()} ({STALE_NOTE})")
    return figure


def _empty(text: str) -> Figure:
    """A small figure that says ``text``."""
    figure = new_figure(6, 1.2)
    figure.text(0.5, 0.5, text, ha="center", va="center", fontsize=11, color="grey")
    return figure
