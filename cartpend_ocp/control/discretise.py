"""Exact zero-order-hold linearisation of the cart-pendulum along a reference.

Over one controller period ``h`` the force is held: ``s_{i+1} = Phi(s_i, F_i, h)``. The
discrete model of the deviations is ``A_i = dPhi/ds``, ``B_i = dPhi/dF`` at ``(s_i, F_i)`` -
the sensitivities of the flow itself, not of an Euler step. ``Phi`` is a classical Runge-Kutta
integration with ``substeps`` steps built in CasADi SX, differentiated by algorithmic
differentiation and mapped over every period in one call; :func:`cvodes_step` gives the same
figures from CVODES' sensitivities, to check it (and the substeps) against.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from cartpend_ocp.physics.model import CartPendulum
from cartpend_ocp.physics.simulation import cvodes_options, unit_time_ode

SUBSTEPS = 16
"""Runge-Kutta steps per controller period (0.3 ms at 200 Hz): A and B then agree with
CVODES' to about 1e-7 along a plan, a few 1e-6 where a smoothed Coulomb friction reverses."""


@lru_cache(maxsize=16)
def rk4_step(model: CartPendulum, substeps: int = SUBSTEPS) -> ca.Function:
    """``step(s[4], F, h) -> (s_next[4], A[4x4], B[4x1])``: the held-force flow and its Jacobians.

    The flow over ``h`` [s] under a held force ``F`` [N] by RK4 in ``substeps`` equal steps,
    differentiated by CasADi.
    """
    s, force, h = ca.SX.sym("s", 4), ca.SX.sym("F"), ca.SX.sym("h")
    f = ca.Function("f", [s, force], [model.rhs(s, force)])
    dt = h / substeps
    state = s
    for _ in range(substeps):
        k1 = f(state, force)
        k2 = f(state + dt / 2 * k1, force)
        k3 = f(state + dt / 2 * k2, force)
        k4 = f(state + dt * k3, force)
        state = state + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    outputs = [state, ca.jacobian(state, s), ca.jacobian(state, force)]
    return ca.Function("zoh_step", [s, force, h], outputs, ["s", "F", "h"], ["next", "A", "B"])


def discretise(
    model: CartPendulum,
    states: np.ndarray,
    forces: np.ndarray,
    period: float,
    substeps: int = SUBSTEPS,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The held-force flow and its Jacobians at many points, in one mapped call.

    Parameters
    ----------
    model : the model the controller is designed for (numeric parameters).
    states : (N, 4) reference states at the period starts.
    forces : (N,) forces held over each period [N].
    period : the controller period [s].

    Returns
    -------
    next_states (N, 4), A (N, 4, 4), B (N, 4, 1).
    """
    states = np.atleast_2d(np.asarray(states, dtype=float))
    count = states.shape[0]
    mapped = rk4_step(model, substeps).map(count)
    nxt, A, B = mapped(states.T, np.asarray(forces, dtype=float).reshape(1, -1), period)
    A = np.asarray(A).reshape(4, count, 4).transpose(1, 0, 2)
    B = np.asarray(B).reshape(4, count, 1).transpose(1, 0, 2)
    return np.asarray(nxt).T, A, B


@lru_cache(maxsize=16)
def _cvodes_jacobian(model: CartPendulum) -> ca.Function:
    integrator = ca.integrator("zoh", "cvodes", unit_time_ode(model), 0.0, 1.0, cvodes_options())
    s, force, h = ca.MX.sym("s", 4), ca.MX.sym("F"), ca.MX.sym("h")
    end = integrator(x0=s, p=ca.vertcat(force, h))["xf"]
    outputs = [end, ca.jacobian(end, s), ca.jacobian(end, force)]
    return ca.Function("zoh_cvodes", [s, force, h], outputs)


def cvodes_step(
    model: CartPendulum, state: np.ndarray, force: float, period: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One row of :func:`discretise` by CVODES and its forward sensitivities.

    At the tolerances of :func:`~cartpend_ocp.physics.simulation.cvodes_options`: about 1 ms
    a call, to check the Runge-Kutta figures against.
    """
    end, A, B = _cvodes_jacobian(model)(np.asarray(state, dtype=float), force, period)
    return np.asarray(end).ravel(), np.asarray(A), np.asarray(B)
