"""Hard scenarios: the straight-line guess alone fails, the continuation solves them."""

from __future__ import annotations

from pathlib import Path

import pytest

from cartpend_ocp.scenario.loading import load_scenario
from cartpend_ocp.solve.api import solve_scenario
from cartpend_ocp.solve.continuation import scaled_obstacles

HARD = Path(__file__).resolve().parents[2] / "configs" / "hard"
CASES = ("obstacle_at_start", "narrow_window", "tight_force")


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES)
def test_hard_scenario_fails_alone_and_is_solved_by_continuation(case):
    scenario = load_scenario(HARD / f"{case}.yaml")
    alone = solve_scenario(scenario, guess="linear", continuation=False)
    assert alone.status != "solved"
    solution = solve_scenario(scenario, guess="linear")
    assert solution.status == "solved", solution.message
    check = solution.verification
    assert check.passed and check.max_defect < 1e-4
    assert check.min_clearance >= scenario.obstacles.clearance - 1e-4
    assert len(solution.attempts) >= 2 and solution.attempts[0].status != "solved"
    assert solution.attempts[-1].status == "solved"
    assert sum(a.seconds for a in solution.attempts) < scenario.solver.time_budget


def test_homotopy_scales_obstacles_about_their_centres(default_scenario):
    half = scaled_obstacles(default_scenario, 0.5)
    box, circle = half.obstacles.shapes()
    assert box.x == pytest.approx((-0.055, -0.005)) and box.y == pytest.approx((-0.775, -0.325))
    assert circle.radius == pytest.approx(0.025) and circle.center == (0.25, 0.2)
    assert half.obstacles.clearance == pytest.approx(0.01)
    assert default_scenario.obstacles.shapes()[0].x == (-0.08, 0.02)


def test_a_neighbours_iterate_is_tried_first_and_given_up_for_the_own_warm_start():
    from run_support import small

    from cartpend_ocp.scenario.loading import parse_scenario
    from cartpend_ocp.solve.context import SolveContext
    from cartpend_ocp.solve.continuation import solve_with_continuation
    from cartpend_ocp.solve.result import Iterate

    first = parse_scenario(small(name="first"))
    second = parse_scenario(small(name="second", model={**small()["model"], "pendulum_mass": 0.21}))
    own = solve_with_continuation(second, None, SolveContext.start(second))
    source = solve_with_continuation(first, None, SolveContext.start(first))
    chained = solve_with_continuation(
        second, None, SolveContext.start(second), neighbour=source.iterate
    )
    assert chained.solved and chained.warm_start == "neighbour"
    assert [a.name for a in chained.attempts] == ["neighbour"]
    assert chained.iterations < own.iterations
    assert chained.objective == pytest.approx(own.objective, rel=1e-6)
    other = Iterate(source.iterate.x[:-1], source.iterate.lam_x[:-1], source.iterate.lam_g)
    fallen = solve_with_continuation(
        second, None, SolveContext.start(second), neighbour=other
    )  # not of this structure
    assert fallen.solved and fallen.warm_start == "linear"
    assert [(a.name, a.status) for a in fallen.attempts] == [
        ("neighbour", "failed"),
        ("linear", "solved"),
    ]
    assert "variables" in fallen.attempts[0].message
