"""Why a solve did not end verified: the violated constraint families, ranked, in words.

:func:`diagnose` looks at a trajectory (the last Ipopt iterate, unpacked, even when the solve
failed) under a scenario and lists every family that is violated - the dynamics between the
nodes, the rail, the force limit, each obstacle by name, the start and goal states, the
duration - with where and by how much, worst first. A family is reported when it exceeds the
verification's tolerance; the rank is the violation in units of what a user would call a
real miss (:data:`SCALES`: 1 mm for the rail and the obstacles, a defect of 0.1 SI units,
1 % of the force limit, :data:`BOUNDARY_SCALES` at the start and goal), so that when Ipopt
spreads an infeasibility over the dynamics and an obstacle, the obstacle comes first.
Hints that explain an infeasible task follow the violations: a force limit saturated over
most of the horizon, a duration at its bound.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from cartpend_ocp.check.verification import DEFAULT_TOLERANCES, Tolerances, check_times
from cartpend_ocp.physics.model import STATE_NAMES, STATE_UNITS
from cartpend_ocp.physics.obstacles import rod_distance
from cartpend_ocp.physics.simulation import integrate_intervals
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.schema import Scenario

SCALES = {"rail": 1e-3, "obstacle": 1e-3, "dynamics": 0.1, "force": 0.01}
"""What counts as one unit of severity per family (SI units; force: share of the limit)."""
BOUNDARY_SCALES = (1e-3, 1e-3, 1e-2, 1e-2)
"""One unit of severity at the start and goal: 1 mm, 1 mrad, 1 cm/s, 10 mrad/s."""
SATURATED = 0.99
"""Share of the force limit above which the force counts as saturated."""
SATURATION_HINT = 0.5
"""Share of the horizon with a saturated force from which the hint is given."""


@dataclass(frozen=True)
class Violation:
    """One violated constraint family.

    Attributes
    ----------
    family : ``dynamics``, ``rail``, ``force``, ``obstacle``, ``boundary``, ``duration``.
    severity : the violation in units of :data:`SCALES` (dimensionless).
    text : what is violated, where and by how much.
    """

    family: str
    severity: float
    text: str


def diagnose(
    scenario: Scenario, trajectory: Trajectory | None, tolerances: Tolerances = DEFAULT_TOLERANCES
) -> tuple[str, ...]:
    """Ranked lines on what ``trajectory`` violates under ``scenario``, then hints.

    Empty when nothing is violated and no hint applies.
    """
    if trajectory is None:
        return ("no iterate to diagnose: the solver did not run",)
    found = violations(scenario, trajectory, tolerances)
    ranked = sorted(found, key=lambda v: -v.severity)
    return tuple(v.text for v in ranked) + tuple(hints(scenario, trajectory))


def violations(
    scenario: Scenario, trajectory: Trajectory, tolerances: Tolerances = DEFAULT_TOLERANCES
) -> list[Violation]:
    """Every violated family of ``trajectory`` under ``scenario`` (unordered)."""
    times = check_times(trajectory, tolerances)
    dense = trajectory.state_at(times)
    found = [*_dynamics(scenario, trajectory, tolerances)]
    found += [*_rail(scenario, times, dense, tolerances)]
    found += [*_force(scenario, trajectory, tolerances)]
    found += [*_obstacles(scenario, times, dense, tolerances)]
    found += [*_boundary(scenario, trajectory, tolerances)]
    found += [*_duration(scenario, trajectory)]
    return found


def hints(scenario: Scenario, trajectory: Trajectory) -> list[str]:
    """Why the task may be out of reach: force saturation, duration at a bound."""
    limit, duration = scenario.limits.force, scenario.task.duration
    h = np.diff(trajectory.t)
    saturated = np.abs(trajectory.force[:-1]) >= SATURATED * limit
    share = float(np.sum(h[saturated]) / trajectory.duration)
    at_max = trajectory.duration >= duration.max - 1e-6 and duration.max > duration.min
    if share >= SATURATION_HINT and at_max:
        return [
            f"goal unreachable within duration max {duration.max:g} s: the force limit "
            f"({limit:g} N) is saturated for {share:.0%} of the horizon"
        ]
    if share >= SATURATION_HINT:
        return [f"the force limit ({limit:g} N) is saturated for {share:.0%} of the horizon"]
    if at_max:
        return [f"the duration is at its maximum {duration.max:g} s"]
    return []


def _dynamics(scenario: Scenario, trajectory: Trajectory, tol: Tolerances) -> Iterator[Violation]:
    model = scenario.model.to_model()
    s0, F, h = trajectory.states[:-1], trajectory.force[:-1], np.diff(trajectory.t)
    errors = np.abs(integrate_intervals(model, s0, F, h) - trajectory.states[1:])
    worst = np.max(errors, axis=1)
    bad = worst > tol.defect
    if not np.any(bad):
        return
    k = int(np.argmax(worst))
    i = int(np.argmax(errors[k]))
    t0, t1 = trajectory.t[k], trajectory.t[k + 1]
    yield Violation(
        "dynamics",
        float(worst[k] / SCALES["dynamics"]),
        f"dynamics: the motion breaks the equations of motion on {int(bad.sum())} of "
        f"{worst.size} intervals, worst a defect of {errors[k, i]:.3g} {STATE_UNITS[i]} in "
        f"{STATE_NAMES[i]} on t = {t0:.2f}..{t1:.2f} s (tolerance {tol.defect:g})",
    )


def _rail(
    scenario: Scenario, times: np.ndarray, dense: np.ndarray, tol: Tolerances
) -> Iterator[Violation]:
    low, high = scenario.limits.rail
    x = dense[:, 0]
    excursion = np.maximum(low - x, x - high)
    k = int(np.argmax(excursion))
    if excursion[k] <= tol.rail:
        return
    side = "left" if x[k] < low else "right"
    yield Violation(
        "rail",
        float(excursion[k] / SCALES["rail"]),
        f"rail: the cart runs {excursion[k] * 1000:.1f} mm past the {side} end of the rail "
        f"[{low:g}, {high:g}] m at t = {times[k]:.2f} s",
    )


def _force(scenario: Scenario, trajectory: Trajectory, tol: Tolerances) -> Iterator[Violation]:
    limit = scenario.limits.force
    excess = np.abs(trajectory.force) - limit
    k = int(np.argmax(excess))
    if excess[k] <= tol.force:
        return
    yield Violation(
        "force",
        float(excess[k] / (SCALES["force"] * limit)),
        f"force: |F| = {abs(trajectory.force[k]):.3g} N exceeds the limit {limit:g} N at "
        f"t = {trajectory.t[k]:.2f} s",
    )


def _obstacles(
    scenario: Scenario, times: np.ndarray, dense: np.ndarray, tol: Tolerances
) -> Iterator[Violation]:
    clearance, length = scenario.obstacles.clearance, scenario.model.rod_length
    for index, obstacle in enumerate(scenario.obstacles.shapes(), start=1):
        distance = rod_distance(obstacle, length, dense)
        k = int(np.argmin(distance))
        short = clearance - distance[k]
        if short <= tol.clearance:
            continue
        label = f"obstacle {index}" + (
            "" if obstacle.name == f"obstacle {index}" else f" '{obstacle.name}'"
        )
        where = f"{label} ({obstacle.describe()})"
        if distance[k] < 0:
            what = f"penetrated by {-distance[k] * 1000:.1f} mm"
        else:
            what = f"approached within {distance[k] * 1000:.1f} mm"
        yield Violation(
            "obstacle",
            float(short / SCALES["obstacle"]),
            f"{where} {what} at t = {times[k]:.2f} s (clearance {clearance * 1000:g} mm, "
            f"short by {short * 1000:.1f} mm)",
        )


def _boundary(scenario: Scenario, trajectory: Trajectory, tol: Tolerances) -> Iterator[Violation]:
    for which, state, actual in (
        ("start", scenario.task.start, trajectory.initial),
        ("goal", scenario.task.goal, trajectory.final),
    ):
        for i, wanted in enumerate(state.values()):
            error = abs(actual[i] - wanted) if wanted is not None else 0.0
            if error > tol.boundary:
                yield Violation(
                    "boundary",
                    float(error / BOUNDARY_SCALES[i]),
                    f"{which}: {STATE_NAMES[i]} is {actual[i]:.4g} {STATE_UNITS[i]}, "
                    f"not {wanted:.4g} (off by {error:.3g})",
                )


def _duration(scenario: Scenario, trajectory: Trajectory) -> Iterator[Violation]:
    duration, T = scenario.task.duration, trajectory.duration
    excess = max(duration.min - T, T - duration.max)
    if excess > 1e-9:
        yield Violation(
            "duration",
            float(excess / 1e-3),
            f"duration: {T:.4g} s lies outside [{duration.min:g}, {duration.max:g}] s",
        )
