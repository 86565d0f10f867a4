"""Tightening: the shortfalls, the loop with stand-ins, and a real re-plan from a plan."""

from __future__ import annotations

import numpy as np
import pytest

from cartpend_ocp.check.verification import DEFAULT_TOLERANCES
from cartpend_ocp.control.closed_loop import Runs
from cartpend_ocp.control.montecarlo import MonteCarlo, PlantSpec, Success
from cartpend_ocp.control.robust import replan, shortfalls, tighten, tightened
from cartpend_ocp.solve.result import Solution


def fake_mc(clearance: np.ndarray, low: np.ndarray, high: np.ndarray) -> MonteCarlo:
    count = clearance.size
    runs = Runs(
        final=np.zeros((count, 4)),
        clearance=clearance,
        rail_margins=np.column_stack([low, high]),
        peak_force=np.zeros(count),
        saturated=np.zeros(count),
    )
    return MonteCarlo(runs, None, np.zeros(4), Success(), 0, count, PlantSpec())


def test_shortfalls_are_taken_at_the_quantile_of_the_target():
    rng = np.random.default_rng(0)
    clearance = 0.002 + 0.001 * rng.standard_normal(1000)
    mc = fake_mc(clearance, np.full(1000, -0.003), np.full(1000, 0.01))
    raise_by, low_in, high_in = shortfalls(mc, 0.95, pad=0.0)
    assert raise_by == 0.0  # the 5 % quantile, 0.002 - 1.645e-3, is still clear
    assert low_in == pytest.approx(0.003)
    assert high_in == 0.0
    tight = fake_mc(clearance - 0.004, np.zeros(1000), np.zeros(1000))
    assert shortfalls(tight, 0.95, pad=1e-3)[0] == pytest.approx(
        -np.percentile(clearance - 0.004, 5) + 1e-3
    )


class Stand:
    """A planner whose runs go beyond the real rail's ends by 3 mm less the planned margin."""

    def evaluate(self, scenario, solution):
        inside = 0.5 - scenario.limits.rail[1]  # the planned margin
        rng = np.random.default_rng(1)
        excursion = 0.003 + 0.0005 * rng.standard_normal(200) - inside
        return fake_mc(np.full(200, 0.01), -excursion, -excursion)

    def plan(self, changed, previous):
        return previous


def test_tighten_pulls_the_rail_in_until_the_target(course):
    scenario, solution = course
    stand = Stand()
    result = tighten(scenario, solution, stand.evaluate, plan=stand.plan, target=0.95)
    rates = [r.success_rate for r in result.rounds]
    assert result.reached and rates[-1] >= 0.95 and rates[0] < 0.05
    assert len(result.rounds) == 2  # one re-plan: the shortfall plus the pad suffices here
    assert result.scenario.limits.rail[1] < 0.5 - 0.003
    assert result.scenario.obstacles.clearance == scenario.obstacles.clearance


def test_tighten_stops_after_its_rounds_and_at_a_failed_plan(course):
    scenario, solution = course
    never = lambda s, p: fake_mc(np.full(10, -0.01), np.zeros(10), np.zeros(10))  # noqa: E731
    result = tighten(scenario, solution, never, plan=lambda c, p: p, rounds=2)
    assert not result.reached and len(result.rounds) == 3
    assert result.rounds[-1].clearance > result.rounds[0].clearance
    failed = Solution("failed", "no")
    result = tighten(scenario, solution, never, plan=lambda c, p: failed)
    assert [r.status for r in result.rounds] == ["solved", "failed"]
    assert result.solution is solution  # the last plan evaluated
    with pytest.raises(ValueError, match="not verified"):
        tighten(scenario, failed, never)


def test_a_replan_from_a_plan_without_its_iterate_uses_its_mesh_and_meets_the_margins(course):
    scenario, solution = course
    changed = tightened(scenario, (0.002, 0.003, 0.004))
    assert changed.limits.rail == pytest.approx((-0.497, 0.496))
    plan_only = Solution("solved", "", trajectory=solution.trajectory)
    again = replan(changed, plan_only)
    assert again.solved and again.warm_start == "previous plan"
    tolerances = DEFAULT_TOLERANCES  # what the verification allows between the nodes
    assert again.verification.rail_margin >= -tolerances.rail
    assert again.verification.min_clearance >= 0.022 - tolerances.clearance
    assert np.min(again.trajectory.states[:, 0]) >= -0.497 - 1e-9  # at the nodes: bounds
    assert np.max(again.trajectory.states[:, 0]) <= 0.496 + 1e-9
