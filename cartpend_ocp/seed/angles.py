"""Choosing the raise angle of the completed method: every angle checked, the best kept.

Each raise ``delta`` (signed, both sides of hanging, below and above the rail) is a member of
the frictionless five-phase family (:mod:`cartpend_ocp.seed.family`), checked against the
scenario without simulating: does some carry ``t >= 0`` stop the cart at the goal
(``distance``), does the cart stay on the rail (``rail``), the force within its limit
(``force``), the rod clear of the obstacles (``clearance``), the duration within its bounds
(``duration``)? The feasible angle of least objective ``effort int F^2 dt + time T`` is
chosen; when there is none, :func:`why_none` says which checks stop it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from cartpend_ocp.physics.model import CartPendulum
from cartpend_ocp.physics.obstacles import Obstacle
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.seed.family import Member, least_clearance, member, near_obstacles

CHECKS = ("distance", "rail", "force", "clearance", "duration")
"""The checks an angle can fail, in the order reported."""
SCAN_STEP = 0.01
"""Spacing [rad] of the raise angles scanned, from ``SCAN_STEP`` to ``pi - SCAN_STEP`` on
either side of hanging."""
REFINE_STEP = 0.001
"""Spacing [rad] of the second scan, within one ``SCAN_STEP`` of the best angle."""
SEARCH_MARGIN = 5e-4
"""Margin [m] by which the scan asks the rod to beat the clearance and the cart the rail:
the scan samples the path (every 0.5 mm of carry travel, 1000 points a swing), the exact
trajectory is checked afterwards."""


@dataclass(frozen=True)
class AngleCheck:
    """One raise angle against the scenario.

    Attributes
    ----------
    delta : signed raise from hanging [rad]; ``theta_t = theta_down + delta``.
    carry : duration of each carry [s]; None when no carry stops the cart at the goal (the
        other figures are then those of the transfer without carries).
    shortest : distance covered without carries [m], signed.
    peak_force : largest ``|F|`` [N].
    rail_margin : least distance of the cart inside the rail [m], negative outside; nan
        when a cheap check (``distance``, ``force``, ``duration``) failed.
    clearance : least rod-obstacle distance [m] (inf without obstacles, nan as
        ``rail_margin``; above the clearance asked for, only a lower bound).
    duration : [s].
    objective : ``effort int F^2 dt + time T`` of the scenario's weights.
    failures : the :data:`CHECKS` it fails.
    """

    delta: float
    carry: float | None
    shortest: float
    peak_force: float
    rail_margin: float
    clearance: float
    duration: float
    objective: float
    failures: tuple[str, ...]

    @property
    def feasible(self) -> bool:
        """True when it fails no check."""
        return not self.failures


def hanging_angle(theta: float) -> float | None:
    """The hanging angle ``pi + 2 pi k`` equal to ``theta`` [rad] (to 1e-9), else None."""
    k = round((theta - math.pi) / (2 * math.pi))
    down = math.pi + 2 * math.pi * k
    return down if abs(theta - down) <= 1e-9 else None


def check_angle(
    scenario: Scenario, model: CartPendulum, delta: float, *, exact_reach: bool = False
) -> AngleCheck | None:
    """The :class:`AngleCheck` of the raise ``delta`` [rad] (frictionless ``model``).

    None when one of its swings does not exist (no constant force does it).

    The cheap checks come first (``distance``, ``force``, ``duration``); the path is checked
    against the rail and the obstacles only when they pass (else ``rail_margin`` and
    ``clearance`` are nan). ``exact_reach``: the angle was solved to cover the distance
    without carries, so a carry within rounding of zero is taken as zero.
    """
    start, goal = scenario.task.start, scenario.task.goal
    found = member(model, start.theta, delta, goal.x - start.x)
    if found is None:
        return None
    if exact_reach:
        found = replace(found, carry=0.0)
    weights = scenario.ocp.objective
    objective = weights.effort * found.effort() + weights.time * found.duration
    failures = _cheap_failures(scenario, found)
    rail = clearance = math.nan
    if not failures:
        needed = scenario.obstacles.clearance + SEARCH_MARGIN
        shapes = scenario.obstacles.shapes()
        path = found.path(model, start.x, near_obstacles(shapes, model.rod_length, needed))
        low, high = scenario.limits.rail
        rail = float(np.min(np.minimum(path[:, 0] - low, high - path[:, 0])))
        clearance = least_clearance(path, shapes, model.rod_length, needed)
        failures = tuple(
            name
            for name, failed in (
                ("rail", rail < SEARCH_MARGIN),
                ("clearance", bool(scenario.obstacles.items) and clearance < needed),
            )
            if failed
        )
    figures = (found.carry, found.shortest, found.peak_force, rail, clearance, found.duration)
    return AngleCheck(delta, *figures, objective, failures)


def _cheap_failures(scenario: Scenario, found: Member) -> tuple[str, ...]:
    """Which of ``distance``, ``force``, ``duration`` the member fails."""
    bounds = scenario.task.duration
    failed = {
        "distance": found.carry is None,
        "force": found.peak_force > scenario.limits.force,
        "duration": not bounds.min <= found.duration <= bounds.max,
    }
    return tuple(name for name in CHECKS if failed.get(name))


def scan(scenario: Scenario, model: CartPendulum, deltas: np.ndarray) -> tuple[AngleCheck, ...]:
    """The checks of the raise angles ``deltas`` (K,) [rad] whose swings exist."""
    checks = (check_angle(scenario, model, float(d)) for d in deltas)
    return tuple(c for c in checks if c is not None)


def scan_grid() -> np.ndarray:
    """The first scan's raise angles [rad]: both sides of hanging, every :data:`SCAN_STEP`."""
    side = np.arange(SCAN_STEP, math.pi - 0.5 * SCAN_STEP, SCAN_STEP)
    return np.concatenate([-side[::-1], side])


