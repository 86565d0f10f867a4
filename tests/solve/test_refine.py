"""Refinement: a uniform mesh failing the dense check, split where it fails, then verified."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cartpend_ocp.scenario.loading import load_scenario
from cartpend_ocp.solve.api import solve_scenario
from cartpend_ocp.solve.refine import split
from cartpend_ocp.solve.summary import summarise

HARD = Path(__file__).resolve().parents[2] / "configs" / "hard"


def test_split_halves_marked_intervals():
    out = split(np.full(4, 0.25), np.array([False, True, False, True]))
    np.testing.assert_allclose(out, [0.25, 0.125, 0.125, 0.25, 0.125, 0.125])


@pytest.mark.slow
def test_refinement_passes_where_the_uniform_mesh_fails():
    scenario = load_scenario(HARD / "narrow_window.yaml")
    uniform = solve_scenario(scenario, guess="linear", continuation=False)
    assert uniform.stats["return_status"] == "Solve_Succeeded"
    assert not uniform.verification.passed  # converged, but not clear between the nodes
    solution = solve_scenario(scenario, guess="linear")
    assert solution.status == "solved" and solution.verification.passed
    assert "refinement" in solution.attempts[-1].name
    fractions = np.asarray(solution.fractions)
    assert fractions.size > scenario.ocp.intervals
    assert fractions.sum() == pytest.approx(1.0) and np.ptp(fractions) > 0
    mesh = summarise(scenario, solution, None)["mesh"]
    assert not mesh["uniform"] and mesh["intervals"] == fractions.size
    assert sum(mesh["interval_lengths"]) == pytest.approx(solution.final_time)
    halvings = -np.log2(fractions * scenario.ocp.intervals)  # each split halves an interval
    np.testing.assert_allclose(halvings, np.round(halvings), atol=1e-9)
    assert halvings.min() == pytest.approx(0.0) and halvings.max() >= 1.0
    assert len(mesh["refined"]) >= 1
