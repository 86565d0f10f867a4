"""The control room: a time-varying LQR along a verified plan, its Monte Carlo, the law for the rig.

Read in this order:

- :mod:`~cartpend_ocp.control.riccati`: the discrete algebraic Riccati equation (doubling, no
  scipy) and the backward recursion;
- :mod:`~cartpend_ocp.control.discretise`: the exact zero-order-hold linearisation along a
  reference;
- :mod:`~cartpend_ocp.control.gains`: :class:`GainTable`, the law the rig applies and
  ``gains.csv``;
- :mod:`~cartpend_ocp.control.tvlqr`: :func:`design`, the table along a plan;
- :mod:`~cartpend_ocp.control.plant` and :mod:`~cartpend_ocp.control.stepper`: the plants a
  Monte Carlo draws and their compiled controller period;
- :mod:`~cartpend_ocp.control.closed_loop`: sensor, rate estimate, closed- and open-loop runs;
- :mod:`~cartpend_ocp.control.montecarlo`: :func:`monte_carlo`, reproducible with its seed on
  any executor;
- :mod:`~cartpend_ocp.control.robust`: :func:`tighten`, re-planning with the margins the Monte
  Carlo shows are missing;
- :mod:`~cartpend_ocp.control.export`: the law as C code;
- :mod:`~cartpend_ocp.control.settings`: the room's settings from a scenario's ``tracking:``
  and ``plant:`` sections.

Its pictures are in :mod:`cartpend_ocp.viz.tracking`, the ``tracking/`` directory of a run in
:mod:`cartpend_ocp.runs.tracking`; ``docs/tracking.md`` explains it all.
"""

from cartpend_ocp.control.closed_loop import Runs, Sensor, simulate_runs
from cartpend_ocp.control.export import c_source, law_function
from cartpend_ocp.control.gains import GAINS_HEADER, GainTable
from cartpend_ocp.control.montecarlo import MonteCarlo, PlantSpec, Success, monte_carlo
from cartpend_ocp.control.plant import Variation
from cartpend_ocp.control.riccati import RiccatiError, solve_dare
from cartpend_ocp.control.robust import Tightened, replan, tighten
from cartpend_ocp.control.settings import geometry_of, plant_spec, success_of, tracking_settings
from cartpend_ocp.control.stepper import Geometry
from cartpend_ocp.control.tvlqr import TrackingError, TrackingSettings, design

__all__ = [
    "GAINS_HEADER",
    "GainTable",
    "Geometry",
    "MonteCarlo",
    "PlantSpec",
    "RiccatiError",
    "Runs",
    "Sensor",
    "Success",
    "Tightened",
    "TrackingError",
    "TrackingSettings",
    "Variation",
    "c_source",
    "design",
    "geometry_of",
    "law_function",
    "monte_carlo",
    "plant_spec",
    "replan",
    "simulate_runs",
    "solve_dare",
    "success_of",
    "tighten",
    "tracking_settings",
]