def choose(
    scenario: Scenario, model: CartPendulum
) -> tuple[tuple[AngleCheck, ...], tuple[AngleCheck, ...]]:
    """All checks of the scan and its refinement, and the feasible ones, best first.

    The scan is :func:`scan_grid`, plus the angles whose transfer covers the goal's distance
    without carries (:func:`no_carry_angles`); around the best feasible angle a second scan
    every :data:`REFINE_STEP` within one :data:`SCAN_STEP`.
    """
    checks = scan(scenario, model, scan_grid())
    exact = (
        check_angle(scenario, model, d, exact_reach=True)
        for d in no_carry_angles(scenario, model, checks)
    )
    checks = checks + tuple(c for c in exact if c is not None)
    feasible = sorted((c for c in checks if c.feasible), key=lambda c: c.objective)
    if feasible:
        best = feasible[0].delta
        fine = best + np.arange(-SCAN_STEP, SCAN_STEP + 0.5 * REFINE_STEP, REFINE_STEP)
        checks = checks + scan(scenario, model, fine[np.abs(fine - best) > 1e-12])
        feasible = sorted((c for c in checks if c.feasible), key=lambda c: c.objective)
    return checks, tuple(feasible)


def no_carry_angles(
    scenario: Scenario, model: CartPendulum, checks: tuple[AngleCheck, ...]
) -> list[float]:
    """Raise angles [rad] whose transfer without carries ends exactly at the goal.

    The roots of ``shortest(delta) = distance`` between neighbouring scanned angles, by
    bisection.
    """
    distance = scenario.task.goal.x - scenario.task.start.x
    roots = []
    for a, b in zip(checks[:-1], checks[1:], strict=True):
        if (
            0 < b.delta - a.delta <= 1.5 * SCAN_STEP
            and (a.shortest - distance) * (b.shortest - distance) < 0
        ):
            roots.append(
                _bisect(lambda d: _shortest(scenario, model, d) - distance, a.delta, b.delta)
            )
    return roots


def _shortest(scenario: Scenario, model: CartPendulum, delta: float) -> float:
    found = member(model, scenario.task.start.theta, delta, None)
    return math.nan if found is None else found.shortest


def _bisect(fun: Callable[[float], float], low: float, high: float) -> float:
    """A root of ``fun`` in ``[low, high]`` (a sign change) to 1e-13 rad."""
    f_low = fun(low)
    while high - low > 1e-13:
        mid = 0.5 * (low + high)
        f_mid = fun(mid)
        if not math.isfinite(f_mid):
            return mid
        if (f_mid < 0) == (f_low < 0):
            low, f_low = mid, f_mid
        else:
            high = mid
    return 0.5 * (low + high)


def blocked_by(checks: tuple[AngleCheck, ...]) -> dict[str, int]:
    """How many of the angles fail each check.

    ``distance`` for those that cannot stop at the goal; the others only among the angles that
    pass the cheaper checks before them.
    """
    counts = {name: sum(name in c.failures for c in checks) for name in CHECKS}
    return {name: count for name, count in counts.items() if count}


