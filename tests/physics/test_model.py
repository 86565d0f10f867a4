"""The Lagrangian model against an independent Newton-Euler derivation and known linearisations."""

from __future__ import annotations

import numpy as np
import pytest

from cartpend_ocp.physics.model import CartPendulum


def newton_euler(model: CartPendulum, s: np.ndarray, force: float) -> np.ndarray:
    """``(xdd, thdd)`` from free bodies: the cart, and the bob on a massless rod.

    Unknowns ``xdd, thdd`` and the rod tension ``T`` (pulling the bob to the pivot). The rod
    direction is ``e = (sin, cos)`` (pivot to bob), the direction of increasing theta
    ``u = (cos, -sin)``. The pivot friction torque ``B_p`` reaches the bob as the force
    ``-B_p / l`` along ``u``; the rod pushes back on the cart with the opposite force.

    - bob:  m a_bob = -T e - (B_p / l) u + (0, -m g),
      a_bob = (xdd + l cos thdd - l sin thd^2, -l sin thdd - l cos thd^2)
    - cart (horizontal): M xdd = F - B_c + T sin + (B_p / l) cos
    """
    M, m, l, g = model.cart_mass, model.pendulum_mass, model.rod_length, model.gravity
    _, th, xd, thd = s
    c, sn = np.cos(th), np.sin(th)
    bc, bp = model.friction.cart(xd), model.friction.pendulum(thd)
    a = np.array(
        [
            [m, m * l * c, sn],  # bob x
            [0.0, -m * l * sn, c],  # bob y
            [M, 0.0, -sn],  # cart x
        ]
    )
    b = np.array(
        [
            m * l * sn * thd**2 - bp / l * c,
            m * l * c * thd**2 + bp / l * sn - m * g,
            force - bc + bp / l * c,
        ]
    )
    return np.linalg.solve(a, b)[:2]


def random_states(rng: np.random.Generator, count: int) -> np.ndarray:
    low, high = [-0.5, -2 * np.pi, -3.0, -12.0], [0.5, 2 * np.pi, 3.0, 12.0]
    return rng.uniform(low, high, size=(count, 4))


@pytest.mark.parametrize("which", ["model", "friction_model"])
def test_lagrangian_equals_newton_euler(which: str, request: pytest.FixtureRequest) -> None:
    model = request.getfixturevalue(which)
    rng = np.random.default_rng(7)
    states, forces = random_states(rng, 200), rng.uniform(-30, 30, 200)
    lagrange = model.derivative(states, forces)[:, 2:]
    newton = np.array([newton_euler(model, s, f) for s, f in zip(states, forces, strict=True)])
    scale = np.maximum(1.0, np.abs(newton))
    assert np.max(np.abs(lagrange - newton) / scale) < 1e-10


def test_friction_opposes_motion(friction_model: CartPendulum, model: CartPendulum) -> None:
    s = np.array([0.0, 2.0, 1.5, -3.0])
    free, damped = model.derivative(s, 0.0), friction_model.derivative(s, 0.0)
    # the power of the friction forces on the generalised velocities is negative
    mass = np.array([[1.2, 0.2 * 0.3 * np.cos(2.0)], [0.2 * 0.3 * np.cos(2.0), 0.2 * 0.3**2]])
    power = s[2:] @ mass @ (damped[2:] - free[2:])
    assert power < -1.0


def test_hanging_rest_oscillates_at_the_pendulum_frequency(model: CartPendulum) -> None:
    M, m, l, g = model.cart_mass, model.pendulum_mass, model.rod_length, model.gravity
    A, B = model.linearise(np.array([0.0, np.pi, 0.0, 0.0]))
    eig = np.linalg.eigvals(A)
    omega = np.sqrt(g * (M + m) / (l * M))
    assert np.max(np.abs(eig.real)) < 1e-12
    assert np.sort(np.abs(eig.imag))[-1] == pytest.approx(omega, rel=1e-12)
    assert np.sort(np.abs(eig))[:2] == pytest.approx([0.0, 0.0], abs=1e-12)
    assert B[2, 0] == pytest.approx(1.0 / M, rel=1e-12)  # at theta = pi: xdd = F/M
    assert B[3, 0] == pytest.approx(1.0 / (M * l), rel=1e-12)


def test_upright_rest_is_unstable(model: CartPendulum) -> None:
    M, m, l, g = model.cart_mass, model.pendulum_mass, model.rod_length, model.gravity
    A, _ = model.linearise(np.zeros(4))
    eig = np.linalg.eigvals(A)
    real = eig[np.abs(eig.imag) < 1e-12].real
    assert real.max() == pytest.approx(np.sqrt(g * (M + m) / (l * M)), rel=1e-12)


def test_reduced_dynamics_match_the_full_model(model: CartPendulum) -> None:
    rng = np.random.default_rng(3)
    states, forces = random_states(rng, 50), rng.uniform(-30, 30, 50)
    full = model.derivative(states, forces)[:, 3]
    _, reduced = model.reduced_rhs(states[:, 1], states[:, 3], forces)
    assert np.max(np.abs(full - reduced)) < 1e-9
