"""Closed-loop simulation: the plant's compiled period, the sensor, and following the plan."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from cartpend_ocp.control.closed_loop import Sensor, _Estimator, simulate_runs
from cartpend_ocp.control.plant import PlantParameters, substeps_needed
from cartpend_ocp.control.stepper import (
    Geometry,
    parameter_matrix,
    period_function,
    rhs,
    rod_clearance,
)
from cartpend_ocp.control.tvlqr import design
from cartpend_ocp.physics.dense import with_simulated_sampler
from cartpend_ocp.physics.model import CartPendulum, Friction
from cartpend_ocp.physics.obstacles import Box, Circle, rod_distance
from cartpend_ocp.physics.simulation import integrate_intervals

MODEL = CartPendulum(1.1, 0.2, 0.31, friction=Friction(1.8, 0.45, 0.0015, 0.002, 0.01))
GEOMETRY = Geometry(
    (Box(x=(-0.08, 0.02), y=(-1.0, -0.1)), Circle(center=(0.25, 0.2), radius=0.05)), (-0.5, 0.5)
)


def random_states(count: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack(
        [
            rng.uniform(-0.4, 0.4, count),
            rng.uniform(-4, 4, count),
            rng.normal(size=count),
            3 * rng.normal(size=count),
        ]
    )


def test_symbolic_plant_equations_match_the_lagrangian_model():
    s, force = ca.SX.sym("s", 4), ca.SX.sym("F")
    p = ca.DM(parameter_matrix(PlantParameters.of(MODEL)))
    f = ca.Function("f", [s, force], [rhs(s, force, p)])
    states, forces = random_states(40), np.linspace(-10, 10, 40)
    ours = np.asarray(f.map(40)(states.T, forces[None]))
    np.testing.assert_allclose(ours.T, MODEL.derivative(states, forces), rtol=1e-12, atol=1e-12)


def test_symbolic_rod_clearance_with_the_geometry_as_inputs_matches_the_exact_distance():
    states = random_states(500, seed=1)
    s, length, g = ca.SX.sym("s", 4), ca.SX.sym("l"), ca.SX.sym("g", 9)
    f = ca.Function("d", [s, length, g], [rod_clearance(GEOMETRY.kinds, g, s, length)])
    ours = np.asarray(f.map(500)(states.T, 0.31, GEOMETRY.vector())).ravel()
    exact = np.min([rod_distance(o, 0.31, states) for o in GEOMETRY.obstacles], axis=0)
    np.testing.assert_allclose(ours, exact, atol=1e-14)
    moved = Geometry((Box(x=(0.1, 0.2), y=(-0.3, -0.2)),), (-1.0, 1.0))  # other numbers
    g6 = ca.SX.sym("g", 6)
    f = ca.Function("d", [s, length, g6], [rod_clearance(("box",), g6, s, length)])
    ours = np.asarray(f.map(500)(states.T, 0.31, moved.vector())).ravel()
    np.testing.assert_allclose(ours, rod_distance(moved.obstacles[0], 0.31, states), atol=1e-14)


def test_a_period_agrees_with_cvodes_and_its_margins_bound_the_motion():
    plants = PlantParameters.of(MODEL, 30)
    states, forces = random_states(30, seed=2), np.linspace(-5, 5, 30)
    step = period_function(GEOMETRY.kinds, 16, 30)
    end, _, margins = step(
        states.T, forces[None], parameter_matrix(plants), 0.005, GEOMETRY.vector()
    )
    reference = integrate_intervals(MODEL, states, forces, np.full(30, 0.005))
    np.testing.assert_allclose(np.asarray(end).T, reference, atol=1e-7)
    low, high = np.asarray(margins)
    assert np.all(low <= reference[:, 0] + 0.5 + 1e-7)  # the end is a substep end
    assert np.all(high <= 0.5 - reference[:, 0] + 1e-7)
    travel = 0.005 * (np.abs(states[:, 2]) + 0.005 * 40)  # |dx| h plus what |xdd| <= 40 adds
    assert np.all(low >= np.minimum(states[:, 0], reference[:, 0]) + 0.5 - travel)


def test_a_stiff_plant_gets_enough_substeps():
    plants = PlantParameters.of(MODEL, 1, smoothing=1e-4)
    assert substeps_needed(plants, 0.005) >= 0.005 * 0.45 / 1e-4 / 1.1 / 2.5


def test_quantised_readings_are_multiples_of_the_resolution():
    sensor = Sensor(noise=(0.0, 0.0), quantisation=(1e-4, 2 * np.pi / 4096))
    reading = sensor.read(np.array([[0.12345678, 1.0]]), np.zeros((1, 2)))
    assert reading[0, 0] == pytest.approx(0.1235)
    assert reading[0, 1] / (2 * np.pi / 4096) == pytest.approx(round(1.0 / (2 * np.pi / 4096)))


def test_the_estimator_delays_readings_and_differences_them():
    estimator = _Estimator(Sensor(delay=2, velocity="difference"), np.zeros((1, 4)), 0.01)
    positions = [0.0, 0.001, 0.003, 0.006, 0.010]
    seen = [estimator.update(np.array([[x, 0, 9.0, 0]]), np.zeros((1, 2)))[0] for x in positions]
    assert [s[0] for s in seen] == pytest.approx([0.0, 0.0, 0.0, 0.001, 0.003])
    assert seen[4][2] == pytest.approx(0.2)  # (0.003 - 0.001) / 0.01, two samples late
    exact = _Estimator(Sensor(delay=1, velocity="exact"), np.zeros((1, 4)), 0.01)
    rates = [exact.update(np.array([[0, 0, v, 0]]), np.zeros((1, 2)))[0, 2] for v in (1.0, 2.0)]
    assert rates == [0.0, 1.0]


def follow(scenario, plan, feedback=True):
    model = scenario.model.to_model()
    table = design(plan, model, scenario.limits.force)
    runs = simulate_runs(
        table,
        PlantParameters.of(model, 1),
        plan.initial,
        Sensor(velocity="exact"),
        np.zeros((1, table.rows, 2)),
        Geometry(scenario.obstacles.shapes(), scenario.limits.rail),
        substeps=8,
        feedback=feedback,
        keep=True,
    )
    return table, runs


def test_closed_loop_on_the_model_follows_the_plan_to_the_integrators_accuracy(kelly):
    """Plant = model, no noise, no delay, the reference between the nodes the model's flow
    (the plan's force held from each node): the run stays on it and the feedback is ~0."""
    scenario, solution = kelly
    plan = with_simulated_sampler(scenario.model.to_model(), solution.trajectory)
    table, runs = follow(scenario, plan)
    deviation = np.abs(runs.states[0, :-1] - table.reference)
    assert np.max(deviation[:, :2]) < 1e-7
    assert np.max(deviation[:, 2:]) < 1e-6
    assert np.max(np.abs(runs.forces[0] - table.feedforward)) < 1e-4


def test_closed_loop_follows_the_polynomial_to_its_own_accuracy(kelly):
    """With the collocation polynomial as the reference, the run differs from it by no more
    than the polynomial differs from the flow between the nodes."""
    scenario, solution = kelly
    plan = solution.trajectory
    flow = with_simulated_sampler(scenario.model.to_model(), plan)
    table, runs = follow(scenario, plan)
    inside = table.t <= plan.t[-1]
    gap = np.max(np.abs(plan.state_at(table.t[inside]) - flow.state_at(table.t[inside])), axis=0)
    deviation = np.max(np.abs(runs.states[0, :-1] - table.reference)[inside], axis=0)
    assert np.all(deviation <= 2 * gap + 1e-7)
    assert np.all(np.abs(runs.final[0] - table.reference[-1]) < 1e-6)


def test_open_loop_is_the_feedforward_held_per_period(kelly):
    scenario, solution = kelly
    table, runs = follow(scenario, solution.trajectory, feedback=False)
    model, s = scenario.model.to_model(), solution.trajectory.initial
    for i in range(40):
        s = integrate_intervals(model, s[None], table.feedforward[i : i + 1], np.array([0.005]))[0]
    np.testing.assert_allclose(runs.states[0, 40], s, atol=1e-9)
