"""The zero-order-hold discretisation and the TVLQR table along a plan."""

from __future__ import annotations

import numpy as np
import pytest

from cartpend_ocp.control.discretise import cvodes_step, discretise
from cartpend_ocp.control.tvlqr import TrackingError, TrackingSettings, design, period_means
from cartpend_ocp.physics.model import CartPendulum, Friction
from cartpend_ocp.physics.trajectory import Trajectory

FRICTION = Friction(
    cart_viscous=1.8, cart_coulomb=0.45, pendulum_viscous=0.0015, pendulum_coulomb=0.002,
    smoothing=0.03,
)  # fmt: skip


def expm(M: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring a Taylor series (independent of RK4)."""
    scale = max(0, int(np.ceil(np.log2(max(np.linalg.norm(M, 1), 1e-16)))) + 4)
    X = M / 2**scale
    term, total = np.eye(len(M)), np.eye(len(M))
    for k in range(1, 20):
        term = term @ X / k
        total = total + term
    for _ in range(scale):
        total = total @ total
    return total


def rest_plan(state, duration=1.0) -> Trajectory:
    t = np.linspace(0.0, duration, 11)
    return Trajectory(t, np.tile(state, (t.size, 1)), np.zeros(t.size))


@pytest.mark.parametrize("theta", [np.pi, 0.0])
def test_gains_at_rest_equal_the_lqr_of_the_exact_linear_discretisation(theta, reference_dare):
    """A plan resting in an equilibrium: every row's gain is the stationary LQR of the
    linearisation, discretised by the matrix exponential and solved by eigenvectors."""
    model = CartPendulum(1.0, 0.2, 0.3, friction=FRICTION)
    state = np.array([0.1, theta, 0.0, 0.0])
    settings = TrackingSettings()
    table = design(rest_plan(state), model, 30.0, settings)
    h = settings.period
    A_c, B_c = model.linearise(state)
    block = expm(np.block([[A_c, B_c], [np.zeros((1, 5))]]) * h)
    Q, R = np.diag(settings.state_weights) * h, np.array([[settings.force_weight * h]])
    A, B = block[:4, :4], block[:4, 4:]
    P = reference_dare(A, B, Q, R)
    expected = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A).ravel()
    np.testing.assert_allclose(table.gains, np.broadcast_to(expected, table.gains.shape), rtol=1e-7)
    assert table.rows == round((1.0 + settings.hold) * settings.rate) + 1


def test_rk4_sensitivities_agree_with_cvodes_along_a_plan(course):
    scenario, solution = course
    model = scenario.model.to_model().with_(friction=FRICTION)
    t = np.linspace(0, solution.final_time, 60)
    states, forces = solution.trajectory.state_at(t), solution.trajectory.force_at(t)
    ends, A, B = discretise(model, states, forces, 0.005)
    for k in range(0, 60, 7):
        end, a, b = cvodes_step(model, states[k], forces[k], 0.005)
        np.testing.assert_allclose(ends[k], end, atol=1e-10)
        np.testing.assert_allclose(A[k], a, atol=1e-7)
        np.testing.assert_allclose(B[k], b, atol=1e-9)


def test_feedforward_is_the_plan_force_on_an_aligned_mesh(kelly):
    scenario, solution = kelly  # 20 ms intervals: 4 controller periods each
    plan = solution.trajectory
    table = design(plan, scenario.model.to_model(), 20.0)
    inside = table.t < plan.t[-1] - 1e-9
    np.testing.assert_allclose(
        table.feedforward[inside], plan.force_at(table.t[inside] + 1e-9), atol=1e-12
    )
    np.testing.assert_allclose(table.feedforward[~inside], 0.0, atol=1e-9)


def test_feedforward_keeps_the_impulse_on_any_mesh():
    t = np.array([0.0, 0.0031, 0.0107, 0.02, 0.0333])
    plan = Trajectory(t, np.zeros((5, 4)), np.array([1.0, -2.0, 3.0, 0.5, 0.5]))
    rows = np.arange(0, 8) * 0.005
    means = period_means(plan, rows, 0.005)
    impulse = np.sum(plan.force[:-1] * np.diff(t))
    assert np.sum(means) * 0.005 == pytest.approx(impulse, rel=1e-13)
    assert means[0] == pytest.approx((1.0 * 0.0031 - 2.0 * 0.0019) / 0.005)


def test_reference_is_the_plan_then_the_goal(kelly):
    scenario, solution = kelly
    plan = solution.trajectory
    table = design(plan, scenario.model.to_model(), scenario.limits.force)
    inside = table.t <= plan.t[-1]
    np.testing.assert_allclose(table.reference[inside], plan.state_at(table.t[inside]))
    goal = np.array([plan.final[0], plan.final[1], 0.0, 0.0])
    np.testing.assert_allclose(
        table.reference[~inside], np.broadcast_to(goal, (np.sum(~inside), 4))
    )


def test_difference_rates_and_delay_give_what_the_rig_reads(kelly):
    scenario, solution = kelly
    plan, h = solution.trajectory, 0.005
    settings = TrackingSettings(rates="difference", delay=1)
    table = design(plan, scenario.model.to_model(), scenario.limits.force, settings)
    i = 57
    seen, before = plan.state_at([(i - 1) * h])[0], plan.state_at([(i - 2) * h])[0]
    np.testing.assert_allclose(table.reference[i, :2], seen[:2])
    np.testing.assert_allclose(table.reference[i, 2:], (seen[:2] - before[:2]) / h)
    np.testing.assert_allclose(table.reference[0], plan.initial)
    goal = np.array([*plan.final[:2], 0.0, 0.0])
    np.testing.assert_allclose(table.reference[-1], goal, atol=1e-12)  # the delay is held out


def test_a_plan_that_does_not_end_at_rest_is_refused(kelly):
    scenario, solution = kelly
    plan = solution.trajectory
    cut = Trajectory(plan.t[:50], plan.states[:50], plan.force[:50])
    with pytest.raises(TrackingError, match="does not end at rest"):
        design(cut, scenario.model.to_model(), 20.0)
