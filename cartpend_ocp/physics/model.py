"""The cart-pendulum model: parameters, Lagrangian equations of motion, geometry, energy.

Convention (``docs/model.md``): ``q = (x, theta)`` with ``theta`` measured from upright
(``theta = pi`` hangs down), the pivot on the rail at ``(x, 0)`` and the bob at
``(x + l sin(theta), l cos(theta))``. State ``s = (x, theta, dx, dtheta)``, input the force
``F`` on the cart [N].

The equations of motion are not typed in: they are derived symbolically with CasADi from

    T = 1/2 (M+m) dx^2 + m l dx dtheta cos(theta) + 1/2 m l^2 dtheta^2
    V = m g l cos(theta)

and the Euler-Lagrange equations ``d/dt dL/dqd - dL/dq = Q`` with the generalised forces
``Q = (F - B_c(dx), -B_p(dtheta))``. Every parameter may be a float or a CasADi symbol, so the
same derivation serves simulation (numbers) and a parametric NLP (symbols).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any

import casadi as ca
import numpy as np

STATE_NAMES: tuple[str, ...] = ("x", "theta", "dx", "dtheta")
"""State order everywhere: cart position, pendulum angle, and their rates."""
STATE_UNITS: tuple[str, ...] = ("m", "rad", "m/s", "rad/s")
PARAMETER_KEYS: tuple[str, ...] = (
    "cart_mass",
    "pendulum_mass",
    "rod_length",
    "gravity",
    "friction.cart_viscous",
    "friction.cart_coulomb",
    "friction.pendulum_viscous",
    "friction.pendulum_coulomb",
)
"""Every number of the model, by its dotted key below a scenario's ``model``."""
STATE_LABELS: tuple[str, ...] = (
    "cart position x [m]",
    "pendulum angle θ [rad]",
    "cart velocity ẋ [m/s]",
    "angular velocity θ̇ [rad/s]",
)
FORCE_NAME = "F"
FORCE_LABEL = "force F [N]"

Scalar = Any
"""A float or a CasADi ``SX``/``MX`` scalar."""


@dataclass(frozen=True)
class Friction:
    """Viscous and smoothed Coulomb friction (seed Eq. 1.17-1.18, sign fixed).

    Attributes
    ----------
    cart_viscous : b_cv [N s/m]
    cart_coulomb : b_cc [N]
    pendulum_viscous : b_pv [N m s]
    pendulum_coulomb : b_pc [N m]
    smoothing : eps [m/s or rad/s]; Coulomb terms are ``b tanh(v / eps)``.
    """

    cart_viscous: Scalar = 0.0
    cart_coulomb: Scalar = 0.0
    pendulum_viscous: Scalar = 0.0
    pendulum_coulomb: Scalar = 0.0
    smoothing: Scalar = 0.01

    def cart(self, dx: Scalar) -> Scalar:
        """Cart friction force ``B_c(dx)`` [N], opposing the velocity."""
        return self.cart_viscous * dx + self.cart_coulomb * _tanh(dx / self.smoothing)

    def pendulum(self, dtheta: Scalar) -> Scalar:
        """Pendulum friction torque ``B_p(dtheta)`` [N m], opposing the rate."""
        return self.pendulum_viscous * dtheta + self.pendulum_coulomb * _tanh(
            dtheta / self.smoothing
        )


