"""Solves of the shipped scenarios, checked by the independent verification."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from cartpend_ocp.nlp.transcription import separating_lines
from cartpend_ocp.scenario.loading import load_scenario, parse_scenario
from cartpend_ocp.solve.api import solve_scenario

CONFIGS = Path(__file__).resolve().parents[2] / "configs"

KELLY_OPTIMUM = 58.81
"""N^2 s: Kelly's cart-pole swing-up (SIAM Review 59(4), 2017, sec. 6) with the force held
constant per interval, the value an independent Hermite-Simpson transcription converges to
(59.13, 58.89, 58.83, 58.81 at N = 50, 100, 200, 400, Radau and Legendre alike)."""


def _with_mesh(scenario, intervals, degree=3):
    return scenario.with_changes(ocp={"intervals": intervals, "degree": degree})


@pytest.fixture(scope="module")
def kelly():
    return load_scenario(CONFIGS / "kelly_swingup.yaml")


@pytest.fixture(scope="module")
def kelly_solutions(kelly):
    meshes = (25, 50, 100)  # uniform meshes as transcribed: no refinement, no fallbacks
    return {
        n: solve_scenario(_with_mesh(kelly, n), guess="linear", continuation=False) for n in meshes
    }


def test_kelly_reaches_published_optimum(kelly_solutions):
    solution = kelly_solutions[100]
    assert solution.status == "solved", solution.message
    assert solution.objective == pytest.approx(KELLY_OPTIMUM, rel=0.01)
    assert solution.verification.max_defect < 1e-6
    final = solution.trajectory.final
    np.testing.assert_allclose(final, [1.0, 0.0, 0.0, 0.0], atol=1e-6)


def test_kelly_objective_converges_from_above(kelly_solutions):
    objectives = [kelly_solutions[n].objective for n in (25, 50, 100)]
    assert objectives[0] > objectives[1] > objectives[2] > KELLY_OPTIMUM - 0.05


def test_defect_falls_at_the_order_of_radau(kelly_solutions):
    """Radau IIA with d = 3 has local error O(h^6); the observed order must be well above 4."""
    n = np.array([25, 50, 100])
    defects = np.array([kelly_solutions[k].verification.max_defect for k in n])
    order = -np.polyfit(np.log(n), np.log(defects), 1)[0]
    assert order > 4.5, defects
    assert np.all(np.diff(np.log(defects)) / np.log(2) < -3.5)


def test_legendre_agrees_with_radau_on_kelly(kelly):
    legendre = kelly.with_changes(ocp={"intervals": 50, "collocation": "legendre"})
    solution = solve_scenario(legendre, guess="linear")
    assert solution.status == "solved", solution.message
    assert solution.objective == pytest.approx(59.13, abs=0.02)


@pytest.mark.slow
def test_default_course_from_analytic_warm_start():
    scenario = load_scenario(CONFIGS / "obstacle_course.yaml")
    assert (scenario.ocp.intervals, scenario.ocp.degree) == (100, 4)
    solution = solve_scenario(scenario, guess="analytic")
    assert solution.status == "solved", solution.message
    check = solution.verification
    assert check.max_defect < 1e-5
    assert check.rail_margin > -1e-4
    assert check.min_clearance >= scenario.obstacles.clearance - 1e-4
    nodes = solution.trajectory.states
    rail = scenario.limits.rail
    assert np.all(nodes[:, 0] >= rail[0] - 1e-9) and np.all(nodes[:, 0] <= rail[1] + 1e-9)
    np.testing.assert_allclose(nodes[-1], [0.35, np.pi, 0.0, 0.0], atol=1e-6)
    assert solution.iterations > 0 and solution.stats["return_status"] == "Solve_Succeeded"
    assert "EXIT: Optimal Solution Found" in solution.log


def test_dual_box_form_solves_the_default_course():
    """The dual form reaches a verified trajectory clear of the box, in fewer iterations
    (one solve on the scenario's mesh each, no coarse meshes first)."""
    scenario = load_scenario(CONFIGS / "obstacle_course.yaml")
    scenario = scenario.with_changes(ocp={"coarse_meshes": ()})
    line = solve_scenario(scenario, guess="analytic", continuation=False)
    dual = scenario.with_changes(ocp={"separation": "dual"})
    solution = solve_scenario(dual, guess="analytic", continuation=False)
    assert solution.status == "solved", solution.message
    check = solution.verification
    assert check.min_clearance >= scenario.obstacles.clearance - 1e-4
    assert solution.iterations < line.iterations  # 67 and 76 on this machine


def test_collocation_points_respect_rail_exactly():
    """Ipopt's bound relaxation must not leave the cart outside the rail at any point."""
    scenario = load_scenario(CONFIGS / "obstacle_course.yaml")
    solution = solve_scenario(_with_mesh(scenario, 40), guess="analytic")
    assert solution.iterations > 0
    rail = scenario.limits.rail
    states = solution.trajectory.states
    assert states[:, 0].min() >= rail[0] - 1e-9 and states[:, 0].max() <= rail[1] + 1e-9


def test_unclearable_course_is_not_solved():
    data = yaml.safe_load((CONFIGS / "obstacle_course.yaml").read_text())
    data["obstacles"]["items"] = [{"box": {"x": [-0.05, 0.05], "y": [-1.0, -0.01]}}]
    data["ocp"]["intervals"] = 30
    data["solver"]["ipopt"] = {"max_wall_time": 30.0}
    solution = solve_scenario(parse_scenario(data), guess="analytic")
    assert solution.status != "solved"
    assert solution.message


def test_missing_csv_warm_start_fails_cleanly(kelly):
    solution = solve_scenario(kelly, guess="/nonexistent/trajectory.csv")
    assert solution.status == "failed"
    assert "no such file" in solution.message


def test_previous_run_csv_warm_start(kelly, kelly_solutions, tmp_path):
    path = tmp_path / "trajectory.csv"
    kelly_solutions[50].trajectory.write_csv(path)
    solution = solve_scenario(_with_mesh(kelly, 50), guess=str(path))
    assert solution.status == "solved"
    assert solution.iterations <= kelly_solutions[50].iterations
    assert solution.objective == pytest.approx(kelly_solutions[50].objective, rel=1e-6)


def test_separating_lines_certify_the_distance():
    """A line found from the geometry bounds the exact rod distance from below."""
    scenario = load_scenario(CONFIGS / "obstacle_course.yaml")
    from cartpend_ocp.physics.obstacles import rod_distance

    rng = np.random.default_rng(1)
    states = np.column_stack(
        [rng.uniform(-0.5, 0.5, 50), rng.uniform(0, 2 * np.pi, 50), np.zeros(50), np.zeros(50)]
    )
    shapes = scenario.obstacles.shapes()
    lines = separating_lines(shapes, scenario.model.rod_length, states[:, None, :])
    for j, obstacle in enumerate(shapes):
        exact = rod_distance(obstacle, scenario.model.rod_length, states)
        a, b = lines[3 * j : 3 * j + 2], lines[3 * j + 2]
        x, th = states[:, 0], states[:, 1]
        l = scenario.model.rod_length
        rod = np.maximum(a[0] * x, a[0] * (x + l * np.sin(th)) + a[1] * l * np.cos(th))
        gap = 2 * (b - rod)
        clear = exact > 0
        assert np.all(gap[clear] <= exact[clear] + 1e-12)
        assert np.all(gap[clear] >= exact[clear] - 0.01)


def test_a_replan_from_a_neighbour_is_short_and_reaches_the_fresh_optimum(kelly, kelly_solutions):
    base = kelly_solutions[50]
    model = kelly.model.model_copy(update={"pendulum_mass": kelly.model.pendulum_mass * 1.05})
    changed = _with_mesh(kelly.model_copy(update={"model": model}), 50)
    fresh = solve_scenario(changed, guess="linear", continuation=False)
    replans = {c: solve_scenario(changed, neighbour=base, continuation=c) for c in (True, False)}
    for replan in replans.values():
        assert replan.solved and replan.warm_start == "neighbour"
        assert replan.iterations <= 8 < fresh.iterations
        assert replan.objective == pytest.approx(fresh.objective, rel=1e-6)
    assert [a.name for a in replans[True].attempts] == ["neighbour"]  # no other attempt needed


def test_a_neighbour_of_another_mesh_gives_way_to_the_own_warm_start(kelly, kelly_solutions):
    other = _with_mesh(kelly, 40)
    alone = solve_scenario(other, neighbour=kelly_solutions[50], continuation=False)
    assert alone.status == "failed" and "has 855 variables, the NLP" in alone.message
    replan = solve_scenario(other, neighbour=kelly_solutions[50])
    assert replan.solved and replan.warm_start != "neighbour"
    assert replan.attempts[0].name == "neighbour" and replan.attempts[0].status == "failed"