def why_none(scenario: Scenario, model: CartPendulum, checks: tuple[AngleCheck, ...]) -> str:
    """One line: why no raise angle of ``checks`` passes every check.

    It names what fails for the angles that can stop the cart at the goal (with the nearest
    each comes to passing) and, with obstacles below the rail, what the least raise that
    lifts the rod over them (:func:`passing_raise`) would need.
    """
    distance = scenario.task.goal.x - scenario.task.start.x
    reach = [c for c in checks if "distance" not in c.failures]
    if not reach:
        text = f"no raise angle stops the cart at the goal {distance:.3g} m away"
    else:
        causes = [
            _cause(scenario, cause, reach) for cause in ("force", "duration", "rail", "clearance")
        ]
        text = (
            f"no raise angle works: of the {len(reach)} that stop the cart at the goal "
            f"{distance:.3g} m away ({_spread(reach)}), " + "; ".join(c for c in causes if c)
        )
    hint = _passing_hint(scenario, model)
    return f"{text}. {hint}" if hint else text


def _cause(scenario: Scenario, cause: str, reach: list[AngleCheck]) -> str:
    """How many of ``reach`` fail ``cause``, and the nearest any of them comes to passing."""
    failing = [c for c in reach if cause in c.failures]
    if not failing:
        return ""
    count = f"{len(failing)} of them" if len(failing) < len(reach) else "all"
    if cause in ("rail", "clearance"):
        count = f"{len(failing)} of the rest" if len(failing) < len(reach) else "all"
    if cause == "rail":
        near = max(failing, key=lambda c: c.rail_margin)
        return f"{count} leave the rail (the least by {-near.rail_margin * 1000:.0f} mm)"
    if cause == "force":
        near = min(failing, key=lambda c: c.peak_force)
        limit = scenario.limits.force
        return f"{count} need more force (the least {near.peak_force:.3g} N > {limit:g} N)"
    if cause == "clearance":
        near = max(failing, key=lambda c: c.clearance)
        best = (
            f"cuts {-near.clearance * 1000:.1f} mm into one"
            if near.clearance < 0
            else f"comes within {near.clearance * 1000:.1f} mm"
        )
        return (
            f"{count} bring the rod too near an obstacle (the best {best}, clearance "
            f"{scenario.obstacles.clearance * 1000:g} mm)"
        )
    bounds = scenario.task.duration
    spans = [c.duration for c in failing]
    allowed = f"[{bounds.min:g}, {bounds.max:g}] s"
    return f"{count} take {min(spans):.3g}..{max(spans):.3g} s, outside {allowed}"


def passing_raise(scenario: Scenario) -> tuple[float, str] | None:
    """The least raise [rad] over every obstacle below the rail, and the one that asks most.

    The raise lifts the whole rod ``clearance`` above the top of every obstacle below the rail
    between start and goal; None without such obstacles (or when one reaches the rail).
    """
    start, goal = scenario.task.start.x, scenario.task.goal.x
    low, high = min(start, goal), max(start, goal)
    length, gap = scenario.model.rod_length, scenario.obstacles.clearance
    asks = []
    for obstacle in scenario.obstacles.shapes():
        (left, right), top = _extent(obstacle)
        if right >= low and left <= high and top < -gap:
            asks.append((math.acos(min(1.0, -(top + gap) / length)), obstacle.name))
    return max(asks) if asks else None


def _passing_hint(scenario: Scenario, model: CartPendulum) -> str:
    """What the least raise over the obstacles needs: distance without carries, carry force."""
    found = passing_raise(scenario)
    if found is None:
        return ""
    raise_, name = found
    start, goal = scenario.task.start, scenario.task.goal
    side = 1.0 if goal.x >= start.x else -1.0
    passing = member(model, start.theta, side * raise_, goal.x - start.x)
    if passing is None:
        return ""
    return (
        f"Passing over {name!r} in the carries needs a raise of at least {raise_:.3f} rad: "
        f"without carries that transfer covers {passing.shortest:.3g} m, and its carry "
        f"needs {abs(passing.forces[1]):.3g} N (limit {scenario.limits.force:g} N)"
    )


def _extent(obstacle: Obstacle) -> tuple[tuple[float, float], float]:
    """``((x_min, x_max), y_max)`` [m] of a box or a circle."""
    if hasattr(obstacle, "radius"):
        (cx, cy), r = obstacle.center, obstacle.radius
        return (cx - r, cx + r), cy + r
    return obstacle.x, obstacle.y[1]


def _spread(checks: list[AngleCheck]) -> str:
    """``raise -1.5..-1.2, +1.3..+1.6 rad``: the ranges of the angles, by side."""
    parts = []
    for side in (-1.0, 1.0):
        values = [c.delta for c in checks if c.delta * side > 0]
        if values:
            parts.append(f"{min(values):+.2f}..{max(values):+.2f}")
    return "raise " + ", ".join(parts) + " rad"
