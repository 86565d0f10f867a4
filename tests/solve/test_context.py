"""The solve context: one solve builds each structure's solver once, and keeps its budget."""

from __future__ import annotations

import time

import pytest
from conftest import CONFIGS

from cartpend_ocp.nlp.solvers import SolverCache
from cartpend_ocp.scenario.loading import load_scenario
from cartpend_ocp.solve.api import solve_scenario
from cartpend_ocp.solve.context import Budget


@pytest.fixture(scope="module")
def wall():
    """The infeasible wall on 20 intervals: every attempt fails, so all of them run."""
    scenario = load_scenario(CONFIGS / "hard" / "infeasible_wall.yaml")
    solver = {"max_iter": 40, "ipopt": {}, "time_budget": 60.0}  # the budget binds, not a cap
    return scenario.with_changes(ocp={"coarse_meshes": ()}, solver=solver)


def test_the_attempts_of_one_solve_build_each_solver_once(wall):
    cache = SolverCache()
    solution = solve_scenario(wall, cache=cache)
    real_mesh = [a for a in solution.attempts if a.name in ("analytic", "pumping", "linear")]
    assert len(real_mesh) == 3, "every warm start was tried on the real mesh"
    assert len(solution.attempts) > 4  # and the homotopy and the coarse-to-fine mesh
    assert cache.builds and set(cache.builds.values()) == {1}, cache.builds
    structures = {key[0] for key in cache.builds}
    assert len(cache.builds) == len(structures), "one option set per structure"


def test_a_second_solve_with_the_same_cache_builds_nothing(wall):
    cache = SolverCache()
    solve_scenario(wall.with_changes(solver={"max_iter": 5}), cache=cache, continuation=False)
    before = dict(cache.builds)
    moved = wall.with_changes(solver={"max_iter": 5}, model={"pendulum_mass": 0.25})
    solve_scenario(moved, cache=cache, continuation=False)
    assert dict(cache.builds) == before


def test_the_budget_stops_a_solve_in_the_middle(default_scenario):
    """A budget far below one attempt's time: the first attempt starts and is stopped at the
    budget, and nothing after it starts."""
    tight = default_scenario.with_changes(
        ocp={"intervals": 200, "coarse_meshes": ()}, solver={"time_budget": 0.2}
    )
    began = time.perf_counter()
    solution = solve_scenario(tight, cache=SolverCache())
    seconds = time.perf_counter() - began
    assert solution.status == "failed"
    assert [a.name for a in solution.attempts] == ["analytic"]
    assert "time budget" in solution.attempts[0].message
    assert seconds < 15  # the build and one verification, not 3000 iterations


def test_the_first_attempt_always_starts_and_later_ones_need_time():
    budget = Budget(total=0.0, per_attempt=5.0)
    assert not budget.exhausted
    deadline = budget.deadline()
    assert deadline <= time.perf_counter() + 1e-3  # no time at all for it
    assert budget.exhausted
    roomy = Budget(total=100.0, per_attempt=5.0)
    roomy.deadline()
    assert not roomy.exhausted
    assert roomy.deadline() - time.perf_counter() == pytest.approx(5.0, abs=0.1)
