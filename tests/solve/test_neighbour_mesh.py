"""A re-plan from a neighbour whose solve was refined runs on the neighbour's mesh."""

from __future__ import annotations

import numpy as np
from run_support import small

from cartpend_ocp.scenario.loading import parse_scenario
from cartpend_ocp.solve.api import solve_scenario
from cartpend_ocp.solve.context import SolveContext
from cartpend_ocp.solve.refine import refined_structure, split
from cartpend_ocp.solve.single import neighbour_structure, solve_problem


def refined_solution(scenario):
    """``scenario`` solved on its uniform mesh with every third interval halved."""
    base = solve_scenario(scenario, continuation=False)
    marked = np.arange(scenario.ocp.intervals) % 3 == 0
    fractions = split(np.asarray(base.fractions), marked)
    context = SolveContext.start(scenario)
    problem = context.cache.problem(refined_structure(scenario, fractions))
    return solve_problem(problem, scenario, base.trajectory, "refined", context)


def test_a_refined_neighbour_warm_starts_on_its_own_mesh():
    scenario = parse_scenario(small())
    refined = refined_solution(scenario)
    assert refined.solved and len(refined.fractions) == 27
    heavier = {**small()["model"], "pendulum_mass": 0.21}
    changed = parse_scenario(small(model=heavier))
    for neighbour in (refined, refined.iterate):
        replan = solve_scenario(changed, neighbour=neighbour, continuation=False)
        assert replan.solved and replan.warm_start == "neighbour", replan.message
        np.testing.assert_allclose(replan.fractions, refined.fractions, rtol=0, atol=1e-15)
    context = SolveContext.start(changed)
    problem = context.cache.problem(refined_structure(changed, np.asarray(refined.fractions)))
    cold = solve_problem(problem, changed, refined.trajectory, "previous", context)
    assert cold.solved and replan.iterations < cold.iterations
    np.testing.assert_allclose(replan.objective, cold.objective, rtol=1e-6)


def test_a_mesh_that_does_not_refine_the_scenarios_is_not_taken():
    scenario = parse_scenario(small())  # 20 intervals
    own = neighbour_structure(scenario, ())
    assert own.intervals == 20 and not own.fractions
    assert neighbour_structure(scenario, np.full(25, 1 / 25)) == own  # another uniform mesh
    finer = split(np.full(20, 1 / 20), np.arange(20) < 2)
    assert neighbour_structure(scenario, finer).intervals == 22
    coarser = np.full(10, 1 / 10)
    assert neighbour_structure(scenario, coarser) == own
