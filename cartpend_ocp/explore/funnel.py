"""The closed-loop funnel of a plan: its tracking controller tried on a few plants.

:func:`funnel_of` designs the time-varying LQR along a verified plan (the control room's
:func:`~cartpend_ocp.control.tvlqr.design`, with the scenario's ``tracking:`` settings) and
runs a small Monte Carlo of the scenario's ``plant:`` (the plants that differ from the model,
``docs/tracking.md``), closed loop only, with the runs' paths kept for the funnel picture.
The runs are judged against the scenario's own obstacles and rail. A plan the controller
cannot hold (it does not end at rest in an equilibrium) gives a funnel with no runs and the
reason.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from cartpend_ocp.control.gains import GainTable
from cartpend_ocp.control.montecarlo import MonteCarlo, monte_carlo
from cartpend_ocp.control.settings import geometry_of, plant_spec, success_of, tracking_settings
from cartpend_ocp.control.tvlqr import TrackingError, design
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.schema import Scenario


@dataclass(frozen=True, eq=False)
class Funnel:
    """A plan's controller and its closed-loop runs.

    Attributes
    ----------
    runs : how many runs were asked for.
    seed : the seed they were drawn with.
    reason : why there are none (empty when there are).
    table : the gains along the plan (None without).
    mc : the Monte Carlo, closed loop, paths kept (None without).
    seconds : wall time of the design and the runs [s].
    """

    runs: int
    seed: int
    reason: str = ""
    table: GainTable | None = field(default=None, repr=False)
    mc: MonteCarlo | None = field(default=None, repr=False)
    seconds: float = 0.0

    @property
    def rate(self) -> float:
        """The fraction of closed-loop runs that succeed (nan without runs)."""
        return float("nan") if self.mc is None else self.mc.rate()


def funnel_of(scenario: Scenario, plan: Trajectory, runs: int, seed: int = 0) -> Funnel:
    """The funnel of ``plan`` (verified for ``scenario``): ``runs`` plants of its ``plant:``."""
    began = time.perf_counter()
    model = scenario.model.to_model()
    try:
        settings = tracking_settings(scenario.tracking)
        table = design(plan, model, scenario.limits.force, settings)
    except TrackingError as err:
        return Funnel(runs, seed, f"no controller for this plan: {err}")
    mc = monte_carlo(
        table,
        model,
        plant_spec(scenario.plant),
        geometry_of(scenario),
        runs=runs,
        seed=seed,
        success=success_of(scenario.tracking),
        open_loop=False,
        keep=True,
        start=plan.initial,
    )
    return Funnel(runs, seed, "", table, mc, time.perf_counter() - began)
