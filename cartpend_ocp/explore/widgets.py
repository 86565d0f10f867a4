"""The explorer's ipywidgets panel: a slider per knob, the status, figures redrawn in place.

This module alone imports ipywidgets (``pip install 'cartpend-ocp[notebooks]'``); the rest of
the room works without it. An :class:`ExplorePanel` holds an
:class:`~cartpend_ocp.explore.state.ExploreState` and shows it: sliders for every knob of
the scenario (:func:`~cartpend_ocp.explore.knobs.knobs_of`) in tabs (model, friction, limits,
obstacles), the status lines (:func:`~cartpend_ocp.explore.status.status_lines`), a switch
for the closed-loop funnel, and the pictures as PNG images whose bytes are replaced after
each step, so they are redrawn where they stand.

Every slider released calls :meth:`ExplorePanel.apply` with its knob, which runs one
:func:`~cartpend_ocp.explore.state.replan` and redraws what changed; a refused number puts
its slider back. The callbacks are plain methods: a notebook or a test drives the panel
without a browser by setting a slider's ``value`` or calling :meth:`~ExplorePanel.apply`.
"""

from __future__ import annotations

import functools
import html
from collections.abc import Mapping
from typing import Any

import ipywidgets as widgets
from matplotlib.figure import Figure

from cartpend_ocp.explore.figures import funnel_figure, geometry_figure, png, series_figure
from cartpend_ocp.explore.knobs import Knob, knobs_of, value_of
from cartpend_ocp.explore.state import REFUSED, ExploreState, Step, replan, with_settings
from cartpend_ocp.explore.status import status_lines

FIGURES = {"geometry": geometry_figure, "series": series_figure, "funnel": funnel_figure}
"""The pictures of the panel, in the order shown, and how each is drawn from a state."""
TABS = ("model", "friction", "limits", "obstacles")
"""The slider tabs, in order (a knob's tab: :func:`tab_of`)."""
FUNNEL_RUNS = 20
"""Monte Carlo runs of the funnel when it is switched on and the state has no number."""
COLOURS = {"solved": "#1a7f37", REFUSED: "#6e7781"}
"""The status line's colour by the latest step's status (any other: :data:`FAILED`)."""
FAILED = "#b2182b"


def tab_of(key: str) -> str:
    """The tab of the knob ``key``: ``friction`` for the model's friction, else its section."""
    return "friction" if key.startswith("model.friction.") else key.split(".")[0]


