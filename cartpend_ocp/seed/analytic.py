"""The seed report's analytic three-phase trajectory (seed ch. 2; ``docs/model.md``).

1. **raise**: from rest at ``theta0`` a constant force ``F1`` (seed Eq. 2.2, written in the
   contract's convention) swings the pendulum to rest at ``theta_t``; simulated until
   ``dtheta = 0``.
2. **carry**: ``theta = theta_t`` and ``dtheta = 0`` are held exactly by the cart acceleration
   ``xdd = g tan(theta_t)``, i.e. ``F2 = (M+m) g tan(theta_t) + B_c(dx)`` (closed form).
   Under the constant ``F2`` this rest point is a saddle of the theta-dynamics only when the
   rod is raised beyond horizontal (the seed's case, Fig. 2.4); with the bob below the rail it
   is a centre, and a small error in the switch makes a small oscillation, not a fall.
3. **lower**: the same constant force ``F1`` again, for the raise's duration ``T1``.

Why phase 3 uses the *same* force: without friction the equations of motion contain neither
``x`` nor ``dx``, and ``dtheta`` only squared. So if ``(x(t), theta(t))`` solves them under
``F(t)``, then ``(x(T1-t) + v t, theta(T1-t))`` solves them under ``F(T1-t)`` for any ``v``.
The raise reversed in time therefore starts at ``(theta_t, dtheta=0)`` with any cart velocity,
is driven by the same ``F1`` and ends at rest at ``theta0``. Its cart velocity is
``v - dx_raise(T1-t)``: it keeps increasing, by ``F1 T1 / (M+m)`` again. Momentum says the same:
``d/dt [(M+m) dx + m l cos(theta) dtheta] = F``, so at the end
``(M+m) dx = 2 F1 T1 + (M+m) g tan(theta_t) T2`` -- the cart does not stop.

Direction: in the contract's convention (bob at ``x + l sin(theta)``) a raise towards
``pi/2`` needs ``F1 < 0`` and carries the cart to the *left* (``g tan(theta_t) < 0``), the bob
trailing on the right. The seed's task goes to the right, so the target angle chosen from the
obstacles is ``pi + raise`` when the goal lies to the right (bob trailing on the left) and
``pi - raise`` when it lies to the left.

With friction, phase 1 still uses the frictionless ``F1`` and stops where ``dtheta`` returns to
zero (near, not at, ``theta_t``); phase 2 holds that angle exactly; phase 3 is then only
approximately the reverse of phase 1. The figures report what the trajectory actually does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from cartpend_ocp.physics.model import CartPendulum
from cartpend_ocp.physics.obstacles import Box, Obstacle
from cartpend_ocp.physics.simulation import integrate_grid, simulate, state_event
from cartpend_ocp.physics.trajectory import Phase, StateSampler, Trajectory
from cartpend_ocp.scenario.schema import Scenario

DT = 0.005
"""Node spacing of the analytic trajectory [s]: each node is one CVODES run from the last, so
this sets most of the trajectory's cost; between the nodes its ``sampler`` is exact."""
FIGURE_SPACING = 5e-4
"""Spacing [s] of the first samples between the nodes in :func:`figures_of`."""
DEFAULT_RAISE = math.pi / 4
"""Raise [rad] used when no obstacle asks for one."""
TARGET_MARGIN = 1e-3
"""Extra height [m] above ``clearance`` by which the chosen raise passes an obstacle's top."""
MAX_RAISE_TIME = 30.0
"""Longest raise [s] simulated before giving up."""


