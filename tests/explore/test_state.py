"""The explorer's step on Kelly's swing-up (fast): re-plans from the previous plan, checked
by an independent verification; a refused number and a failed re-plan keep the last good
plan and say why; changing numbers builds no solver twice."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CONFIGS

from cartpend_ocp.check.verification import verify
from cartpend_ocp.explore import (
    REFUSED,
    ExploreSettings,
    builds,
    rebuilt,
    replan,
    start,
    status_lines,
    with_settings,
)
from cartpend_ocp.explore.figures import geometry_figure, png, series_figure
from cartpend_ocp.explore.funnel import funnel_of
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.loading import load_scenario


@pytest.fixture(scope="module")
def kelly():
    return load_scenario(CONFIGS / "kelly_swingup.yaml")


@pytest.fixture(scope="module")
def first(kelly):
    return start(kelly, ExploreSettings(time_budget=4.0))


def test_the_first_plan_is_verified_and_the_analytic_one_says_why_not(first):
    assert first.last.verified and first.plan is first.last.solution
    assert first.planned is first.scenario and not first.stale
    assert first.plan.objective == pytest.approx(58.89, abs=0.05)  # Kelly's N = 100 optimum
    # the completed method ends hanging at rest; Kelly's goal is upright: no trajectory
    assert first.analytic.method == "complete" and first.analytic.trajectory is None
    lines = status_lines(first)
    assert lines[0].startswith("planned in") and "verified, objective 58.89" in lines[0]
    assert lines[1].startswith("analytic (complete): not_applicable, none: task.goal.theta")


def test_a_heavier_pendulum_is_re_planned_from_the_previous_plan(first):
    state = replan(first, {"model.pendulum_mass": 0.33})
    step = state.last
    assert step.verified and step.solution.warm_start == "neighbour"
    assert step.solution.iterations <= 15  # a few iterations from the neighbour, not a solve
    assert state.scenario.model.pendulum_mass == 0.33 and state.plan is step.solution
    check = verify(state.scenario, state.plan.trajectory)  # re-simulated, independently
    assert check.passed
    assert state.plan.objective > first.plan.objective  # more mass to swing up: more effort
    assert not state.stale and first.scenario.model.pendulum_mass == 0.3  # first unchanged


def test_numbers_no_scenario_can_have_are_refused_before_solving(first):
    state = replan(first, {"model.rod_length": -0.1, "limits.force": 25.0})
    step = state.last
    assert step.status == REFUSED and step.solution is None and step.builds == 0
    assert step.diagnosis and step.diagnosis[0].startswith("model.rod_length")
    assert state.scenario is first.scenario and state.plan is first.plan
    assert status_lines(state)[0].startswith("model.rod_length = -0.1, limits.force = 25 refused")


def test_a_failed_re_plan_keeps_the_last_good_plan_and_says_why(first):
    # 2 N cannot swing the pole up in 2 s (the optimum peaks at 14 N)
    state = replan(first, {"limits.force": 2.0})
    step = state.last
    assert not step.verified and step.explained
    assert state.plan is first.plan and state.planned is first.scenario and state.stale
    assert state.scenario.limits.force == 2.0
    assert step.status == "infeasible"
    assert any("the force limit (2 N) is saturated" in line for line in step.diagnosis)
    assert step.seconds < 4.0 + 2.0  # within the re-plan's budget (and its last attempt)
    lines = status_lines(state)
    assert "not verified" in lines[0]
    assert "on screen: the last verified plan" in lines[1]
    assert "made for limits.force 20 (now 2)" in lines[1]
    assert "made for other numbers" in geometry_figure(state).get_suptitle()
    back = replan(state, {"limits.force": 20.0})  # from the last good plan again
    assert back.last.verified and back.last.solution.warm_start == "neighbour"
    assert back.plan.objective == pytest.approx(first.plan.objective, rel=1e-6)


def test_changing_numbers_never_builds_a_solver_twice(kelly):
    state = start(kelly, ExploreSettings(time_budget=4.0))
    first_builds = builds(state.cache)
    changes = [
        {"model.pendulum_mass": 0.32}, {"model.cart_mass": 1.1}, {"model.rod_length": 0.52},
        {"limits.force": 18.0}, {"limits.rail.right": 1.6}, {"limits.rail.left": -0.5},
        {"model.pendulum_mass": 0.3, "model.cart_mass": 1.0, "model.rod_length": 0.5},
    ]  # fmt: skip
    for change in changes:
        state = replan(state, change)
        assert state.last.verified, (change, state.last.diagnosis)
    steps = state.steps[1:]
    assert steps[0].builds == 1  # the solver that starts from a primal-dual point, once
    assert all(step.builds == 0 for step in steps[1:])
    assert builds(state.cache) == first_builds + 1 and rebuilt(state.cache) == 0
    assert max(state.cache.builds.values()) == 1


def test_the_funnel_of_each_new_plan(first):
    state = with_settings(first, funnel_runs=3)
    funnel = state.funnel
    assert funnel.mc is not None and funnel.mc.closed.final.shape == (3, 4)
    assert funnel.mc.open is None  # closed loop only
    assert 0.0 <= funnel.rate <= 1.0
    assert funnel.table.period == pytest.approx(1 / state.scenario.tracking.rate)
    # the runs start at the plan's start and the controller holds the plan's goal at the end
    assert np.allclose(funnel.mc.closed.states[:, 0], state.plan.trajectory.initial)
    assert "closed loop on the plant: " in status_lines(state)[-1]
    moved = replan(state, {"model.pendulum_mass": 0.31})
    assert moved.funnel is not funnel and moved.funnel.runs == 3  # a new plan, a new funnel
    failed = replan(with_settings(moved, time_budget=1.0), {"limits.force": 2.0})
    assert failed.funnel is moved.funnel  # the plan kept, its funnel kept
    assert with_settings(failed, funnel_runs=0).funnel is None


def test_a_plan_the_controller_cannot_hold_has_a_funnel_that_says_so(kelly):
    t = np.linspace(0.0, 1.0, 11)
    moving = np.column_stack([t, np.zeros_like(t), np.ones_like(t), np.zeros_like(t)])
    funnel = funnel_of(kelly, Trajectory(t, moving, np.zeros_like(t)), runs=2)
    assert funnel.mc is None and funnel.reason.startswith("no controller for this plan")
    assert np.isnan(funnel.rate)


def test_the_analytic_trajectory_follows_analytic_method(kelly):
    seed = kelly.with_changes(analytic={"method": "seed"})
    state = start(seed, ExploreSettings(time_budget=4.0))
    assert state.analytic.trajectory is None or state.analytic.trajectory.label == "analytic"
    lines = status_lines(state)
    assert lines[1].startswith("analytic (seed): ")
    figure = series_figure(state)
    assert png(figure)[:8] == b"\x89PNG\r\n\x1a\n"
