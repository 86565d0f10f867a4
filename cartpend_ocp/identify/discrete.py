"""The estimator's model in discrete time: the parameters as one vector, a sample by RK4.

The physical parameters that can be estimated are addressed by their dotted scenario key
(``cart_mass``, ``friction.cart_coulomb``, ...), in the order of :data:`PARAMETERS`. One sample
interval, the force held, is integrated by fixed-step RK4 built in CasADi SX from the
planner's own model (:class:`~cartpend_ocp.physics.model.CartPendulum`, every parameter a
symbol), so the estimator and the planner share their equations of motion and friction
smoothing.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from cartpend_ocp.physics.model import PARAMETER_KEYS, CartPendulum, Friction

PARAMETERS = PARAMETER_KEYS
"""Every parameter the estimator can take as unknown, by its dotted scenario key."""
UNITS: dict[str, str] = dict(
    zip(PARAMETERS, ("kg", "kg", "m", "m/s^2", "N s/m", "N", "N m s", "N m"), strict=True)
)
SEED_ESTIMATED: tuple[str, ...] = (
    "cart_mass",
    "friction.cart_viscous",
    "friction.cart_coulomb",
    "friction.pendulum_viscous",
    "friction.pendulum_coulomb",
)
"""The parameters the seed marks as estimated (Table 1.1 '*'): the default set."""


def estimate_problem(names: tuple[str, ...]) -> str | None:
    """Why ``names`` cannot be a set of parameters to estimate (one line), or None."""
    unknown = [name for name in names if name not in PARAMETERS]
    if unknown:
        return f"estimate: unknown parameter {unknown[0]!r} (one of {', '.join(PARAMETERS)})"
    if len(set(names)) != len(names) or not names:
        return "estimate: name each parameter once, at least one"
    return None


MEASURED = (0, 1)
"""Indices of the measured states: the cart position x and the angle theta."""


def parameter_vector(model: CartPendulum) -> np.ndarray:
    """The numbers (8,) of :data:`PARAMETERS` in ``model`` [SI units]."""
    friction = model.friction
    return np.array(
        [
            model.cart_mass,
            model.pendulum_mass,
            model.rod_length,
            model.gravity,
            friction.cart_viscous,
            friction.cart_coulomb,
            friction.pendulum_viscous,
            friction.pendulum_coulomb,
        ],
        dtype=float,
    )


def model_of(
    vector: np.ndarray | ca.SX, smoothing: float | ca.SX, pulley_radius: float = 0.028
) -> CartPendulum:
    """The model of the :data:`PARAMETERS` ``vector`` (8,) and the Coulomb ``smoothing``.

    ``vector`` holds numbers or CasADi symbols [SI units]; ``smoothing`` [m/s or rad/s].
    """
    v = [vector[i] for i in range(len(PARAMETERS))]
    friction = Friction(
        cart_viscous=v[4],
        cart_coulomb=v[5],
        pendulum_viscous=v[6],
        pendulum_coulomb=v[7],
        smoothing=smoothing,
    )
    return CartPendulum(
        cart_mass=v[0],
        pendulum_mass=v[1],
        rod_length=v[2],
        gravity=v[3],
        pulley_radius=pulley_radius,
        friction=friction,
    )


@lru_cache(maxsize=16)
def sample_step(substeps: int) -> ca.Function:
    """``step(s[4], F, h, params[8], eps) -> s_next[4]``: RK4 over one sample interval.

    ``substeps`` RK4 steps over ``h`` [s] under the force ``F`` [N] held, all parameters
    symbolic.
    """
    if substeps < 1:
        raise ValueError(f"substeps: must be >= 1, got {substeps}")
    s, force, h = ca.SX.sym("s", 4), ca.SX.sym("F"), ca.SX.sym("h")
    params, eps = ca.SX.sym("params", len(PARAMETERS)), ca.SX.sym("eps")
    rhs = ca.Function("rhs", [s, force, params, eps], [model_of(params, eps).rhs(s, force)])

    def f(state: ca.SX) -> ca.SX:
        return rhs(state, force, params, eps)

    dt = h / substeps
    state = s
    for _ in range(substeps):
        k1 = f(state)
        k2 = f(state + 0.5 * dt * k1)
        k3 = f(state + 0.5 * dt * k2)
        k4 = f(state + dt * k3)
        state = state + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function(
        "sample_step",
        [s, force, h, params, eps],
        [state],
        ["s", "F", "h", "params", "eps"],
        ["s_next"],
        {"cse": True},
    )


def simulate_samples(
    params: np.ndarray,
    smoothing: float,
    s0: np.ndarray,
    force: np.ndarray,
    h: np.ndarray,
    substeps: int,
) -> np.ndarray:
    """Free simulation of the discrete model: states (K, 4), the first row ``s0`` (4,).

    The force ``force`` (K-1,) [N] is held on the intervals ``h`` (K-1,) [s].
    """
    steps = sample_step(substeps).mapaccum(len(force))
    ends = steps(s0, np.reshape(force, (1, -1)), np.reshape(h, (1, -1)), params, smoothing)
    return np.vstack([np.asarray(s0, dtype=float), np.asarray(ends).T])


@lru_cache(maxsize=16)
def step_jacobian(substeps: int) -> ca.Function:
    """``jac(s[4], F, h, params[8], eps) -> (A[4x4], B[4x8])``: the sample step's Jacobians.

    ``A`` with respect to the state, ``B`` to every parameter.
    """
    step = sample_step(substeps)
    inputs = [ca.SX.sym(step.name_in(i), step.sparsity_in(i)) for i in range(step.n_in())]
    s_next = step(*inputs)
    jacobians = [ca.jacobian(s_next, inputs[0]), ca.jacobian(s_next, inputs[3])]
    return ca.Function(
        "step_jacobian", inputs, jacobians, step.name_in(), ["A", "B"], {"cse": True}
    )


def trajectory_jacobians(
    params: np.ndarray,
    smoothing: float,
    states: np.ndarray,
    force: np.ndarray,
    h: np.ndarray,
    substeps: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Step Jacobians along a trajectory: ``A`` (K-1, 4, 4) and ``B`` (K-1, 4, 8).

    At the states (K, 4) under ``force`` (K-1,) [N] held on the intervals ``h`` (K-1,) [s].
    """
    n = len(force)
    jac = step_jacobian(substeps).map(n)
    A, B = jac(states[:-1].T, np.reshape(force, (1, -1)), np.reshape(h, (1, -1)), params, smoothing)
    A = np.asarray(A).reshape(4, 4, n, order="F").transpose(2, 0, 1)
    B = np.asarray(B).reshape(4, len(PARAMETERS), n, order="F").transpose(2, 0, 1)
    return A, B
