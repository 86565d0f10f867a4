"""Monte Carlo of the tracking controller: many plants, closed loop and open loop side by side.

A run ``k`` of seed ``s`` draws its plant (:func:`~.plant.draw`) and its sensor noise from
generators of ``(s, k)`` alone, so a Monte Carlo is reproducible with its seed, and run ``k``
is the same whether it is simulated alone, in a vector of 200, or on another process. Work is
cut into :class:`Job` s of consecutive runs, each simulated as one numpy vector
(:func:`~.closed_loop.simulate_runs`); :func:`run_job` is a picklable function of a job, so
the jobs can go to any ``concurrent.futures`` executor (a process pool, Dask's
``Client.get_executor()``).

A run succeeds when the rod never touches an obstacle (least distance above ``contact``),
the cart stays on the rail, and at the end every state component is within :class:`Success`'s
tolerance of the goal.
"""

from __future__ import annotations

from collections.abc import Mapping
from concurrent.futures import Executor
from dataclasses import asdict, dataclass, field

import numpy as np

from cartpend_ocp.control.closed_loop import Runs, Sensor, simulate_runs
from cartpend_ocp.control.gains import GainTable
from cartpend_ocp.control.plant import (
    PlantParameters,
    Variation,
    draw,
    run_generator,
    stiffest,
    substeps_needed,
)
from cartpend_ocp.control.stepper import Geometry
from cartpend_ocp.physics.model import STATE_NAMES, CartPendulum

PERCENTILES = (0, 5, 50, 95, 100)
"""Percentiles [%] reported of each figure's distribution."""


@dataclass(frozen=True)
class PlantSpec:
    """The plant of a Monte Carlo (the ``plant:`` section).

    Attributes
    ----------
    parameters : variations by dotted parameter name (``cart_mass``,
        ``friction.cart_coulomb``...; see :data:`~.plant.PARAMETERS`).
    smoothing : the plant's Coulomb smoothing ``eps`` [m/s, rad/s] (a near-sign friction).
    sensor : noise, quantisation, delay and the velocity estimate.
    force_limit : the actuator's saturation [N]; None: the scenario's limit.
    substeps : RK4 steps per controller period; None: enough for the friction's stiffness.
    """

    parameters: Mapping[str, Variation] = field(default_factory=dict)
    smoothing: float = 1e-4
    sensor: Sensor = Sensor()
    force_limit: float | None = None
    substeps: int | None = None

    def describe(self) -> dict:
        """Plain mapping for ``summary.json``."""
        return {
            "parameters": {name: asdict(v) for name, v in self.parameters.items()},
            "smoothing": self.smoothing,
            "sensor": asdict(self.sensor),
            "force_limit": self.force_limit,
            "substeps": self.substeps,
        }


@dataclass(frozen=True)
class Success:
    """Tolerances of a successful run.

    The largest final error of each state component ``|s(end) - goal|`` [m, rad, m/s, rad/s],
    and the rod-obstacle distance [m] at or below which the rod touches.
    """

    x: float = 0.01
    theta: float = 0.05
    dx: float = 0.05
    dtheta: float = 0.25
    contact: float = 0.0

    def of(self, runs: Runs, goal: np.ndarray) -> dict[str, np.ndarray]:
        """Boolean arrays (R,): ``goal``, ``clear``, ``on_rail`` and ``success``."""
        tolerance = np.array([self.x, self.theta, self.dx, self.dtheta])
        at_goal = np.all(np.abs(runs.final - goal) <= tolerance, axis=1)
        clear = runs.clearance > self.contact
        on_rail = runs.rail_margin >= 0.0
        return {
            "goal": at_goal,
            "clear": clear,
            "on_rail": on_rail,
            "success": at_goal & clear & on_rail,
        }


@dataclass(frozen=True, eq=False)
class Job:
    """Runs ``first .. first + count - 1`` of a Monte Carlo, for one worker.

    ``loops`` says which loops to simulate, in order: True closed, False open (the
    feedforward alone); they are simulated side by side in one vector.
    """

    table: GainTable
    nominal: PlantParameters
    spec: PlantSpec
    geometry: Geometry
    start: np.ndarray
    seed: int
    first: int
    count: int
    loops: tuple[bool, ...] = (True, False)
    keep: bool = False


def run_job(job: Job) -> tuple[Runs, ...]:
    """Simulate a job's runs, one vector for all its loops; the runs of each loop, in order.

    A picklable function of a picklable job, for any ``concurrent.futures`` executor.
    """
    numbers = np.arange(job.first, job.first + job.count)
    variations = dict(job.spec.parameters)
    plants = draw(job.nominal, variations, job.seed, numbers, job.spec.smoothing)
    noise = np.stack(
        [
            run_generator(job.seed, int(k), "noise").standard_normal((job.table.rows, 2))
            for k in numbers
        ]
    )
    substeps = job.spec.substeps or substeps_needed(
        stiffest(job.nominal, variations, job.spec.smoothing), job.table.period
    )
    copies = len(job.loops)
    every = np.tile(np.arange(job.count), copies)
    runs = simulate_runs(
        job.table,
        plants.take(every),
        job.start,
        job.spec.sensor,
        noise[every],
        job.geometry,
        substeps=substeps,
        feedback=np.repeat(np.asarray(job.loops, dtype=bool), job.count),
        force_limit=job.spec.force_limit,
        keep=job.keep,
    )
    return tuple(runs.take(slice(i * job.count, (i + 1) * job.count)) for i in range(copies))


