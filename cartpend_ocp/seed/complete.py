"""The seed's method completed: five phases from rest at the start to rest at the goal.

1. **raise** ``theta_d -> theta_t`` under a constant force (:mod:`~cartpend_ocp.seed.transfer`);
2. **carry** at ``theta_t``, accelerating: ``F = (M+m) g tan(theta_t) + B_c(dx)``;
3. **swing** over ``theta_t -> theta_m = 2 theta_d - theta_t`` under a constant force (zero
   without friction: half a free swing through hanging, the cart coasting);
4. **brake**: carry at ``theta_m``, decelerating, ``F = (M+m) g tan(theta_m) + B_c(dx)``;
5. **lower** ``theta_m -> theta_d`` under a constant force.

Every phase ends at rest in theta. The raise angle is chosen by :mod:`~cartpend_ocp.seed.angles`
(or taken from ``analytic.target_angle``); the carry durations ``(t2, t4)`` bring the cart to
the goal at rest: without friction in closed form (``t2 = t4``, the root of a quadratic), with
friction by Newton's method on ``(t2, t4)`` from there, each trial's swing and lowering forces
found again by the friction root find. The trajectory is then checked exactly (the seed's
:func:`~cartpend_ocp.analytic.figures_of`, dense between the nodes); the result says whether
it is feasible and, when no angle is, why; and when the task is not a transfer between
hanging rests (a swing-up), that the method does not apply.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from cartpend_ocp.physics.model import STATE_NAMES, CartPendulum, Friction
from cartpend_ocp.physics.trajectory import Phase, Trajectory
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.seed.analytic import AnalyticFigures, figures_of
from cartpend_ocp.seed.angles import AngleCheck, check_angle, choose, hanging_angle, why_none
from cartpend_ocp.seed.five import CarryError, build, solve_carries
from cartpend_ocp.seed.transfer import FORMULA, ROOT_FIND, Transfer, TransferError, has_friction
from cartpend_ocp.seed.transfer import transfer as rest_transfer

TRIES = 4
"""Feasible angles built and checked exactly, best first, before giving up."""
FRICTION_CARRIES = (0.05, 0.1, 0.2, 0.4, 0.8)
"""Least frictionless carry durations [s] of the further angles tried with friction."""
GOAL_TOL = 1e-6
"""Largest miss of the goal (x [m], dx [m/s]) a built trajectory may have."""
STATUSES = ("feasible", "infeasible", "no_angle", "not_applicable")
"""``feasible``: built and every check passed; ``infeasible``: built for the given
``analytic.target_angle`` but a check fails; ``no_angle``: no raise angle passes;
``not_applicable``: the task is not a transfer between hanging rests."""


@dataclass(frozen=True)
class CompleteSolution:
    """The completed five-phase trajectory for a scenario, or why there is none.

    Attributes
    ----------
    status : one of :data:`STATUSES`.
    reason : one line; empty when feasible.
    trajectory : label ``"complete"``, phases ``raise``, ``carry``, ``swing``, ``brake``,
        ``lower``, an exact ``sampler``; None without one.
    target_angle : ``theta_t`` [rad]; None without one.
    mirror_angle : ``theta_m = 2 theta_d - theta_t`` [rad].
    transfers : the raise, swing and lowering (forces [N], durations [s], end states).
    carry_durations : ``(t2, t4)`` [s].
    forces_from : ``frictionless formula`` or ``friction root find``.
    angles : every raise angle checked, in the order scanned.
    scenario : the scenario it was computed for.
    method : ``"complete"``.
    """

    status: str
    reason: str
    trajectory: Trajectory | None = None
    target_angle: float | None = None
    mirror_angle: float | None = None
    transfers: tuple[Transfer, ...] = ()
    carry_durations: tuple[float, float] | None = None
    forces_from: str | None = None
    angles: tuple[AngleCheck, ...] = field(default=(), repr=False)
    scenario: Scenario | None = field(default=None, repr=False, compare=False)
    method: str = "complete"

    @cached_property
    def figures(self) -> AnalyticFigures | None:
        """The seed's figures of the trajectory (None without one)."""
        if self.trajectory is None:
            return None
        return figures_of(self.scenario, self.trajectory)

    @property
    def raise_force(self) -> float | None:
        """Force of the raise [N]."""
        return self.transfers[0].force if self.transfers else None

    @property
    def carry_force(self) -> float | None:
        """``(M+m) g tan(theta_t)`` [N], the first carry's force without friction."""
        if self.target_angle is None:
            return None
        model = self.scenario.model
        weight = (model.cart_mass + model.pendulum_mass) * model.gravity
        return weight * math.tan(self.target_angle)

    def phase(self, name: str) -> Phase:
        """The phase called ``name`` of the trajectory."""
        return next(p for p in self.trajectory.phases if p.name == name)


def complete_trajectory(scenario: Scenario) -> CompleteSolution:
    """The completed trajectory of ``scenario``.

    It never raises for a task it cannot do: the status and reason of the
    :class:`CompleteSolution` say so.
    """
    problem = not_applicable(scenario)
    if problem is not None:
        return CompleteSolution("not_applicable", problem, scenario=scenario)
    model = scenario.model.to_model()
    search_model = model.with_(friction=Friction())
    if scenario.analytic.target_angle is not None:
        return _at_given_angle(scenario, model, search_model)
    checks, feasible = choose(scenario, search_model)
    failures = []
    for candidate in _candidates(feasible, has_friction(model)):
        solution = _built(scenario, model, candidate, checks)
        if solution.status == "feasible":
            return solution
        failures.append(f"raise {candidate.delta:+.3f} rad: {solution.reason}")
    reason = why_none(scenario, search_model, checks) if not failures else "; ".join(failures)
    return CompleteSolution("no_angle", reason, angles=checks, scenario=scenario)