# --- phase 1: the constant raising force ----------------------------------------------------
def raise_force(model: CartPendulum, theta0: float, theta_t: float) -> float:
    """Constant force [N] taking the pendulum from rest at ``theta0`` to rest at ``theta_t``.

    ``F1 = -(M+m) g (cos theta_t - cos theta0) / (sin theta_t - sin theta0)`` makes the energy
    integral ``alpha thd^2 = -2 int_theta0^theta gamma`` vanish at ``theta_t`` (frictionless).

    Raises
    ------
    ValueError
        When no such force exists: ``sin theta_t == sin theta0``, or under ``F1`` the pendulum
        does not swing from ``theta0`` to ``theta_t`` (it moves away, turns back earlier, or
        only creeps towards an equilibrium).
    """
    M, m, g = model.cart_mass, model.pendulum_mass, model.gravity
    dsin = math.sin(theta_t) - math.sin(theta0)
    if abs(dsin) < 1e-12:
        raise ValueError(
            f"no constant force raises the pendulum from theta0 = {theta0:.6g} to "
            f"theta_t = {theta_t:.6g} rad: their sines are equal"
        )
    force = -(M + m) * g * (math.cos(theta_t) - math.cos(theta0)) / dsin
    _check_swing(model, theta0, theta_t, force)
    return force


def _energy_integral(model: CartPendulum, theta0: float, theta: Any, force: float) -> Any:
    """``alpha(theta) thd^2 = -2 int_theta0^theta gamma`` [J] from rest at ``theta0``."""
    M, m, l, g = model.cart_mass, model.pendulum_mass, model.rod_length, model.gravity
    work = force * m * l / (M + m) * (np.sin(theta) - math.sin(theta0))
    return -2.0 * (work + m * g * l * (np.cos(theta) - math.cos(theta0)))


def _check_swing(model: CartPendulum, theta0: float, theta_t: float, force: float) -> None:
    """Raise ``ValueError`` unless the swing from rest at ``theta0`` reaches ``theta_t``."""
    where = f"from theta0 = {theta0:.6g} to theta_t = {theta_t:.6g} rad under F = {force:.6g} N"
    scale = model.pendulum_mass * model.gravity * model.rod_length
    for end in (theta0, theta_t):
        if abs(model.reduced(end, force)[2]) < 1e-9 * scale:
            raise ValueError(f"no swing {where}: theta = {end:.6g} is an equilibrium there")
    theta = theta0 + (theta_t - theta0) * np.linspace(0.0, 1.0, 4001)[1:-1]
    blocked = np.flatnonzero(_energy_integral(model, theta0, theta, force) <= 0.0)
    if blocked.size and blocked[0] == 0:
        raise ValueError(f"no swing {where}: the pendulum starts moving away from theta_t")
    if blocked.size:
        raise ValueError(
            f"no swing {where}: the pendulum turns back at theta = "
            f"{theta[blocked[0]]:.6g} rad before reaching theta_t"
        )


# --- the target angle -----------------------------------------------------------------------
def choose_target_angle(scenario: Scenario) -> float:
    """The target angle [rad]: ``scenario.analytic.target_angle``, or chosen from the obstacles.

    Rule: the obstacles to pass are those between start and goal (:func:`obstacles_to_pass`).
    Each one below the rail asks the bob to pass ``clearance + TARGET_MARGIN`` above its top
    (``l cos(theta_t) >= top + gap``); the raise is the largest such ask, from hanging towards
    horizontal (and beyond, for tops above ``-gap``). The least raise that passes them also keeps
    an upward rod as far as it can be from obstacles above the rail; if it still comes too close
    to one, passing the obstacles below wins and the figures' clearance shows it. Without
    anything to pass the raise is ``DEFAULT_RAISE``. The angle is ``theta_down + raise`` for a
    goal to the right and ``theta_down - raise`` to the left, ``theta_down`` the hanging angle
    next to the start (see the module docstring for why).

    Raises
    ------
    ValueError
        When an obstacle to pass reaches across the rail (within the clearance), so that no
        raise passes it.
    """
    if scenario.analytic.target_angle is not None:
        return scenario.analytic.target_angle
    start, goal = scenario.task.start, scenario.task.goal
    direction = 1.0 if (goal.x if goal.x is not None else start.x) >= start.x else -1.0
    raise_ = _raise_for(scenario, direction)
    down = math.pi + 2 * math.pi * round((start.theta - math.pi) / (2 * math.pi))
    return down + direction * raise_


