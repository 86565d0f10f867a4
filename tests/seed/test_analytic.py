"""The seed's three-phase trajectory: Eq. 2.2, the held carry, the time-reversed lowering."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from cartpend_ocp.physics.model import CartPendulum
from cartpend_ocp.physics.obstacles import rod_distance
from cartpend_ocp.physics.simulation import (
    integrate_interval,
    integrate_intervals,
    simulate,
    state_event,
)
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.loading import parse_scenario
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.seed.analytic import (
    TARGET_MARGIN,
    AnalyticSolution,
    analytic_trajectory,
    carry_force,
    choose_target_angle,
    raise_force,
)

TARGETS = [math.pi + 0.4, math.pi + 1.3, math.pi + 2.0, math.pi - 0.9, math.pi - 1.6]


def raise_to_rest(model: CartPendulum, theta_t: float):
    force = raise_force(model, math.pi, theta_t)
    turn = state_event("dtheta", direction=-1 if theta_t > math.pi else 1)
    run = simulate(model, [0.0, math.pi, 0.0, 0.0], force, 10.0, dt_out=0.01, events=[turn])
    return force, run


@pytest.fixture(scope="module")
def solution(default_scenario: Scenario) -> AnalyticSolution:
    return analytic_trajectory(default_scenario)


def scenario_with(default_scenario: Scenario, **changes) -> Scenario:
    data = default_scenario.to_dict()
    for path, value in changes.items():
        node = data
        *parents, leaf = path.split("__")
        for key in parents:
            node = node[key]
        node[leaf] = value
    return parse_scenario(data)


# --- phase 1 and 3 --------------------------------------------------------------------------
def test_known_forces(model: CartPendulum) -> None:
    weight = (model.cart_mass + model.pendulum_mass) * model.gravity
    assert raise_force(model, math.pi, math.pi / 2) == pytest.approx(-weight, rel=1e-14)
    assert raise_force(model, math.pi, 1.5 * math.pi) == pytest.approx(weight, rel=1e-14)
    # from hanging by a raise d: F1 = (M+m) g tan(d / 2), signed by the side
    assert raise_force(model, math.pi, math.pi + 1.0) == pytest.approx(weight * math.tan(0.5))
    assert raise_force(model, math.pi, math.pi - 2.0) == pytest.approx(-weight * math.tan(1.0))


@pytest.mark.parametrize("theta_t", TARGETS)
def test_constant_force_raises_to_rest_at_the_target(model: CartPendulum, theta_t: float) -> None:
    _, run = raise_to_rest(model, theta_t)
    hit = run.terminated
    assert hit is not None
    assert abs(hit.state[3]) < 1e-6
    assert hit.state[1] == pytest.approx(theta_t, abs=1e-6)
    theta = run.trajectory.column("theta")  # monotone: it never turns back on the way
    assert np.all(np.diff(theta) * np.sign(theta_t - math.pi) > 0)


@pytest.mark.parametrize("theta_t", TARGETS)
def test_same_force_lowers_back_to_rest(model: CartPendulum, theta_t: float) -> None:
    force, run = raise_to_rest(model, theta_t)
    raised, duration = run.trajectory, run.trajectory.duration
    switch = raised.final + np.array([0.3, 0.0, 1.7, 0.0])  # any carry: another x, dx
    lowered = simulate(model, switch, force, duration, dt_out=0.01).trajectory
    assert lowered.final[1] == pytest.approx(math.pi, abs=1e-6)
    assert abs(lowered.final[3]) < 1e-6
    # it is the raise reversed in time: theta(t) = theta_1(T1 - t), dtheta -> -dtheta
    back = duration - lowered.t
    mirrored = integrate_intervals(model, raised.initial[None, :].repeat(back.size, 0), force, back)
    assert lowered.states[:, 1] == pytest.approx(mirrored[:, 1], abs=1e-8)
    assert lowered.states[:, 3] == pytest.approx(-mirrored[:, 3], abs=1e-7)
    # and the cart keeps accelerating: dx = (switch dx + dx_1(T1)) - dx_1(T1 - t)
    gain = switch[2] + raised.final[2]
    assert lowered.states[:, 2] == pytest.approx(gain - mirrored[:, 2], abs=1e-7)


def test_eq_2_2_matches_a_shooting_solve(model: CartPendulum) -> None:
    """Unknown constant force and duration; residual theta(T) - theta_t, dtheta(T)."""
    theta_t = math.pi + 1.3
    s, p = ca.MX.sym("s", 4), ca.MX.sym("p", 2)
    dae = {"x": s, "p": p, "ode": p[1] * model.rhs(s, p[0])}
    shoot = ca.integrator("shoot", "cvodes", dae, 0.0, 1.0, {"reltol": 1e-13, "abstol": 1e-15})
    z = ca.MX.sym("z", 2)
    end = shoot(x0=ca.DM([0.0, math.pi, 0.0, 0.0]), p=z)["xf"]
    residual = ca.Function("residual", [z], [ca.vertcat(end[1] - theta_t, end[3])])
    solve = ca.rootfinder("solve", "newton", residual, {"abstol": 1e-11})
    force, run = raise_to_rest(model, theta_t)
    guess = [1.1 * force, 1.1 * run.trajectory.duration]
    found = np.asarray(solve(guess)).ravel()
    assert np.max(np.abs(np.asarray(residual(found)))) < 1e-11
    assert found[0] == pytest.approx(force, abs=1e-8)
    assert found[1] == pytest.approx(run.trajectory.duration, abs=1e-8)


def test_no_force_for_equal_sines(model: CartPendulum) -> None:
    with pytest.raises(ValueError, match="sines are equal"):
        raise_force(model, math.pi, 0.0)


def test_no_force_when_the_swing_goes_the_other_way(model: CartPendulum) -> None:
    with pytest.raises(ValueError, match="moving away"):
        raise_force(model, math.pi, -0.5)  # the long way round, over the top


def test_no_force_when_the_swing_turns_back_first(model: CartPendulum) -> None:
    with pytest.raises(ValueError, match=r"turns back at theta = 4\.14"):
        raise_force(model, math.pi, math.pi + 1.0 + 2 * math.pi)


# --- phase 2 --------------------------------------------------------------------------------
def carry_run(model: CartPendulum, theta_t: float, kick: float, horizon: float):
    _, run = raise_to_rest(model, theta_t)
    switch = run.terminated.state.copy()
    switch[1] += kick
    hold = float(carry_force(model, theta_t, 0.0))
    return simulate(model, switch, hold, horizon, dt_out=0.005).trajectory


@pytest.mark.parametrize("theta_t", [math.pi + 1.3, math.pi + 1.8])
def test_carry_force_holds_the_angle(model: CartPendulum, theta_t: float) -> None:
    run = carry_run(model, theta_t, 0.0, 0.3)
    assert np.max(np.abs(run.column("theta") - theta_t)) < 1e-6
    dx = run.column("dx")
    assert np.diff(dx) / np.diff(run.t) == pytest.approx(
        model.gravity * math.tan(theta_t), rel=1e-5
    )


def test_carry_above_horizontal_is_a_saddle(model: CartPendulum) -> None:
    theta_t = math.pi + 1.8  # rod above the rail
    run = carry_run(model, theta_t, 1e-6, 0.5)
    growth = abs(run.final[1] - theta_t) / 1e-6
    assert growth > 100.0  # eigenvalue ~12 /s: e^6 ~ 400 in half a second


def test_carry_below_horizontal_is_a_centre(model: CartPendulum) -> None:
    """The seed calls the carry a saddle; with the bob below the rail it is a centre: the rod
    lies along the effective gravity of the accelerating cart. A kick stays a kick."""
    theta_t = math.pi + 1.3
    run = carry_run(model, theta_t, 1e-6, 1.0)
    deviation = np.abs(run.column("theta") - theta_t)
    assert 0.5e-6 < deviation.max() < 2e-6


# --- the default scenario -------------------------------------------------------------------
def test_default_target_angle_passes_the_post(
    default_scenario: Scenario, solution: AnalyticSolution
) -> None:
    gap = default_scenario.obstacles.clearance + TARGET_MARGIN
    bob_height = default_scenario.model.rod_length * math.cos(solution.target_angle)
    assert bob_height == pytest.approx(-0.1 + gap, abs=1e-12)  # the post's top is at -0.1 m
    assert solution.target_angle > math.pi  # bob trailing on the left: the cart goes right
    assert choose_target_angle(default_scenario) == solution.target_angle


def test_default_runs_off_the_rail(default_scenario: Scenario, solution: AnalyticSolution) -> None:
    figures = solution.figures
    assert not figures.within_rail
    assert figures.rail_margin < -2.0  # it lands near x = 3.07 m on a rail ending at 0.5 m
    assert figures.x_max == pytest.approx(figures.final_state[0])
    assert figures.final_state[2] > 5.0  # and it is still moving fast
    assert figures.max_abs_force == pytest.approx(abs(solution.raise_force), rel=1e-12)
    assert figures.within_force_limit
    assert figures.final_state[1] == pytest.approx(math.pi, abs=1e-6)
    assert abs(figures.final_state[3]) < 1e-6


def test_default_phases_are_contiguous(solution: AnalyticSolution) -> None:
    trajectory = solution.trajectory
    raise_, carry, lower = trajectory.phases
    assert [p.name for p in trajectory.phases] == ["raise", "carry", "lower"]
    assert raise_.start == trajectory.t[0] == 0.0
    assert raise_.end == carry.start and carry.end == lower.start
    assert lower.end == trajectory.t[-1]
    assert lower.end - lower.start == pytest.approx(raise_.end - raise_.start, abs=1e-12)
    # the raise alone carries the cart past the post: no carry is needed
    assert carry.end == carry.start
    assert trajectory.state_at(carry.start)[0, 0] > 0.05 + 0.02


def test_default_resimulates_with_its_own_force(
    model: CartPendulum, solution: AnalyticSolution
) -> None:
    trajectory = solution.trajectory
    run = simulate(model, trajectory.initial, trajectory, trajectory.t[-1], dt_out=0.05)
    resampled = trajectory.state_at(run.trajectory.t)
    assert run.trajectory.states == pytest.approx(resampled, abs=1e-7)
    assert run.trajectory.final == pytest.approx(trajectory.final, abs=1e-7)


def test_dense_sampler_is_exact_between_nodes(
    model: CartPendulum, solution: AnalyticSolution
) -> None:
    trajectory = solution.trajectory
    k = np.array([10, trajectory.t.size // 2, trajectory.t.size - 40])
    times = 0.5 * (trajectory.t[k] + trajectory.t[k + 1])
    expected = [
        integrate_interval(model, trajectory.states[i], trajectory.force[i], t - trajectory.t[i])
        for i, t in zip(k, times, strict=True)
    ]
    # one run per phase, drift-corrected, against a restart at the node (both rtol 1e-13)
    assert trajectory.state_at(times) == pytest.approx(np.array(expected), abs=1e-11)
    assert trajectory.state_at(trajectory.t) == pytest.approx(trajectory.states, abs=0)


def test_dense_sampler_runs_once_per_swing(
    monkeypatch: pytest.MonkeyPatch, solution: AnalyticSolution
) -> None:
    """Thousands of times in the raise and the lowering cost one CVODES run per phase."""
    import cartpend_ocp.seed.analytic as analytic

    calls = []
    real = analytic.integrate_grid
    monkeypatch.setattr(analytic, "integrate_grid", lambda *a: calls.append(1) or real(*a))
    trajectory = solution.trajectory
    times = np.linspace(trajectory.t[0], trajectory.t[-1], 3001)
    states = trajectory.state_at(times[::-1])[::-1]  # any order, repeats allowed
    assert len(calls) == 2
    assert np.array_equal(states, trajectory.state_at(times))


def test_default_raise_sweeps_through_the_post(
    default_scenario: Scenario, solution: AnalyticSolution
) -> None:
    """Reported, not fixed: the pendulum is still low as the cart passes the post."""
    assert solution.figures.min_clearance < 0.0
    post = default_scenario.obstacles.shapes()[0]
    length = default_scenario.model.rod_length
    trajectory = solution.trajectory
    fine = trajectory.state_at(np.linspace(trajectory.t[0], trajectory.t[-1], 40_001))
    distance = rod_distance(post, length, fine)  # between the nodes too, every 24 us
    assert np.min(distance) == pytest.approx(solution.figures.min_clearance, abs=1e-5)
    assert np.min(distance) < np.min(rod_distance(post, length, trajectory.states)) - 1e-5


def test_csv_round_trip(solution: AnalyticSolution) -> None:
    back = Trajectory.from_csv_text(solution.trajectory.to_csv())
    assert back.states == pytest.approx(solution.trajectory.states, abs=0)
    assert back.force == pytest.approx(solution.trajectory.force, abs=0)


# --- other scenarios ------------------------------------------------------------------------
def test_carry_clears_a_distant_post(default_scenario: Scenario) -> None:
    scenario = scenario_with(
        default_scenario,
        limits__rail=[-0.5, 9.0],
        task__goal__x=5.0,
        obstacles__items=[{"box": {"x": [1.5, 1.6], "y": [-1.0, -0.1]}, "name": "far post"}],
    )
    solution = analytic_trajectory(scenario)
    carry = solution.phase("carry")
    assert carry.end - carry.start > 0.1
    times = np.linspace(carry.start, carry.end, 400)
    states = solution.trajectory.state_at(times)
    post = scenario.obstacles.shapes()[0]
    distance = rod_distance(post, scenario.model.rod_length, states)
    assert np.min(distance) >= scenario.obstacles.clearance
    assert np.max(np.abs(states[:, 1] - solution.target_angle)) < 1e-6
    # at the end of the carry the whole rod is a clearance past the post
    x, theta = states[-1, :2]
    rod_left = min(x, x + scenario.model.rod_length * math.sin(theta))
    assert rod_left == pytest.approx(1.6 + scenario.obstacles.clearance, abs=1e-9)
    assert solution.figures.min_clearance >= scenario.obstacles.clearance


def test_without_obstacles_it_lands_at_the_goal(default_scenario: Scenario) -> None:
    scenario = scenario_with(
        default_scenario, limits__rail=[-0.5, 9.0], task__goal__x=5.0, obstacles__items=[]
    )
    solution = analytic_trajectory(scenario)
    assert solution.figures.final_state[0] == pytest.approx(5.0, abs=1e-7)
    assert solution.figures.min_clearance is None
    assert solution.phase("carry").end > solution.phase("carry").start


def test_goal_to_the_left_mirrors_the_raise(default_scenario: Scenario) -> None:
    scenario = scenario_with(default_scenario, task__start__x=0.35, task__goal__x=-0.35)
    solution = analytic_trajectory(scenario)
    default = analytic_trajectory(default_scenario)
    assert solution.target_angle == pytest.approx(2 * math.pi - default.target_angle)
    assert solution.raise_force == pytest.approx(-default.raise_force)
    assert solution.figures.x_min == pytest.approx(-default.figures.x_max, abs=1e-7)


def test_friction_lands_short_of_rest(default_scenario: Scenario) -> None:
    friction = {"cart_viscous": 0.5, "cart_coulomb": 0.3, "pendulum_viscous": 1e-3}
    scenario = scenario_with(default_scenario, model__friction=friction)
    solution = analytic_trajectory(scenario)
    raise_end = solution.trajectory.state_at(solution.phase("raise").end)[0]
    assert abs(raise_end[3]) < 1e-9  # the switch is still at rest in theta
    assert abs(raise_end[1] - solution.target_angle) > 1e-3  # but friction made it fall short


def test_solutions_are_kept_and_shared_read_only(default_scenario: Scenario) -> None:
    first = analytic_trajectory(default_scenario)
    assert analytic_trajectory(scenario_with(default_scenario, ocp__intervals=7)) is first
    with pytest.raises(ValueError, match="read-only"):
        first.trajectory.states[0, 0] = 1.0
    wider = analytic_trajectory(scenario_with(default_scenario, limits__force=99.0))
    assert wider is not first and wider.figures.within_force_limit
    assert np.array_equal(wider.trajectory.states, first.trajectory.states)
