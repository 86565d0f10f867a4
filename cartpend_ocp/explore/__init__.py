"""The explore room: interactive re-planning, as a state and a step, testable without a browser.

Read in this order:

- :mod:`~cartpend_ocp.explore.knobs`: the numbers a rig's owner varies (masses, rod length,
  friction, force limit, rail ends, clearance, each obstacle's position and size) by dotted
  key, their slider ranges, and the scenario with some of them set (:func:`changed`);
- :mod:`~cartpend_ocp.explore.funnel`: the closed-loop funnel of a plan (its tracking
  controller on a small Monte Carlo of the scenario's plant);
- :mod:`~cartpend_ocp.explore.state`: :class:`ExploreState` (the scenario, the last verified
  plan, the analytic trajectory, the funnel, the steps, the solver cache) and the step,
  :func:`replan`: change some numbers, re-plan from the previous plan, keep the last good
  plan when the re-plan is not verified and say why;
- :mod:`~cartpend_ocp.explore.status`: the status lines, in words;
- :mod:`~cartpend_ocp.explore.figures`: the pictures of a state and their PNG bytes;
- :mod:`~cartpend_ocp.explore.widgets`: the ipywidgets panel over all this (sliders, status,
  figures redrawn in place). It alone imports ipywidgets (``pip install
  'cartpend-ocp[notebooks]'``); nothing here imports it.

``notebooks/07_explore.ipynb`` uses it; ``docs/notebooks.md`` describes it.
"""

from cartpend_ocp.explore.funnel import Funnel, funnel_of
from cartpend_ocp.explore.knobs import Knob, changed, keys_of, knobs_of, value_of
from cartpend_ocp.explore.state import (
    REFUSED,
    ExploreSettings,
    ExploreState,
    Step,
    builds,
    rebuilt,
    replan,
    start,
    with_settings,
)
from cartpend_ocp.explore.status import status_lines

__all__ = [
    "REFUSED",
    "ExploreSettings",
    "ExploreState",
    "Funnel",
    "Knob",
    "Step",
    "builds",
    "changed",
    "funnel_of",
    "keys_of",
    "knobs_of",
    "rebuilt",
    "replan",
    "start",
    "status_lines",
    "value_of",
    "with_settings",
]
