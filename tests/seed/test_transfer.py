"""Rest-to-rest swings under a constant force: Eq. 2.2, and with friction a root find."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cartpend_ocp.physics.model import CartPendulum
from cartpend_ocp.physics.simulation import simulate, state_event
from cartpend_ocp.seed.analytic import raise_force
from cartpend_ocp.seed.transfer import (
    FORMULA,
    ROOT_FIND,
    TransferError,
    come_to_rest,
    transfer,
)

RAISES = [math.pi + 0.4, math.pi + 0.93, math.pi + 2.0, math.pi - 0.7, math.pi - 1.3]


def resimulated_rest(model: CartPendulum, start, force: float, theta_b: float):
    """Where the pendulum comes to rest under ``force``: an independent CVODES run with event
    location (``simulate``), not the transfer's grid run and Newton step."""
    turn = state_event("dtheta", direction=-1 if theta_b > start[1] else 1)
    run = simulate(model, start, force, 10.0, dt_out=0.01, events=[turn])
    assert run.terminated is not None
    return run.terminated


@pytest.mark.parametrize("theta_t", RAISES[:3])
def test_frictionless_transfer_is_eq_2_2(model: CartPendulum, theta_t: float) -> None:
    swing = transfer(model, [0.0, math.pi, 0.0, 0.0], theta_t)
    assert swing.forces_from == FORMULA
    assert swing.force == raise_force(model, math.pi, theta_t)
    hit = resimulated_rest(model, swing.start, swing.force, theta_t)
    assert hit.state[1] == pytest.approx(theta_t, abs=1e-9)
    assert hit.t == pytest.approx(swing.duration, abs=1e-9)
    assert swing.end == pytest.approx(hit.state, abs=1e-9)


@pytest.mark.parametrize("theta_t", RAISES)
def test_friction_raise_ends_at_rest_at_the_target(
    friction_model: CartPendulum, theta_t: float
) -> None:
    """Issue 15, item 2: the constant force that brings the pendulum to rest at theta_t."""
    swing = transfer(friction_model, [0.0, math.pi, 0.0, 0.0], theta_t)
    assert swing.forces_from == ROOT_FIND
    hit = resimulated_rest(friction_model, swing.start, swing.force, theta_t)
    assert abs(hit.state[1] - theta_t) < 1e-6
    assert abs(hit.state[3]) < 1e-9
    assert hit.t == pytest.approx(swing.duration, abs=1e-6)
    # the frictionless force (the seed's F1) stops short of theta_t by far more
    frictionless = raise_force(friction_model, math.pi, theta_t)
    short = resimulated_rest(friction_model, swing.start, frictionless, theta_t)
    assert abs(short.state[1] - theta_t) > 1e-3
    assert abs(swing.force) > abs(frictionless)


def test_friction_swing_over_from_a_moving_cart(friction_model: CartPendulum) -> None:
    """The swing over: from rest at theta_t with the cart at 2 m/s to rest at the mirror."""
    theta_t = math.pi + 0.93
    start = np.array([0.4, theta_t, 2.0, 0.0])
    swing = transfer(friction_model, start, 2 * math.pi - theta_t)
    hit = resimulated_rest(friction_model, start, swing.force, 2 * math.pi - theta_t)
    assert abs(hit.state[1] - (2 * math.pi - theta_t)) < 1e-6
    assert swing.force > 1.0  # it pays the cart friction that the free swing would feel


def test_the_swing_over_is_free_without_friction(model: CartPendulum) -> None:
    theta_t = math.pi + 0.93
    swing = transfer(model, [0.0, theta_t, 2.0, 0.0], 2 * math.pi - theta_t)
    assert abs(swing.force) < 1e-12
    assert swing.end[2] == pytest.approx(2.0, abs=1e-9)  # momentum conserved: dx back to 2 m/s


def test_no_constant_force_for_equal_sines(model: CartPendulum) -> None:
    with pytest.raises(TransferError, match="sines are equal"):
        transfer(model, [0.0, math.pi, 0.0, 0.0], 0.0)


def test_an_equilibrium_does_not_come_to_rest(model: CartPendulum) -> None:
    with pytest.raises(TransferError, match="stays at rest"):
        come_to_rest(model, np.array([0.0, math.pi, 0.0, 0.0]), 0.0, 1.0)
