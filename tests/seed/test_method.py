"""``analytic.method: seed | complete``: the choice, the seed's three phases unchanged, the
facts each method gives ``summary.json``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import CONFIGS

from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.errors import ScenarioError
from cartpend_ocp.scenario.loading import load_scenario, parse_scenario
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.seed.analytic import AnalyticSolution, analytic_trajectory
from cartpend_ocp.seed.complete import CompleteSolution
from cartpend_ocp.seed.method import NoSeedTrajectory, analytic_solution, describe

REFERENCE = Path(__file__).resolve().parent / "reference"
"""The seed's trajectories as main computed them before the completed method was added
(commit 8a63939: ``analytic_trajectory(scenario).trajectory.to_csv()``, and its facts)."""
FRICTION = {
    "cart_viscous": 0.8,
    "cart_coulomb": 0.3,
    "pendulum_viscous": 2e-3,
    "pendulum_coulomb": 1e-3,
}
KEYS = [
    "method",
    "status",
    "reason",
    "forces_from",
    "target_angle",
    "mirror_angle",
    "phase_forces",
    "carry_durations",
    "blocked_by",
]


def with_analytic(scenario: Scenario, **analytic) -> Scenario:
    data = scenario.to_dict()
    data["analytic"].update(analytic)
    return parse_scenario(data)


def reference_scenario(name: str) -> Scenario:
    if name != "obstacle_course_friction":
        return load_scenario(CONFIGS / f"{name}.yaml")
    data = load_scenario(CONFIGS / "obstacle_course.yaml").to_dict()
    data["name"] = "obstacle-course-friction"
    data["model"]["friction"].update(FRICTION)
    return parse_scenario(data)


def test_the_default_method_is_complete(default_scenario: Scenario) -> None:
    assert default_scenario.analytic.method == "complete"
    assert isinstance(analytic_solution(default_scenario), CompleteSolution)
    seed = with_analytic(default_scenario, method="seed")
    assert isinstance(analytic_solution(seed), AnalyticSolution)
    assert isinstance(analytic_solution(seed, "complete"), CompleteSolution)


def test_an_unknown_method_is_refused_with_its_key(default_scenario: Scenario) -> None:
    data = default_scenario.to_dict()
    data["analytic"]["method"] = "best"
    with pytest.raises(ScenarioError) as refused:
        parse_scenario(data)
    assert len(refused.value.problems) == 1
    assert refused.value.problems[0].startswith("analytic.method:")
    with pytest.raises(ValueError, match="'best' is not one of seed, complete"):
        analytic_solution(default_scenario, "best")


@pytest.mark.parametrize(
    "name",
    ["obstacle_course", "wide_limits", "kelly_swingup", "no_obstacles", "obstacle_course_friction"],
)
def test_the_seed_method_is_mains_three_phases(name: str) -> None:
    """Bit for bit (to 1e-12) what main's ``analytic_trajectory`` gave: the frictionless F1
    with friction too (``forces_from: frictionless formula``)."""
    scenario = with_analytic(reference_scenario(name), method="seed")
    seed = analytic_solution(scenario)
    assert seed is analytic_trajectory(scenario)
    reference = Trajectory.read_csv(REFERENCE / f"seed_{name}.csv")
    trajectory = seed.trajectory
    assert trajectory.t.shape == reference.t.shape
    assert np.max(np.abs(trajectory.t - reference.t)) <= 1e-12
    assert np.max(np.abs(trajectory.states - reference.states)) <= 1e-12
    assert np.max(np.abs(trajectory.force - reference.force)) <= 1e-12
    facts = json.loads((REFERENCE / f"seed_{name}.json").read_text())
    assert seed.target_angle == facts["target_angle"]
    assert seed.raise_force == facts["raise_force"]
    assert [[p.name, p.start, p.end] for p in trajectory.phases] == facts["phases"]
    assert describe(seed)["forces_from"] == "frictionless formula"


def test_the_seed_block_says_it_does_not_stop(default_scenario: Scenario) -> None:
    body = describe(analytic_solution(default_scenario, "seed"))
    assert list(body) == KEYS and body["method"] == "seed"
    assert body["status"] == "infeasible" and "leaves the rail" in body["reason"]
    assert list(body["phase_forces"]) == ["raise", "carry", "lower"]
    json.dumps(body)


def test_where_the_seed_has_no_force_it_says_so(default_scenario: Scenario) -> None:
    scenario = with_analytic(default_scenario, method="seed", target_angle=0.0)
    solution = analytic_solution(scenario)
    assert isinstance(solution, NoSeedTrajectory) and solution.trajectory is None
    body = describe(solution)
    assert body["status"] == "not_applicable" and "sines are equal" in body["reason"]


def test_the_complete_block_without_a_trajectory(default_scenario: Scenario) -> None:
    body = describe(analytic_solution(default_scenario))
    assert list(body) == KEYS
    assert body["status"] == "no_angle" and body["reason"] and body["phase_forces"] is None
    assert {"rail", "force", "clearance", "distance"} <= set(body["blocked_by"])
    json.dumps(body)


def test_the_not_applicable_block() -> None:
    body = describe(analytic_solution(load_scenario(CONFIGS / "kelly_swingup.yaml")))
    assert body["status"] == "not_applicable" and "swing-up" in body["reason"]
    assert body["forces_from"] is None and body["blocked_by"] == {}