def _raise_for(scenario: Scenario, direction: float) -> float:
    """The raise [rad] away from hanging by the rule of :func:`choose_target_angle`."""
    length = scenario.model.rod_length
    gap = scenario.obstacles.clearance + TARGET_MARGIN
    needed = []
    for obstacle in obstacles_to_pass(scenario, direction):
        bottom, top = _vertical_extent(obstacle)
        if top + gap > 0.0 and bottom - gap < 0.0:
            raise ValueError(
                f"analytic: {obstacle.name} ({obstacle.describe()}) reaches the rail: "
                "no raise of the pendulum passes it"
            )
        if top < 0.0 and top + gap > -length:
            needed.append(math.acos(-(top + gap) / length))
    return max(needed, default=DEFAULT_RAISE)


def obstacles_to_pass(scenario: Scenario, direction: float) -> tuple[Obstacle, ...]:
    """Obstacles between the start and the goal.

    Those whose x-extent lies ahead of the start (in ``direction``, +1 right) and, when the goal
    is ahead, begins before the goal plus the rod length and clearance.
    """
    start, goal = scenario.task.start.x, scenario.task.goal.x
    reach = scenario.model.rod_length + scenario.obstacles.clearance
    found = []
    for obstacle in scenario.obstacles.shapes():
        near, far = sorted(direction * v for v in _horizontal_extent(obstacle))
        ahead = far > direction * start
        before_goal = (
            goal is None
            or direction * goal < direction * start
            or (near < direction * goal + reach)
        )
        if ahead and before_goal:
            found.append(obstacle)
    return tuple(found)


def _horizontal_extent(obstacle: Obstacle) -> tuple[float, float]:
    if isinstance(obstacle, Box):
        return obstacle.x
    cx, r = obstacle.center[0], obstacle.radius
    return cx - r, cx + r


def _vertical_extent(obstacle: Obstacle) -> tuple[float, float]:
    if isinstance(obstacle, Box):
        return obstacle.y
    cy, r = obstacle.center[1], obstacle.radius
    return cy - r, cy + r


# --- phase 2: the carry ---------------------------------------------------------------------
def carry_duration(scenario: Scenario, raised: Trajectory) -> float:
    """Length [s] of the carry that follows the raise ``raised`` (ending at rest in theta).

    The carry ends once the whole rod, held at the switch angle, lies ``clearance`` beyond the
    far side of every obstacle to pass (:func:`obstacles_to_pass`) that reaches below the rail;
    from there the lowering swing only moves it further on. With no such obstacle, the carry
    is long enough for the lowering to land at the goal (exactly so without friction), or zero
    when it lands beyond the goal anyway. Zero too when the raise already went past.
    """
    model = scenario.model.to_model()
    x1, theta_t, u1, _ = raised.final
    accel = model.gravity * math.tan(theta_t)
    direction = math.copysign(1.0, u1 if u1 != 0 else accel)
    target = _carry_target(scenario, theta_t, direction)
    if target is not None:
        return _first_time_at(x1, u1, accel, target) if direction * (target - x1) > 0 else 0.0
    goal = scenario.task.goal.x
    raise_time, shift = raised.duration, x1 - raised.initial[0]
    landing = x1 + 2 * u1 * raise_time - shift
    if goal is None or direction * (goal - landing) <= 0:
        return 0.0
    return _first_time_at(landing, u1 + accel * raise_time, accel, goal)


def _carry_target(scenario: Scenario, theta_t: float, direction: float) -> float | None:
    """Cart position [m] where the rod at ``theta_t`` has passed the last obstacle below.

    The obstacles are those reaching below the rail; None when there is none (``direction`` +1:
    moving right).
    """
    length, gap = scenario.model.rod_length, scenario.obstacles.clearance
    far_sides = [
        max(direction * v for v in _horizontal_extent(o))
        for o in obstacles_to_pass(scenario, direction)
        if _vertical_extent(o)[0] < 0.0
    ]
    if not far_sides:
        return None
    trailing = min(0.0, direction * length * math.sin(theta_t))
    return direction * (max(far_sides) + gap - trailing)


