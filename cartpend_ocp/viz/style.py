"""The look shared by every picture: colours by trajectory label, figures without pyplot.

Every figure is built with matplotlib's object API (:class:`~matplotlib.figure.Figure` on an
Agg canvas), never pyplot, so the library changes no global state. Colours are fixed by
label: the optimal trajectory blue and solid, the analytic one orange and dashed, anything
else from the default cycle.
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
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, MultipleLocator

from cartpend_ocp.physics.trajectory import Trajectory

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


def pi_ticks(ax: Axes, span: float) -> None:
    """Angle ticks at multiples of pi/4 (pi/2, pi for wide ranges), labelled as such.

    A range too narrow for three such ticks keeps matplotlib's decimal ticks [rad].
    """
    if span < 0.55 * math.pi:
        return
    step = (
        math.pi / 4 if span <= 1.6 * math.pi else math.pi / 2 if span <= 3.2 * math.pi else math.pi
    )
    ax.yaxis.set_major_locator(MultipleLocator(step))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: pi_label(v)))


def pi_label(value: float) -> str:
    """An angle [rad] as a multiple of pi/4, e.g. ``3π/4``."""
    quarters = round(value / (math.pi / 4))
    if quarters == 0:
        return "0"
    num, den = quarters, 4
    while num % 2 == 0 and den > 1:
        num, den = num // 2, den // 2
    head = {1: "π", -1: "-π"}.get(num, f"{num}π")
    return head if den == 1 else f"{head}/{den}"


def unique_legend(axes: Sequence[Axes]) -> tuple[list, list[str]]:
    """The legend handles and labels of all ``axes``, each label once."""
    seen: dict[str, Any] = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            seen.setdefault(label, handle)
    return list(seen.values()), list(seen)