def _candidates(feasible: tuple[AngleCheck, ...], friction: bool) -> list[AngleCheck]:
    """The angles to build, in order.

    The :data:`TRIES` best; with friction, the best, then the best whose frictionless carries
    last at least each of :data:`FRICTION_CARRIES` (friction may ask for more carry than the
    frictionless family needs, near zero carry none works).
    """
    if not friction:
        return list(feasible[:TRIES])
    chosen = []
    for least in (0.0, *FRICTION_CARRIES):
        found = next((c for c in feasible if (c.carry or 0.0) >= least), None)
        if found is not None and found not in chosen:
            chosen.append(found)
    return chosen


def not_applicable(scenario: Scenario) -> str | None:
    """Why the task is not a transfer between hanging rests, or None when it is."""
    start, goal = scenario.task.start, scenario.task.goal
    down = hanging_angle(start.theta)
    if start.dx != 0.0 or start.dtheta != 0.0:
        return "task.start: the completed method starts at rest (dx = dtheta = 0)"
    if down is None:
        return (
            f"task.start.theta: {start.theta:.6g} rad is not hanging (pi + 2 pi k): the "
            "completed method starts hanging at rest"
        )
    if goal.theta is not None and abs(goal.theta - down) > 1e-9:
        return (
            f"task.goal.theta: {goal.theta:.6g} rad is not the start's hanging angle "
            f"{down:.6g}: the completed method ends hanging at rest, it does not do a swing-up"
        )
    if any(v not in (None, 0.0) for v in (goal.dx, goal.dtheta)):
        return "task.goal: the completed method ends at rest (dx = dtheta = 0 or free)"
    if goal.x is None:
        return "task.goal.x: free; the completed method needs a goal position"
    return None


def _at_given_angle(
    scenario: Scenario, model: CartPendulum, search_model: CartPendulum
) -> CompleteSolution:
    """The trajectory for ``analytic.target_angle``.

    Built when some carry reaches the goal, ``feasible`` or ``infeasible`` by its exact
    figures; ``no_angle`` otherwise.
    """
    down = scenario.task.start.theta
    delta = scenario.analytic.target_angle - down
    check = check_angle(scenario, search_model, delta)
    if check is None or check.carry is None:
        why = (
            "no constant-force swing"
            if check is None
            else (
                f"without carries it covers {check.shortest:.3g} m and no carry t >= 0 stops the "
                f"cart at the goal {scenario.task.goal.x - scenario.task.start.x:.3g} m away"
            )
        )
        return CompleteSolution(
            "no_angle",
            f"analytic.target_angle {scenario.analytic.target_angle:.6g}: {why}",
            angles=(check,) if check else (),
            scenario=scenario,
        )
    return _built(scenario, model, check, (check,))


def _built(
    scenario: Scenario, model: CartPendulum, check: AngleCheck, checks: tuple[AngleCheck, ...]
) -> CompleteSolution:
    """Build the raise ``check.delta`` exactly and check it."""
    start = np.array(scenario.task.start.values(), dtype=float)
    down = start[1]
    theta_t, theta_m = down + check.delta, down - check.delta
    try:
        raised = rest_transfer(model, start, theta_t)
        carries = solve_carries(
            model, raised, theta_m, down, scenario.task.goal.x, (check.carry, check.carry)
        )
        phases = build(model, raised, carries)
    except (TransferError, CarryError) as err:
        return CompleteSolution("no_angle", str(err), angles=checks, scenario=scenario)
    forces_from = ROOT_FIND if has_friction(model) else FORMULA
    solution = CompleteSolution(
        status="feasible",
        reason="",
        trajectory=phases.trajectory,
        target_angle=theta_t,
        mirror_angle=theta_m,
        transfers=phases.transfers,
        carry_durations=phases.carry_durations,
        forces_from=forces_from,
        angles=checks,
        scenario=scenario,
    )
    problems = problems_of(scenario, solution.figures)
    if problems:
        return replace(solution, status="infeasible", reason="; ".join(problems))
    return solution


def problems_of(scenario: Scenario, figures: AnalyticFigures) -> list[str]:
    """What a trajectory's exact figures violate, one line each.

    Rail, force, clearance, duration, and the goal's fixed components (within
    :data:`GOAL_TOL`).
    """
    problems = []
    if not figures.within_rail:
        problems.append(f"the cart leaves the rail by {-figures.rail_margin * 1000:.1f} mm")
    if not figures.within_force_limit:
        problems.append(
            f"peak force {figures.max_abs_force:.4g} N exceeds {scenario.limits.force:g} N"
        )
    needed = scenario.obstacles.clearance
    if figures.min_clearance is not None and figures.min_clearance < needed:
        least = figures.min_clearance * 1000
        near = f"cuts {-least:.1f} mm into" if least < 0 else f"comes within {least:.1f} mm of"
        problems.append(f"the rod {near} an obstacle (clearance {needed * 1000:g} mm)")
    bounds = scenario.task.duration
    if not bounds.min <= figures.duration <= bounds.max:
        problems.append(
            f"duration {figures.duration:.4g} s outside [{bounds.min:g}, {bounds.max:g}] s"
        )
    goal = scenario.task.goal.values()
    missed = [
        f"{name} = {value:.6g}"
        for name, value, wanted in zip(STATE_NAMES, figures.final_state, goal, strict=True)
        if wanted is not None and abs(value - wanted) > GOAL_TOL
    ]
    if missed:
        problems.append("ends at " + ", ".join(missed) + ", not at the goal")
    return problems
