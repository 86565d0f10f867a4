"""A time-varying LQR along a verified trajectory, sampled at the controller's rate.

The controller runs at a uniform period ``h = 1 / rate``. Row ``i`` of its table, at
``t_i = i h``, holds

- the reference ``s_i``: the plan's state on its collocation polynomial (its ``sampler``), and
  after the final time ``T`` the goal;
- the feedforward ``F_i``: the plan's force averaged over ``[t_i, t_i + h)`` (the same impulse;
  where the plan's mesh nodes fall on the controller grid, as on a uniform mesh whose interval
  is a multiple of ``h``, it is the plan's force itself), and after ``T`` the goal's force 0;
- the gain ``K_i`` of ``F = F_i - K_i (s - s_i)``, from the backward Riccati recursion on the
  exact zero-order-hold discretisation (:mod:`.discretise`) of the deviations about
  ``(s_i, F_i)``, with stage cost ``h (ds' Q ds + R dF^2)``, started at the end of the table from
  the solution of the discrete algebraic Riccati equation at the goal.

The table runs ``hold`` seconds past ``T`` on the goal's linearisation, where the recursion
stays at the DARE's fixed point: those rows carry the goal's stationary LQR gain, and the last
row's reference and gain hold after the table (:mod:`cartpend_ocp.control.gains`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from cartpend_ocp.control.discretise import SUBSTEPS, discretise
from cartpend_ocp.control.gains import GainTable
from cartpend_ocp.control.riccati import backward_recursion, solve_dare
from cartpend_ocp.physics.model import CartPendulum
from cartpend_ocp.physics.trajectory import Trajectory

EQUILIBRIUM_TOLERANCE = 1e-6
"""Largest ``|ds/dt|`` (SI units) at the plan's final state, at rest with zero force, for it
to count as an equilibrium the goal's LQR can hold."""


class TrackingError(ValueError):
    """A plan or setting the controller cannot be designed for; the message says why."""


@dataclass(frozen=True)
class TrackingSettings:
    """How the controller is designed (the ``tracking:`` scenario section).

    Attributes
    ----------
    rate : controller rate [Hz]; the gains table's period is ``1 / rate``.
    state_weights : diagonal of Q [1/m^2, 1/rad^2, s^2/m^2, s^2/rad^2] per second.
    force_weight : R [1/N^2] per second.
    hold : time [s] the table runs past the plan's final time, on the goal's LQR.
    substeps : Runge-Kutta steps per period of the discretisation (:mod:`.discretise`).
    rates : what the table's ``dx, dtheta`` columns hold: ``state``, the reference's rates;
        ``difference``, the backward difference of its positions over one period - what a
        rig that differences its encoder readings reads when on the plan.
    delay : samples between the rig's reading and its use: row ``i``'s reference is the
        plan's at ``t_i - delay / rate`` (its start before 0), what the rig then reads.
    """

    rate: float = 200.0
    state_weights: tuple[float, float, float, float] = (200.0, 50.0, 5.0, 1.0)
    force_weight: float = 0.05
    hold: float = 1.0
    substeps: int = SUBSTEPS
    rates: Literal["state", "difference"] = "state"
    delay: int = 0

    @property
    def period(self) -> float:
        """The controller period ``1 / rate`` [s]."""
        return 1.0 / self.rate


def design(
    plan: Trajectory,
    model: CartPendulum,
    force_limit: float,
    settings: TrackingSettings = TrackingSettings(),
) -> GainTable:
    """The TVLQR table along ``plan`` for ``model`` (the model the plan was made with).

    Parameters
    ----------
    plan : a verified trajectory starting at ``t = 0``, with its collocation polynomial as
        ``sampler`` (without one, its interpolant is used).
    model : the plan's model, numeric.
    force_limit : the clip of the law [N].
    settings : rate, weights, hold.

    Raises
    ------
    TrackingError
        When the plan does not start at 0 or does not end at rest in an equilibrium, or the
        hold is shorter than the delay.
    """
    goal = _goal(plan, model)
    h = settings.period
    if settings.hold < settings.delay * h - 1e-12:
        raise TrackingError(
            f"tracking.hold: {settings.hold:g} s is shorter than the delay ({settings.delay} "
            f"samples, {settings.delay * h:g} s): the last row would not be the goal"
        )
    count = math.ceil((plan.duration + settings.hold) / h - 1e-9) + 1
    t = np.arange(count) * h
    reference = reference_states(plan, goal, t)
    feedforward = period_means(plan, t, h)
    _, A, B = discretise(model, reference, feedforward, h, settings.substeps)
    Q = np.diag(settings.state_weights) * h
    R = np.array([[settings.force_weight * h]])
    _, A_goal, B_goal = discretise(model, goal[None, :], np.zeros(1), h, settings.substeps)
    terminal = solve_dare(A_goal[0], B_goal[0], Q, R).P
    K, _ = backward_recursion(A, B, Q, R, terminal)
    seen = measured_reference(plan, goal, t, settings)
    return GainTable(t, seen, feedforward, K[:, 0, :], h, force_limit, plan.duration)


def measured_reference(
    plan: Trajectory, goal: np.ndarray, t: np.ndarray, settings: TrackingSettings
) -> np.ndarray:
    """What the rig reads at ``t`` (K,) when the cart is exactly on the plan.

    The reference ``delay`` samples earlier, its rates the state's or a backward difference
    (see :class:`TrackingSettings`); before ``t = 0`` the rig rests at the start.
    """
    h = settings.period
    seen_at = t - settings.delay * h
    states = reference_states(plan, goal, np.maximum(seen_at, 0.0))
    if settings.rates == "difference":
        before = reference_states(plan, goal, np.maximum(seen_at - h, 0.0))
        states[:, 2:] = (states[:, :2] - before[:, :2]) / h
    return states


def reference_states(plan: Trajectory, goal: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The plan's states at times ``t`` (K,) on its sampler, the goal after its end."""
    states = plan.state_at(np.minimum(t, plan.t[-1]))
    states[t > plan.t[-1]] = goal
    return states


def period_means(plan: Trajectory, t: np.ndarray, period: float) -> np.ndarray:
    """The plan's held force averaged over ``[t_i, t_i + period)`` (K,) [N], zero after its end.

    Exactly, from the integral of the piecewise-constant force.
    """
    nodes = plan.t
    impulse = np.concatenate([[0.0], np.cumsum(plan.force[:-1] * np.diff(nodes))])

    def integral(times: np.ndarray) -> np.ndarray:
        clipped = np.clip(times, nodes[0], nodes[-1])
        k = np.clip(np.searchsorted(nodes, clipped, side="right") - 1, 0, nodes.size - 2)
        return impulse[k] + plan.force[k] * (clipped - nodes[k])

    return (integral(t + period) - integral(t)) / period


def _goal(plan: Trajectory, model: CartPendulum) -> np.ndarray:
    """The plan's final state with zero rates, refused unless it is an equilibrium at F = 0."""
    if abs(plan.t[0]) > 1e-12:
        raise TrackingError(f"tracking: the plan must start at t = 0, not {plan.t[0]:g} s")
    goal = plan.final.copy()
    goal[2:] = 0.0
    drift = float(np.max(np.abs(model.derivative(goal, 0.0))))
    speeds = float(np.max(np.abs(plan.final[2:])))
    if drift > EQUILIBRIUM_TOLERANCE or speeds > 1e-4:
        raise TrackingError(
            "tracking: the plan does not end at rest in an equilibrium (theta 0 or pi, "
            f"rates 0; |rates| {speeds:.3g}, |ds/dt| {drift:.3g}): the goal cannot be held"
        )
    return goal
