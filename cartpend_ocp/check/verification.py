"""Verification of a trajectory by a code path separate from the transcription.

Each mesh interval is re-integrated from its node state with the interval's constant force by
an adaptive integrator (CVODES, tight tolerances); the defect is the largest absolute
difference (inf-norm over the state) from the next node. Between the nodes the trajectory is
sampled densely on its own interpolant (the collocation polynomial for an optimal solution)
and the rail, the force limit and the exact rod-obstacle distance are checked there.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from cartpend_ocp.physics.model import CartPendulum
from cartpend_ocp.physics.simulation import integrate_intervals
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.schema import Scenario


@dataclass(frozen=True)
class Tolerances:
    """What :func:`verify` accepts.

    Attributes
    ----------
    defect : largest interval defect (inf-norm of the state, SI units).
    rail : largest excursion beyond the rail on the dense grid [m].
    clearance : how far below the clearance the dense rod distance may fall [m].
    force : excess over the force limit [N].
    boundary : error at fixed start and goal components (SI units).
    samples : dense samples per interval, fewer where that would space them closer than
        ``spacing``.
    spacing : the finest spacing [s] worth sampling (a trajectory with nodes every 5 ms,
        like the analytic one, is not sampled 20 times finer than an optimal one; the least
        clearance and rail margin are refined around their least sample anyway).
    """

    defect: float = 1e-4
    rail: float = 1e-4
    clearance: float = 1e-4
    force: float = 1e-6
    boundary: float = 1e-6
    samples: int = 20
    spacing: float = 5e-4


DEFAULT_TOLERANCES = Tolerances()


@dataclass(frozen=True)
class Verification:
    """The figures a verification found, and whether they pass.

    Attributes
    ----------
    max_defect : largest interval defect (inf-norm, SI units).
    interval_defects : (N,) defect of each interval.
    min_clearance : least signed rod distance to any obstacle, on the dense grid and refined
        around its least sample (``inf`` without obstacles) [m].
    rail_margin : least distance of the cart inside the rail, the same way [m]; negative by
        the largest excursion.
    max_abs_force : peak ``|F|`` [N].
    boundary_error : largest error at the fixed start and goal components.
    duration : final minus initial time [s].
    passed : every figure within :class:`Tolerances`.
    problems : one line per failed check.
    """

    max_defect: float
    interval_defects: np.ndarray = field(repr=False)
    min_clearance: float
    rail_margin: float
    max_abs_force: float
    boundary_error: float
    duration: float
    passed: bool
    problems: tuple[str, ...] = ()

    def figures(self) -> dict[str, float]:
        """The scalar figures as a mapping."""
        names = ("max_defect", "min_clearance", "rail_margin", "max_abs_force")
        return {n: float(getattr(self, n)) for n in (*names, "boundary_error", "duration")}


def verify(
    scenario: Scenario, trajectory: Trajectory, tolerances: Tolerances = DEFAULT_TOLERANCES
) -> Verification:
    """Re-simulate ``trajectory`` interval by interval and check every limit densely."""
    model = scenario.model.to_model()
    defects = interval_defects(model, trajectory)
    times = check_times(trajectory, tolerances)
    length = scenario.model.rod_length
    clearance = trajectory.least_clearance(scenario.obstacles.shapes(), length, times)
    margin = trajectory.least_rail_margin(scenario.limits.rail, times)
    peak = float(np.max(np.abs(trajectory.force)))
    boundary = boundary_error(scenario, trajectory)
    figures = {
        "max_defect": float(np.max(defects)),
        "min_clearance": clearance,
        "rail_margin": margin,
        "max_abs_force": peak,
        "boundary_error": boundary,
        "duration": trajectory.duration,
    }
    problems = tuple(_problems(scenario, figures, tolerances))
    return Verification(interval_defects=defects, passed=not problems, problems=problems, **figures)


def interval_defects(model: CartPendulum, trajectory: Trajectory) -> np.ndarray:
    """Defect (N,) of each interval: ``|integrated end - next node|_inf``."""
    s0, F = trajectory.states[:-1], trajectory.force[:-1]
    h = np.diff(trajectory.t)
    try:
        ends = integrate_intervals(model, s0, F, h)
    except RuntimeError:  # the integrator gave up (stiff or diverging): unverifiable
        return np.full(h.size, np.inf)
    defects = np.max(np.abs(ends - trajectory.states[1:]), axis=1)
    return np.where(np.isfinite(defects), defects, np.inf)


def check_times(trajectory: Trajectory, tolerances: Tolerances = DEFAULT_TOLERANCES) -> np.ndarray:
    """Times (K,) [s] of the dense check: evenly spaced in each interval, and the last node.

    Each interval gets ``tolerances.samples`` points, or fewer (at least 2) where they would
    lie closer than ``tolerances.spacing``.
    """
    t = trajectory.t
    h = np.diff(t)
    counts = np.clip(np.ceil(h / tolerances.spacing), 2, tolerances.samples).astype(int)
    start = np.repeat(t[:-1], counts)
    offset = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    return np.append(start + np.repeat(h / counts, counts) * offset, t[-1])


def boundary_error(scenario: Scenario, trajectory: Trajectory) -> float:
    """Largest error at the fixed components of the start and the goal."""
    errors = [0.0]
    for state, actual in (
        (scenario.task.start, trajectory.initial),
        (scenario.task.goal, trajectory.final),
    ):
        errors += [abs(actual[i] - v) for i, v in enumerate(state.values()) if v is not None]
    return float(max(errors))


def _problems(scenario: Scenario, fig: dict[str, float], tol: Tolerances) -> Iterator[str]:
    limits, task = scenario.limits, scenario.task
    if not fig["max_defect"] <= tol.defect:
        yield f"interval defect {fig['max_defect']:.3g} exceeds {tol.defect:g}"
    if not fig["rail_margin"] >= -tol.rail:
        yield f"the cart leaves the rail by {-fig['rail_margin'] * 1000:.3g} mm"
    clearance = scenario.obstacles.clearance
    if not fig["min_clearance"] >= clearance - tol.clearance:
        yield (
            f"the rod comes within {fig['min_clearance'] * 1000:.3g} mm of an obstacle "
            f"(clearance {clearance * 1000:g} mm)"
        )
    if not fig["max_abs_force"] <= limits.force + tol.force:
        yield f"peak force {fig['max_abs_force']:.4g} N exceeds the limit {limits.force:g} N"
    if not fig["boundary_error"] <= tol.boundary:
        yield f"start or goal missed by {fig['boundary_error']:.3g}"
    duration = fig["duration"]
    if not task.duration.min - 1e-9 <= duration <= task.duration.max + 1e-9:
        yield (
            f"duration {duration:.4g} s outside [{task.duration.min:g}, {task.duration.max:g}] s"
        )