def _first_time_at(x0: float, v0: float, accel: float, target: float) -> float:
    """First ``t >= 0`` [s] with ``x0 + v0 t + accel t^2 / 2 = target``; 0 if never."""
    c = x0 - target
    if abs(accel) < 1e-15:
        return max(-c / v0, 0.0) if v0 != 0 else 0.0
    disc = v0**2 - 2 * accel * c
    if disc < 0:
        return 0.0
    roots = sorted(((-v0 - math.sqrt(disc)) / accel, (-v0 + math.sqrt(disc)) / accel))
    return next((r for r in roots if r >= 0.0), 0.0)


def carry_states(model: CartPendulum, switch: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Exact carry states (K, 4) at times ``tau`` (K,) [s] after the switch state (4,)."""
    x1, theta_t, u1, _ = switch
    accel = model.gravity * math.tan(theta_t)
    tau = np.asarray(tau, dtype=float)
    x = x1 + u1 * tau + 0.5 * accel * tau**2
    return np.column_stack([x, np.full_like(tau, theta_t), u1 + accel * tau, np.zeros_like(tau)])


def carry_force(model: CartPendulum, theta_t: float, dx: np.ndarray) -> np.ndarray:
    """Carry force ``(M+m) g tan(theta_t) + B_c(dx)`` [N] at cart velocities ``dx`` [m/s]."""
    M, m, g = model.cart_mass, model.pendulum_mass, model.gravity
    return (M + m) * g * math.tan(theta_t) + model.friction.cart(np.asarray(dx, dtype=float))


# --- the whole trajectory -------------------------------------------------------------------
@dataclass(frozen=True)
class AnalyticFigures:
    """What a trajectory does against the scenario's limits.

    Attributes
    ----------
    duration : final time [s].
    max_abs_force : peak ``|F|`` [N].
    x_min, x_max : rail excursion of the cart centre [m].
    rail_margin : least distance inside the rail [m]; negative: off the rail by that much.
    within_rail : ``rail_margin >= 0``.
    within_force_limit : ``max_abs_force <= limits.force``.
    min_clearance : least signed rod-obstacle distance over the nodes [m]; None without
        obstacles.
    final_state : ``(x, theta, dx, dtheta)`` at the end [m, rad, m/s, rad/s].
    """

    duration: float
    max_abs_force: float
    x_min: float
    x_max: float
    rail_margin: float
    within_rail: bool
    within_force_limit: bool
    min_clearance: float | None
    final_state: tuple[float, float, float, float]

    def as_dict(self) -> dict[str, Any]:
        """Plain JSON-able mapping of the figures."""
        return {name: getattr(self, name) for name in self.__dataclass_fields__}


def figures_of(scenario: Scenario, trajectory: Trajectory) -> AnalyticFigures:
    """The :class:`AnalyticFigures` of any trajectory under ``scenario``'s limits.

    The cart's excursion, the rail margin and the clearance are least values over time, between the
    nodes too (:meth:`Trajectory.least_over`, first every :data:`FIGURE_SPACING`).
    """
    t0, t1 = trajectory.t[0], trajectory.t[-1]
    times = np.union1d(trajectory.t, np.arange(t0, t1, FIGURE_SPACING))
    margin = trajectory.least_rail_margin(scenario.limits.rail, times)
    peak = float(np.max(np.abs(trajectory.force)))
    shapes = scenario.obstacles.shapes()
    clearance = trajectory.least_clearance(shapes, scenario.model.rod_length, times)
    return AnalyticFigures(
        duration=trajectory.duration,
        max_abs_force=peak,
        x_min=trajectory.least_over(lambda s: s[:, 0], times),
        x_max=-trajectory.least_over(lambda s: -s[:, 0], times),
        rail_margin=margin,
        within_rail=margin >= 0.0,
        within_force_limit=peak <= scenario.limits.force,
        min_clearance=clearance if shapes else None,
        final_state=tuple(float(v) for v in trajectory.final),
    )


@dataclass(frozen=True)
class AnalyticSolution:
    """The seed's three-phase trajectory for a scenario.

    Attributes
    ----------
    trajectory : label ``"analytic"``, phases ``raise``, ``carry``, ``lower``, nodes every
        ``DT`` [s] plus the phase boundaries, and an exact dense ``sampler``.
    target_angle : ``theta_t`` [rad] aimed at by the raise.
    raise_force : ``F1`` [N], held during the raise and the lowering.
    carry_force : ``(M+m) g tan(theta_t)`` [N]; with cart friction the carry applies
        ``B_c(dx)`` on top (see ``trajectory.force``).
    scenario : the scenario it was computed for (for :attr:`figures`).
    """

    trajectory: Trajectory
    target_angle: float
    raise_force: float
    carry_force: float
    scenario: Scenario = field(repr=False, compare=False)

    @cached_property
    def figures(self) -> AnalyticFigures:
        """Duration, peak force, rail excursion and margin.

        Clearance (:func:`figures_of`; worked out when first asked for: a run's summary takes its
        own from the verification).
        """
        return figures_of(self.scenario, self.trajectory)

    def phase(self, name: str) -> Phase:
        """The phase called ``name`` (``raise``, ``carry`` or ``lower``)."""
        return next(p for p in self.trajectory.phases if p.name == name)


KEPT = 8
"""Analytic solutions :func:`analytic_trajectory` keeps (the oldest are dropped)."""
_KEPT: dict[tuple, AnalyticSolution] = {}


def analytic_trajectory(scenario: Scenario) -> AnalyticSolution:
    """The three-phase trajectory from ``task.start``; it ends wherever it lands.

    It generally neither stops at the goal nor stays on the rail: the figures say so. The
    last :data:`KEPT` solutions are kept, by the parts of the scenario they depend on (a run
    asks twice: for an analytic warm start and for its run directory); their arrays are
    read-only, since every caller shares them.

    Raises
    ------
    ValueError
        When no constant force performs the raise (see :func:`raise_force`).
    """
    key = (scenario.model, scenario.limits, scenario.task, scenario.obstacles, scenario.analytic)
    if key not in _KEPT:
        _KEPT[key] = _read_only(_three_phases(scenario))
        while len(_KEPT) > KEPT:
            del _KEPT[next(iter(_KEPT))]
    return _KEPT[key]


def _read_only(solution: AnalyticSolution) -> AnalyticSolution:
    """The solution with its trajectory's arrays made read-only (shared by every caller)."""
    for array in (solution.trajectory.t, solution.trajectory.states, solution.trajectory.force):
        array.setflags(write=False)
    return solution


def _three_phases(scenario: Scenario) -> AnalyticSolution:
    """:func:`analytic_trajectory`, computed."""
    model = scenario.model.to_model()
    start = np.array(scenario.task.start.values(), dtype=float)
    theta_t = choose_target_angle(scenario)
    force = raise_force(model, start[1], theta_t)
    raised = _raise(model, start, force, theta_t)
    carried = _carry(model, raised, carry_duration(scenario, raised))
    lowered = simulate(
        model, carried.final, force, carried.t[-1] + raised.duration, t0=carried.t[-1], dt_out=DT
    ).trajectory
    trajectory = _join(model, raised, carried, lowered)
    M, m, g = model.cart_mass, model.pendulum_mass, model.gravity
    return AnalyticSolution(
        trajectory=trajectory,
        target_angle=theta_t,
        raise_force=force,
        carry_force=(M + m) * g * math.tan(theta_t),
        scenario=scenario,
    )


def _raise(model: CartPendulum, start: np.ndarray, force: float, theta_t: float) -> Trajectory:
    """Phase 1 simulated from ``start`` under ``force`` until ``dtheta`` returns to zero."""
    turn = state_event("dtheta", direction=-1 if theta_t > start[1] else 1)
    result = simulate(model, start, force, MAX_RAISE_TIME, dt_out=DT, events=[turn])
    if result.terminated is None:
        raise ValueError(f"analytic: the raise does not come to rest within {MAX_RAISE_TIME} s")
    return result.trajectory


def _carry(model: CartPendulum, raised: Trajectory, duration: float) -> Trajectory:
    """Phase 2 in closed form on a ``DT`` grid (a single node when ``duration`` is 0)."""
    t0 = raised.t[-1]
    count = max(1, int(math.ceil(duration / DT)))
    tau = np.linspace(0.0, duration, count + 1) if duration > 0 else np.array([0.0, 0.0])
    states = carry_states(model, raised.final, tau)
    forces = carry_force(model, raised.final[1], states[:, 2])
    if duration <= 0:
        return _Nodes(np.array([t0]), states[:1], forces[:1])
    return Trajectory(t=t0 + tau, states=states, force=forces, label="carry")


@dataclass(frozen=True)
class _Nodes:
    """Node arrays of a phase that may have zero length (a Trajectory needs two nodes)."""

    t: np.ndarray
    states: np.ndarray
    force: np.ndarray

    @property
    def final(self) -> np.ndarray:
        return self.states[-1]


def _join(
    model: CartPendulum, raised: Trajectory, carried: Trajectory | _Nodes, lowered: Trajectory
) -> Trajectory:
    """Concatenate the phases; a boundary node carries the force of the phase it starts."""
    t = np.concatenate([raised.t, carried.t[1:], lowered.t[1:]])
    states = np.vstack([raised.states, carried.states[1:], lowered.states[1:]])
    force = np.concatenate([raised.force[:-1], carried.force[:-1], lowered.force])
    if carried.t.size == 1:
        force = np.concatenate([raised.force[:-1], lowered.force])
    t0, t1, t2, t3 = (float(v) for v in (t[0], raised.t[-1], carried.t[-1], t[-1]))
    phases = (Phase("raise", t0, t1), Phase("carry", t1, t2), Phase("lower", t2, t3))
    sampler = _dense_sampler(model, t, states, force, (t1, t2))
    return Trajectory(t, states, force, phases=phases, label="analytic", sampler=sampler)


def _dense_sampler(
    model: CartPendulum,
    t: np.ndarray,
    states: np.ndarray,
    force: np.ndarray,
    carry_span: tuple[float, float],
) -> StateSampler:
    """Exact states between the nodes.

    Closed form in the carry; in the raise and in the lowering, each under its constant force, one
    CVODES run per phase through all the times asked for (:func:`_swing_states`), rather than a
    re-integration from a node per time.
    """
    switch = states[np.searchsorted(t, carry_span[0])]
    swings = ((t[0], carry_span[0]), (carry_span[1], t[-1]))

    def sample(times: np.ndarray) -> np.ndarray:
        times = np.atleast_1d(np.asarray(times, dtype=float))
        idx = np.clip(np.searchsorted(t, times, side="right") - 1, 0, t.size - 1)
        out = states[idx].copy()
        carry = (times > carry_span[0]) & (times < carry_span[1])
        out[carry] = carry_states(model, switch, times[carry] - carry_span[0])
        between = ~carry & (times > t[idx])
        for start, end in swings:
            inside = between & (times > start) & (times <= end)
            if np.any(inside):
                k = slice(np.searchsorted(t, start), np.searchsorted(t, end) + 1)
                out[inside] = _swing_states(model, t[k], states[k], force[k][0], times[inside])
        return out

    return sample


def _swing_states(
    model: CartPendulum, t: np.ndarray, states: np.ndarray, force: float, times: np.ndarray
) -> np.ndarray:
    """States (K, 4) at ``times`` (K,) [s] within one phase's nodes ``t`` (M,).

    ``states`` (M, 4), under its constant ``force`` [N].

    One CVODES run from the first node passes through the other nodes and the times. The
    nodes were simulated step by step (restarted at each node), so the run drifts from them
    (by ~1e-9 over a swing); each time gets the drift interpolated linearly between its two
    nodes added back, so the samples meet every node exactly and differ from a re-integration
    from the node before by ~1e-12.
    """
    grid, back = np.unique(np.concatenate([t[1:], times]), return_inverse=True)
    run = integrate_grid(model, states[0], force, np.concatenate([t[:1], grid]))[back]
    drift = states - np.vstack([states[0], run[: t.size - 1]])
    k = np.clip(np.searchsorted(t, times, side="right") - 1, 0, t.size - 2)
    u = ((times - t[k]) / (t[k + 1] - t[k]))[:, None]
    return run[t.size - 1 :] + (1.0 - u) * drift[k] + u * drift[k + 1]
