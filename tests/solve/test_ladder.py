"""Mesh sequencing: which coarse meshes, what each solve starts from, what is reported."""

from __future__ import annotations

import pytest
from conftest import CONFIGS

import cartpend_ocp.solve.ladder as ladder
from cartpend_ocp.scenario.loading import load_scenario
from cartpend_ocp.solve.api import solve_scenario
from cartpend_ocp.solve.context import SolveContext
from cartpend_ocp.solve.guess import make_guess
from cartpend_ocp.solve.ladder import (
    COARSE_TOL,
    FINER_MU_INIT,
    coarse_meshes,
    on_mesh,
    solve_on_ladder,
)
from cartpend_ocp.solve.single import converged


@pytest.fixture(scope="module")
def kelly():
    return load_scenario(CONFIGS / "kelly_swingup.yaml").with_changes(ocp={"intervals": 40})


@pytest.mark.parametrize(
    ("intervals", "expected"),
    [(100, (50,)), (99, (50,)), (98, ()), (60, ()), (400, (50, 100, 200)), (300, (75, 150))],
)
def test_automatic_meshes_halve_down_to_the_coarsest(default_scenario, intervals, expected):
    scenario = default_scenario.with_changes(ocp={"intervals": intervals})
    assert coarse_meshes(scenario) == expected


def test_no_automatic_meshes_without_obstacles(kelly):
    assert coarse_meshes(kelly.with_changes(ocp={"intervals": 400})) == ()


def test_no_automatic_meshes_from_a_trajectory(default_scenario, tmp_path):
    """A trajectory given as the warm start is meant for the real mesh."""
    trajectory = make_guess(default_scenario, "linear")
    assert coarse_meshes(default_scenario, trajectory) == ()
    assert coarse_meshes(default_scenario, "pumping") == (50,)
    path = tmp_path / "trajectory.csv"
    trajectory.write_csv(path)
    from_file = default_scenario.with_changes(ocp={"warm_start": str(path)})
    assert coarse_meshes(from_file) == ()
    listed = from_file.with_changes(ocp={"coarse_meshes": (50,)})
    assert coarse_meshes(listed, trajectory) == (50,)  # a list is always used


def test_listed_meshes_are_used_as_given(default_scenario):
    assert coarse_meshes(default_scenario.with_changes(ocp={"coarse_meshes": (20, 40)})) == (
        20,
        40,
    )
    assert coarse_meshes(default_scenario.with_changes(ocp={"coarse_meshes": ()})) == ()


def test_rung_settings_keep_the_users_own(default_scenario):
    coarse = on_mesh(default_scenario, 50, coarse=True, from_coarser=False)
    assert coarse.ocp.intervals == 50 and coarse.solver.tol == COARSE_TOL
    assert "mu_init" not in coarse.solver.ipopt
    finer = on_mesh(default_scenario, 100, coarse=False, from_coarser=True)
    assert finer.solver.tol == default_scenario.solver.tol
    assert finer.solver.ipopt["mu_init"] == FINER_MU_INIT
    own = default_scenario.with_changes(solver={"ipopt": {"mu_init": 0.05}, "tol": 1e-3})
    finer = on_mesh(own, 100, coarse=True, from_coarser=True)
    assert finer.solver.ipopt["mu_init"] == 0.05 and finer.solver.tol == 1e-3


def test_each_mesh_starts_from_the_last_solution(kelly, monkeypatch):
    seen = []
    real = ladder.solve_problem

    def recording(problem, scenario, start, *args, **kwargs):
        solution = real(problem, scenario, start, *args, **kwargs)
        seen.append((scenario, start, solution))
        return solution

    monkeypatch.setattr(ladder, "solve_problem", recording)
    scenario = kelly.with_changes(ocp={"coarse_meshes": (10, 20)})
    solution = solve_scenario(scenario, continuation=False)
    assert [s.ocp.intervals for s, _, _ in seen] == [10, 20, 40]
    assert seen[1][1] is seen[0][2].trajectory and seen[2][1] is seen[1][2].trajectory
    mu_inits = [s.solver.ipopt.get("mu_init") for s, _, _ in seen]
    assert mu_inits == [None, FINER_MU_INIT, FINER_MU_INIT]
    assert solution.iterations == sum(r.iterations for _, _, r in seen)
    assert solution.solve_seconds == pytest.approx(sum(r.solve_seconds for _, _, r in seen))
    names = [a.name for a in solution.attempts]
    assert names == ["linear on N=10", "linear on N=20", "linear via N=10,20"]
    assert [a.iterations for a in solution.attempts] == [r.iterations for _, _, r in seen]
    headers = [line for line in solution.log.splitlines() if line.startswith("=== ")]
    assert headers == ["=== linear on N=10 ===", "=== linear on N=20 ===", "=== linear on N=40 ==="]
    assert solution.log.count("EXIT: Optimal Solution Found") == 3  # every mesh's Ipopt output


def test_the_ladder_reaches_the_direct_optimum(kelly):
    """Kelly's swing-up has one optimum: by way of coarse meshes or not, the same one."""
    direct = solve_scenario(kelly.with_changes(ocp={"coarse_meshes": ()}), continuation=False)
    climbed = solve_scenario(kelly.with_changes(ocp={"coarse_meshes": (20,)}), continuation=False)
    assert direct.solved and climbed.solved
    assert climbed.objective == pytest.approx(direct.objective, rel=1e-7)
    fine = climbed.attempts[-1]
    assert fine.iterations < direct.iterations  # it started next to the optimum


def test_a_coarse_mesh_that_fails_leaves_the_warm_start_to_the_fine(kelly):
    scenario = kelly.with_changes(ocp={"coarse_meshes": (20,)}, solver={"max_iter": 3})
    context = SolveContext.start(scenario)
    climb = solve_on_ladder(scenario, make_guess(scenario), "linear", context)
    (rung,) = climb.rungs
    assert not converged(rung.solution) and not climb.climbed
    assert [a.name for a in climb.attempts()] == ["linear on N=20", "linear"]
    assert climb.attempts()[0].status == "max_iter"


def test_the_default_course_goes_by_way_of_n_50(default_scenario):
    solution = solve_scenario(default_scenario, continuation=False)
    assert solution.solved, solution.message
    assert [a.name for a in solution.attempts] == ["analytic on N=50", "analytic via N=50"]
    assert solution.attempts[0].status == "converged"
    assert solution.verification.min_clearance >= default_scenario.obstacles.clearance - 1e-4
