"""Analytic versus optimal on the same scenario, and the summary.json body."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import pytest
from run_support import SUMMARY_KEYS

from cartpend_ocp.check.figures import compare, figures, objective_of
from cartpend_ocp.scenario.loading import load_scenario
from cartpend_ocp.seed.analytic import analytic_trajectory
from cartpend_ocp.seed.complete import complete_trajectory
from cartpend_ocp.solve.api import solve_scenario
from cartpend_ocp.solve.summary import analytic_block, summarise

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


@pytest.fixture(scope="module")
def wide():
    scenario = load_scenario(CONFIGS / "wide_limits.yaml")
    return scenario, solve_scenario(scenario), analytic_trajectory(scenario)


def test_optimum_no_worse_where_analytic_is_feasible(wide):
    scenario, solution, analytic = wide
    assert solution.status == "solved", solution.message
    side = compare(scenario, solution.trajectory, analytic.trajectory)
    assert side["analytic"]["feasible"], side["analytic"]["problems"]
    assert side["optimal"]["feasible"]
    assert side["optimal"]["objective"] <= side["analytic"]["objective"]
    assert side["optimal"]["objective"] == pytest.approx(solution.objective, rel=1e-9)


@pytest.mark.slow
def test_optimum_satisfies_every_limit_the_analytic_one_violates():
    scenario = load_scenario(CONFIGS / "obstacle_course.yaml")
    solution = solve_scenario(scenario)
    analytic = analytic_trajectory(scenario)
    side = compare(scenario, solution.trajectory, analytic.trajectory)
    violated = [k for k, v in side["analytic"]["violations"].items() if v > 1e-4]
    assert "rail" in violated
    for key in violated:
        assert side["optimal"]["violations"][key] <= 1e-4, key


def test_summary_is_json_with_contract_fields(wide):
    scenario, solution, analytic = wide
    body = summarise(scenario, solution, analytic)
    text = json.dumps(body, allow_nan=False)
    back = json.loads(text)
    assert set(back) >= SUMMARY_KEYS
    assert back["verification"]["max_defect"] == solution.verification.max_defect
    assert back["analytic"]["objective"] == pytest.approx(
        objective_of(scenario, analytic.trajectory)
    )


def test_summary_lists_the_analytic_phases(wide):
    scenario, solution, analytic = wide
    back = json.loads(json.dumps(summarise(scenario, solution, analytic), allow_nan=False))
    phases = back["analytic"]["phases"]
    assert [p["name"] for p in phases] == ["raise", "carry", "lower"]
    for stored, phase in zip(phases, analytic.trajectory.phases, strict=True):
        assert (stored["start"], stored["end"]) == (phase.start, phase.end)
    assert phases[0]["start"] == analytic.trajectory.t[0]
    assert phases[-1]["end"] == analytic.trajectory.t[-1]
    assert all(a["end"] == b["start"] for a, b in itertools.pairwise(phases))


def test_summary_of_a_failed_solve_has_nulls(wide):
    scenario, _, analytic = wide
    failed = solve_scenario(scenario, guess="/nonexistent.csv")
    body = summarise(scenario, failed, analytic)
    json.dumps(body, allow_nan=False)
    assert body["status"] == "failed" and body["objective"] is None


METHOD_KEYS = {"method", "status", "reason", "forces_from", "phase_forces", "carry_durations"}


def test_the_analytic_block_keeps_its_keys_and_says_which_method(wide):
    """Every key it had before ``analytic.method`` (the figures and the phases) is kept."""
    scenario, _, analytic = wide
    block = analytic_block(scenario, analytic)
    assert set(block) >= set(figures(scenario, analytic.trajectory)) | {"phases"} | METHOD_KEYS
    assert block["method"] == "seed" and block["status"] == "feasible" and block["feasible"]
    assert block["forces_from"] == "frictionless formula" and block["reason"] == ""
    assert block["objective"] == pytest.approx(objective_of(scenario, analytic.trajectory))


def test_without_a_trajectory_the_block_has_every_key_and_says_why(default_scenario):
    block = analytic_block(default_scenario, complete_trajectory(default_scenario))
    wide = load_scenario(CONFIGS / "wide_limits.yaml")
    seed = analytic_trajectory(wide)
    assert set(block) == set(analytic_block(wide, seed))
    assert block["status"] == "no_angle" and "no raise angle works" in block["reason"]
    assert block["feasible"] is False and block["problems"] == [] and block["phases"] == []
    numbers = set(figures(wide, seed.trajectory)) - {"feasible", "problems"}
    assert all(block[key] is None for key in numbers)
    json.dumps(block, allow_nan=False)


def test_the_verification_has_the_last_word_on_feasibility(default_scenario):
    """The seed's trajectory on the default course: infeasible, the reason from the method."""
    block = analytic_block(default_scenario, analytic_trajectory(default_scenario))
    assert block["status"] == "infeasible" and not block["feasible"]
    assert "leaves the rail" in block["reason"]