@dataclass(frozen=True, eq=False)
class MonteCarlo:
    """Closed-loop and open-loop runs of the same plants and noise.

    Attributes
    ----------
    closed, open : the runs (``open`` None when not simulated).
    goal : (4,) the state to reach.
    success : the tolerances applied.
    seed, runs : what the runs were drawn with.
    spec : the plant.
    """

    closed: Runs
    open: Runs | None
    goal: np.ndarray
    success: Success
    seed: int
    runs: int
    spec: PlantSpec

    def outcome(self, which: str = "closed") -> dict[str, np.ndarray]:
        """:meth:`Success.of` for the ``closed`` or ``open`` runs."""
        return self.success.of(getattr(self, which), self.goal)

    def rate(self, which: str = "closed") -> float:
        """The fraction of successful runs."""
        return float(np.mean(self.outcome(which)["success"]))

    def summary(self) -> dict:
        """Figures for ``summary.json``: rates, percentiles, tolerances, the plant."""
        loops = {"closed_loop": self.closed, "open_loop": self.open}
        return {
            "runs": self.runs,
            "seed": self.seed,
            **{
                name: _figures(r, self.success.of(r, self.goal), self.goal)
                for name, r in loops.items()
                if r is not None
            },
            "success_tolerances": asdict(self.success),
            "plant": self.spec.describe(),
        }


def monte_carlo(
    table: GainTable,
    model: CartPendulum,
    spec: PlantSpec,
    geometry: Geometry,
    *,
    runs: int = 200,
    seed: int = 0,
    success: Success = Success(),
    open_loop: bool = True,
    keep: bool = False,
    executor: Executor | None = None,
    jobs: int = 1,
    start: np.ndarray | None = None,
) -> MonteCarlo:
    """Simulate ``runs`` plants drawn about ``model`` under ``table``, and open loop beside.

    Parameters
    ----------
    table : the controller (its first reference row is the start; its last, the goal).
    model : the plan's model, the nominal plant.
    spec : how the plant differs from it.
    geometry : obstacles and rail.
    runs, seed : how many runs, and the seed they are drawn with.
    success : what a successful run is.
    open_loop : also simulate the feedforward alone.
    keep : keep every run's states and forces (pictures).
    executor : where the jobs run (None: here, one after the other).
    jobs : how many jobs the runs are cut into (each simulates its runs closed and open loop
        side by side, in one vector).
    start : (4,) the initial state; default the table's first reference (the plan's start
        when that is at rest, as every scenario's start is).
    """
    nominal = PlantParameters.of(model, 1)
    start = table.reference[0] if start is None else np.asarray(start, dtype=float)
    loops = (True, False) if open_loop else (True,)
    edges = np.linspace(0, runs, max(1, min(jobs, runs)) + 1).astype(int)
    work = [
        Job(table, nominal, spec, geometry, start, seed, int(a), int(b - a), loops, keep)
        for a, b in zip(edges[:-1], edges[1:], strict=True)
    ]
    done = list(executor.map(run_job, work)) if executor else [run_job(job) for job in work]
    closed = Runs.joined([parts[0] for parts in done])
    opened = Runs.joined([parts[1] for parts in done]) if open_loop else None
    return MonteCarlo(closed, opened, table.reference[-1], success, seed, runs, spec)


def _figures(runs: Runs, outcome: dict[str, np.ndarray], goal: np.ndarray) -> dict:
    """Success rate, failure counts and percentiles of one loop's runs."""
    error = runs.final - goal

    def spread(values: np.ndarray) -> dict[str, float | None]:
        if not np.all(np.isfinite(values)):  # no obstacles: every clearance is inf
            return {f"p{p}": None for p in PERCENTILES}
        return {f"p{p}": float(np.percentile(values, p)) for p in PERCENTILES}

    return {
        "success_rate": float(np.mean(outcome["success"])),
        "failures": {
            "goal_missed": int(np.sum(~outcome["goal"])),
            "obstacle_touched": int(np.sum(~outcome["clear"])),
            "off_rail": int(np.sum(~outcome["on_rail"])),
        },
        "least_clearance": spread(runs.clearance),
        "rail_margin": spread(runs.rail_margin),
        "final_error": {name: spread(np.abs(error[:, i])) for i, name in enumerate(STATE_NAMES)},
        "peak_force": spread(runs.peak_force),
        "saturated_fraction": spread(runs.saturated),
    }
