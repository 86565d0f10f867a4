"""Reversal detection against trajectories whose velocity zeros are known in closed form."""

import numpy as np
import pytest
from conftest import CONFIGS
from friction_support import OMEGA, A, B, sine_trajectory

from cartpend_ocp.check.reversals import coulomb_acceleration, find_reversals
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.loading import load_scenario


def test_crossings_at_the_zeros_of_the_velocities():
    scenario = load_scenario(CONFIGS / "friction_swingup.yaml")
    nodes = np.linspace(0.0, 2.0, 41)
    found = find_reversals(scenario, sine_trajectory(nodes))
    cart = [r for r in found if r.joint == "cart" and r.interior]
    pendulum = [r for r in found if r.joint == "pendulum" and r.interior]
    expected_cart = np.pi / OMEGA * np.arange(1, 4)  # 0 is the start, at rest
    expected_pendulum = np.pi / OMEGA * (np.arange(0, 3) + 0.5)
    assert np.allclose([r.time for r in cart], expected_cart, atol=1e-4)
    assert np.allclose([r.time for r in pendulum], expected_pendulum, atol=1e-3)
    eps = scenario.model.friction.smoothing
    assert all(r.layer == pytest.approx(eps / (A * OMEGA), rel=1e-2) for r in cart)
    assert all(r.layer == pytest.approx(eps / (B * OMEGA), rel=1e-2) for r in pendulum)
    assert cart[0].flip == pytest.approx(coulomb_acceleration(scenario, "cart"))


def test_a_start_at_rest_is_a_one_sided_reversal():
    scenario = load_scenario(CONFIGS / "friction_swingup.yaml")
    found = find_reversals(scenario, sine_trajectory(np.linspace(0.0, 2.0, 41)))
    starts = [r for r in found if not r.interior]
    assert [(r.joint, r.time) for r in starts] == [("cart", 0.0)]  # dtheta(0) = B, not at rest


def test_a_zero_exactly_at_a_sample_is_one_reversal():
    """A pinned node has its velocity exactly 0 at a sample: found once, at that node."""
    scenario = load_scenario(CONFIGS / "friction_swingup.yaml")
    t_zero = np.pi / OMEGA
    nodes = np.sort(np.append(np.linspace(0.0, 1.0, 11), t_zero))
    trajectory = sine_trajectory(nodes)
    states = trajectory.states.copy()
    states[np.argmin(np.abs(nodes - t_zero)), 2] = 0.0

    def sampler(t):
        out = trajectory.sampler(t)
        out[np.asarray(t) == t_zero, 2] = 0.0  # the pinned node: exactly 0
        return out

    exact = Trajectory(nodes, states, trajectory.force, sampler=sampler)
    cart = [r for r in find_reversals(scenario, exact) if r.joint == "cart" and r.interior]
    assert len(cart) == 1 and cart[0].time == pytest.approx(t_zero, abs=1e-12)


def test_no_coulomb_no_reversals():
    scenario = load_scenario(CONFIGS / "friction_swingup.yaml")
    friction = scenario.model.friction.model_copy(
        update={"cart_coulomb": 0.0, "pendulum_coulomb": 0.0}
    )
    viscous = scenario.with_changes(model={"friction": friction})
    assert find_reversals(viscous, sine_trajectory(np.linspace(0.0, 2.0, 41))) == ()