class ExplorePanel:
    """Sliders, status and pictures over an explorer state, re-planning as a slider moves.

    Parameters
    ----------
    state : where to start (from :func:`~cartpend_ocp.explore.state.start`).
    funnel_runs : Monte Carlo runs when the funnel is switched on (default: the state's
        setting, or :data:`FUNNEL_RUNS`).

    Attributes
    ----------
    state : the state shown, replaced at every step.
    sliders : the slider of each knob, by key.
    status : the status lines (HTML).
    funnel : the closed-loop funnel's switch.
    images : the PNG image of each picture of :data:`FIGURES`, by name.
    widget : the whole panel, to display.
    """

    def __init__(self, state: ExploreState, funnel_runs: int | None = None) -> None:
        self.state = state
        runs = state.settings.funnel_runs
        self.funnel_runs = funnel_runs or runs or FUNNEL_RUNS
        self.sliders = {knob.key: slider(knob) for knob in knobs_of(state.scenario)}
        self.status = widgets.HTML()
        self.funnel = widgets.Checkbox(value=runs > 0, description="closed-loop funnel")
        self.images = {name: picture_widget() for name in FIGURES}
        self._drawn: dict[str, tuple] = {}
        self._quiet = False
        for key, control in self.sliders.items():
            control.observe(functools.partial(self._on_slider, key), names="value")
        self.funnel.observe(self._on_funnel, names="value")
        self.widget = widgets.VBox([self._tabs(), self.status, self.funnel, *self.images.values()])
        self.redraw()

    def apply(self, changes: Mapping[str, float]) -> Step:
        """Set the knobs ``changes``, re-plan, put the sliders at the scenario's values, redraw.

        Returns the step (also ``state.last``).
        """
        self.status.value = _html(["re-planning ..."], "#6e7781")
        self.state = replan(self.state, changes)
        self._sync_sliders()
        self.redraw()
        return self.state.last

    def switch_funnel(self, on: bool) -> None:
        """Show the closed-loop funnel of each plan (``on``) or not; redraw."""
        self.state = with_settings(self.state, funnel_runs=self.funnel_runs if on else 0)
        self.redraw()

    def redraw(self) -> None:
        """The status lines, and each picture whose part of the state has changed."""
        step = self.state.last
        colour = COLOURS.get(step.status, FAILED)
        self.status.value = _html(status_lines(self.state), colour)
        self.images["funnel"].layout.display = None if self.state.funnel else "none"
        for name, draw in FIGURES.items():
            shows = _shows(self.state, name)
            drawn = self._drawn.get(name)
            if drawn is None or any(a is not b for a, b in zip(drawn, shows, strict=True)):
                self.images[name].value = png(draw(self.state))
                self._drawn[name] = shows

    def figure(self, name: str) -> Figure:
        """The picture ``name`` (of :data:`FIGURES`) of the state shown, for a cell to show."""
        return FIGURES[name](self.state)

    def picture(self, name: str) -> Any:
        """The picture ``name`` as the panel shows it (its PNG, not drawn again), to display."""
        from IPython.display import Image

        return Image(data=self.images[name].value, format="png")

    def _ipython_display_(self) -> None:
        from IPython.display import display

        display(self.widget)

    # --- callbacks and helpers ------------------------------------------------------------------
    def _on_slider(self, key: str, change: dict[str, Any]) -> None:
        """A slider was moved (or set): re-plan with its knob."""
        if not self._quiet:
            self.apply({key: float(change["new"])})

    def _on_funnel(self, change: dict[str, Any]) -> None:
        self.switch_funnel(bool(change["new"]))

    def _sync_sliders(self) -> None:
        """Every slider at its knob's value in the scenario (a refused change springs back)."""
        self._quiet = True
        try:
            for key, control in self.sliders.items():
                value = value_of(self.state.scenario, key)
                control.min, control.max = min(control.min, value), max(control.max, value)
                if control.value != value:
                    control.value = value
        finally:
            self._quiet = False

    def _tabs(self) -> widgets.Tab:
        groups = {name: [] for name in TABS}
        for key, control in self.sliders.items():
            groups[tab_of(key)].append(control)
        shown = [name for name in TABS if groups[name]]
        tabs = widgets.Tab(children=[widgets.VBox(groups[name]) for name in shown])
        tabs.titles = tuple(shown)
        return tabs


def slider(knob: Knob) -> widgets.FloatSlider:
    """A slider over the knob's range, at its value, that reports when released."""
    return widgets.FloatSlider(
        value=knob.value,
        min=knob.low,
        max=knob.high,
        step=knob.step,
        description=f"{knob.label} [{knob.unit}]",
        readout_format=".4g",
        continuous_update=False,
        style={"description_width": "14em"},
        layout=widgets.Layout(width="34em"),
    )


def picture_widget() -> widgets.Image:
    """An empty PNG image as wide as its picture is drawn, at most the notebook's width."""
    return widgets.Image(format="png", layout=widgets.Layout(max_width="100%", height="auto"))


def _shows(state: ExploreState, name: str) -> tuple:
    """The parts of ``state`` a picture shows: it is redrawn when one is another object."""
    if name == "funnel":
        return (state.funnel,)
    return (state.scenario, state.plan, state.analytic)


def _html(lines: list[str], colour: str) -> str:
    first, *rest = (html.escape(line) for line in lines)
    body = "".join(f"<br>{line}" for line in rest)
    return f'<div style="line-height:1.4"><b style="color:{colour}">{first}</b>{body}</div>'