@dataclass(frozen=True)
class CartPendulum:
    """Physical parameters of the rig.

    Attributes
    ----------
    cart_mass : M [kg], cart with belt and wires.
    pendulum_mass : m [kg], a point mass at the rod's end.
    rod_length : l [m], pivot to the bob's centre; the rod itself is massless.
    gravity : g [m/s^2].
    pulley_radius : r [m]; the motor torque is ``F r`` [N m].
    friction : the friction model.
    """

    cart_mass: Scalar
    pendulum_mass: Scalar
    rod_length: Scalar
    gravity: Scalar = 9.81
    pulley_radius: Scalar = 0.028
    friction: Friction = field(default_factory=Friction)

    def with_(self, **changes: Any) -> CartPendulum:
        """A copy with some parameters changed."""
        return replace(self, **changes)

    # --- energies and geometry -------------------------------------------------------------
    def kinetic_energy(self, s: Any) -> Scalar:
        """Kinetic energy ``T`` [J] of the state ``s = (x, theta, dx, dtheta)``."""
        _, theta, dx, dtheta = _unpack(s)
        M, m, l = self.cart_mass, self.pendulum_mass, self.rod_length
        return (
            0.5 * (M + m) * dx**2 + m * l * dx * dtheta * _cos(theta) + 0.5 * m * l**2 * dtheta**2
        )

    def potential_energy(self, s: Any) -> Scalar:
        """Potential energy ``V = m g l cos(theta)`` [J] (seed Eq. 1.11 with ``m``, not ``M``)."""
        _, theta, _, _ = _unpack(s)
        return self.pendulum_mass * self.gravity * self.rod_length * _cos(theta)

    def energy(self, s: Any) -> Scalar:
        """Total mechanical energy ``T + V`` [J]; numpy arrays of shape (..., 4) work too."""
        return self.kinetic_energy(s) + self.potential_energy(s)

    def bob_position(self, s: Any) -> tuple[Scalar, Scalar]:
        """Bob position ``(x + l sin(theta), l cos(theta))`` [m]."""
        x, theta, _, _ = _unpack(s)
        return x + self.rod_length * _sin(theta), self.rod_length * _cos(theta)

    def rod(self, s: Any) -> tuple[tuple[Scalar, Scalar], tuple[Scalar, Scalar]]:
        """The rod segment: pivot ``(x, 0)`` and bob position [m]."""
        x, _, _, _ = _unpack(s)
        return (x, 0.0 * x), self.bob_position(s)

    # --- dynamics ---------------------------------------------------------------------------
    def acceleration(self, s: Any, force: Scalar) -> ca.SX | ca.MX:
        """Generalised accelerations ``(xdd, thdd)`` from the Euler-Lagrange equations."""
        return lagrange_accelerations(self, s, force)

    def rhs(self, s: Any, force: Scalar) -> ca.SX | ca.MX:
        """State derivative ``ds/dt = (dx, dtheta, xdd, thdd)`` as a CasADi expression."""
        s = _as_casadi(s)
        return ca.vertcat(s[2], s[3], self.acceleration(s, force))

    @cached_property
    def dynamics(self) -> ca.Function:
        """CasADi function ``f(s[4], F) -> ds[4]`` (numeric parameters only)."""
        s = ca.SX.sym("s", 4)
        force = ca.SX.sym("F")
        return ca.Function("f", [s, force], [self.rhs(s, force)], ["s", "F"], ["ds"])

    def derivative(self, s: np.ndarray, force: float | np.ndarray) -> np.ndarray:
        """Numpy state derivative for a state (4,) or a batch (K, 4) and force(s) [N]."""
        s = np.asarray(s, dtype=float)
        if s.ndim == 1:
            return np.asarray(self.dynamics(s, force)).ravel()
        forces = np.broadcast_to(np.asarray(force, dtype=float), (s.shape[0],))
        return np.asarray(self.dynamics.map(s.shape[0])(s.T, forces.reshape(1, -1))).T

    # --- reduced theta-dynamics (seed Eq. 1.21-1.23) ----------------------------------------
    def reduced(self, theta: Scalar, force: Scalar) -> tuple[Scalar, Scalar, Scalar]:
        """``alpha, beta, gamma`` of ``alpha thdd + beta thd^2 + gamma = 0`` (frictionless).

        Units: alpha [kg m^2], beta [kg m^2], gamma [N m]. Works on numpy arrays.
        """
        M, m, l, g = self.cart_mass, self.pendulum_mass, self.rod_length, self.gravity
        c, s = _cos(theta), _sin(theta)
        alpha = m * l**2 - m**2 * l**2 * c**2 / (M + m)
        beta = m**2 * l**2 * s * c / (M + m)
        gamma = force * m * l * c / (M + m) - m * g * l * s
        return alpha, beta, gamma

    def reduced_rhs(self, theta: Any, dtheta: Any, force: Scalar) -> tuple[Any, Any]:
        """Right-hand side ``(thd, thdd)`` of the reduced system (seed Eq. 1.23)."""
        alpha, beta, gamma = self.reduced(theta, force)
        return dtheta, -(beta * dtheta**2 + gamma) / alpha

    def linearise(self, s0: np.ndarray, force0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Jacobians ``A = df/ds`` (4, 4) and ``B = df/dF`` (4, 1) at ``(s0, F0)``."""
        s = ca.SX.sym("s", 4)
        force = ca.SX.sym("F")
        rhs = self.rhs(s, force)
        jac = ca.Function(
            "linearisation", [s, force], [ca.jacobian(rhs, s), ca.jacobian(rhs, force)]
        )
        A, B = jac(np.asarray(s0, dtype=float), force0)
        return np.asarray(A), np.asarray(B)


def lagrange_accelerations(model: CartPendulum, s: Any, force: Scalar) -> ca.SX | ca.MX:
    """Solve the Euler-Lagrange equations of ``model`` for ``(xdd, thdd)``.

    The Lagrangian is differentiated with respect to symbolic copies of ``q`` and ``qd``; the
    result is substituted back into ``s``. With ``p = dL/dqd`` the equations read
    ``(dp/dqd) qdd + (dp/dq) qd - dL/dq = Q``.
    """
    s = _as_casadi(s)
    sym = ca.MX if isinstance(s, ca.MX) else ca.SX
    q, qd = sym.sym("q", 2), sym.sym("qd", 2)
    state = ca.vertcat(q, qd)
    lagrangian = model.kinetic_energy(state) - model.potential_energy(state)
    momentum = ca.gradient(lagrangian, qd)
    mass_matrix = ca.jacobian(momentum, qd)
    bias = ca.jacobian(momentum, q) @ qd - ca.gradient(lagrangian, q)
    generalised_force = ca.vertcat(
        force - model.friction.cart(qd[0]), -model.friction.pendulum(qd[1])
    )
    qdd = _solve_2x2(mass_matrix, generalised_force - bias)
    return ca.substitute(qdd, state, s)


def _solve_2x2(a: Any, b: Any) -> Any:
    """Closed-form solution of the 2x2 system ``a z = b`` (smooth, unlike a symbolic QR)."""
    det = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
    return ca.vertcat(
        (a[1, 1] * b[0] - a[0, 1] * b[1]) / det, (a[0, 0] * b[1] - a[1, 0] * b[0]) / det
    )


def _unpack(s: Any) -> tuple[Any, Any, Any, Any]:
    if isinstance(s, ca.SX | ca.MX | ca.DM):
        return s[0], s[1], s[2], s[3]
    arr = np.asarray(s, dtype=float)
    return arr[..., 0], arr[..., 1], arr[..., 2], arr[..., 3]


def _as_casadi(s: Any) -> ca.SX | ca.MX:
    if isinstance(s, ca.SX | ca.MX):
        return s
    return ca.SX(ca.DM(np.asarray(s, dtype=float).reshape(-1, 1)))


def _is_symbolic(v: Any) -> bool:
    return isinstance(v, ca.SX | ca.MX | ca.DM)


def _cos(v: Any) -> Any:
    return ca.cos(v) if _is_symbolic(v) else np.cos(v)


def _sin(v: Any) -> Any:
    return ca.sin(v) if _is_symbolic(v) else np.sin(v)


def _tanh(v: Any) -> Any:
    return ca.tanh(v) if _is_symbolic(v) else np.tanh(v)
