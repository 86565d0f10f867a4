"""The frictionless five-phase family: the energy integral, quadrature, closed-form carries."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cartpend_ocp.physics.model import CartPendulum
from cartpend_ocp.seed.family import (
    carry_duration,
    member,
    pair_force,
    swing_constant,
    swing_duration,
)
from cartpend_ocp.seed.transfer import transfer

PAIRS = [
    (math.pi, math.pi + 0.93),
    (math.pi, math.pi - 2.5),
    (math.pi + 0.93, math.pi - 0.93),
    (math.pi - 1.2, math.pi),
]


@pytest.mark.parametrize(("theta_a", "theta_b"), PAIRS)
def test_energy_integral_factorises(model: CartPendulum, theta_a: float, theta_b: float) -> None:
    """alpha thd^2 = -2 int gamma = 4 K sin((th - th_a)/2) sin((th - th_b)/2)."""
    M, m, l, g = model.cart_mass, model.pendulum_mass, model.rod_length, model.gravity
    force = pair_force(model, theta_a, theta_b)
    theta = np.linspace(theta_a, theta_b, 9)
    direct = -2 * (
        force * m * l / (M + m) * (np.sin(theta) - math.sin(theta_a))
        + m * g * l * (np.cos(theta) - math.cos(theta_a))
    )
    k = swing_constant(model, theta_a, theta_b, force)
    factored = 4 * k * np.sin((theta - theta_a) / 2) * np.sin((theta - theta_b) / 2)
    assert factored == pytest.approx(direct, abs=1e-15)
    assert k < 0


@pytest.mark.parametrize(("theta_a", "theta_b"), PAIRS)
def test_quadrature_duration_matches_simulation(
    model: CartPendulum, theta_a: float, theta_b: float
) -> None:
    force = pair_force(model, theta_a, theta_b)
    simulated = transfer(model, [0.0, theta_a, 0.7, 0.0], theta_b)
    assert swing_duration(model, theta_a, theta_b, force) == pytest.approx(
        simulated.duration, abs=1e-11
    )


def test_no_swing_when_it_moves_away(model: CartPendulum) -> None:
    force = pair_force(model, math.pi, -0.5)  # the long way round, over the top
    assert math.isnan(swing_duration(model, math.pi, -0.5, force))


@pytest.mark.parametrize(("delta", "shortest"), [(0.2, 0.50), (0.4, 1.0), (0.6, 1.55), (0.8, 2.1)])
def test_transfer_without_carries_as_measured_before(
    model: CartPendulum, delta: float, shortest: float
) -> None:
    """Measured by simulation before: raise, swing over and lower cover 0.50 ... 2.1 m."""
    found = member(model, math.pi, delta, None)
    assert found.shortest == pytest.approx(shortest, abs=0.03)


def test_equal_carries_lengthen_it_as_measured_before(model: CartPendulum) -> None:
    """Measured by simulation before: delta 0.3 with carries of 0.31 s covers 2 m."""
    assert member(model, math.pi, 0.3, 2.0).carry == pytest.approx(0.31, abs=0.01)


def test_mirror_image_for_a_goal_to_the_left(model: CartPendulum) -> None:
    right = member(model, math.pi, 0.6, 1.8)
    mirrored = member(model, math.pi, -0.6, -1.8)
    assert mirrored.carry == pytest.approx(right.carry, rel=1e-12)
    assert mirrored.shortest == pytest.approx(-right.shortest, rel=1e-12)
    assert mirrored.forces == pytest.approx(tuple(-f for f in right.forces), rel=1e-12)


def test_carry_duration_roots() -> None:
    # shortest + slope t + accel t^2 = distance: 1 + 2 t + 3 t^2 = 6 -> t = 1
    assert carry_duration(1.0, 2.0, 3.0, 6.0) == pytest.approx(1.0, rel=1e-15)
    assert carry_duration(1.0, 2.0, 3.0, 0.5) is None  # would need t < 0
    # a braking family (accel < 0) reaches at most 1 + 1 = 2 m: the first root of two
    assert carry_duration(1.0, 2.0, -1.0, 1.75) == pytest.approx(0.5, rel=1e-14)
    assert carry_duration(1.0, 2.0, -1.0, 2.5) is None


def test_path_ends_at_the_goal_and_covers_the_carries(model: CartPendulum) -> None:
    found = member(model, math.pi, 0.7, 3.5)
    path = found.path(model, -0.35)
    assert path[-1] == pytest.approx([3.15, math.pi], abs=1e-9)
    # only near (1.0, 1.2) is a carry sampled densely; its ends are there either way
    sparse = found.path(model, -0.35, near=((1.0, 1.2),))
    assert sparse.shape[0] < path.shape[0]
    for points in (path, sparse):
        assert points[:, 0].min() == pytest.approx(-0.35, abs=1e-12)
        assert points[:, 0].max() == pytest.approx(3.15, abs=1e-9)
