"""Diagnosis of unverified trajectories: the violated constraints by name, in mm."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from cartpend_ocp.check.diagnosis import diagnose
from cartpend_ocp.physics.obstacles import rod_distance
from cartpend_ocp.scenario.loading import load_scenario
from cartpend_ocp.solve.api import check_feasibility
from cartpend_ocp.solve.guess import linear_guess

HARD = Path(__file__).resolve().parents[2] / "configs" / "hard"


def test_penetrated_obstacle_named_with_depth_in_mm(default_scenario):
    guess = linear_guess(default_scenario)  # the hanging rod drives through the post
    lines = diagnose(default_scenario, guess)
    post = [line for line in lines if "'post under the rail'" in line]
    assert len(post) == 1 and "penetrated by" in post[0]
    depth = float(re.search(r"penetrated by ([\d.]+) mm", post[0]).group(1))
    dense = guess.state_at(np.linspace(0, guess.duration, 20001))
    exact = -rod_distance(default_scenario.obstacles.shapes()[0], 0.3, dense).min()
    assert depth == pytest.approx(exact * 1000, abs=0.5)
    assert lines[0] == post[0]  # 200 mm inside ranks first
    assert not any("'ball above the rail'" in line for line in lines)


def test_rail_excursion_and_goal_miss_are_reported(default_scenario):
    guess = linear_guess(default_scenario)
    states = guess.states.copy()
    states[:, 0] += 0.21  # ends at 0.56, beyond the rail end 0.5
    shifted = guess.__class__(guess.t, states, guess.force)
    text = " | ".join(diagnose(default_scenario, shifted))
    assert "past the right end of the rail" in text and "60.0 mm" in text
    assert "goal: x is 0.56 m, not 0.35" in text


@pytest.mark.slow
def test_infeasible_wall_is_declared_after_all_attempts_and_named():
    scenario = load_scenario(HARD / "infeasible_wall.yaml")
    solution = check_feasibility(scenario)
    assert solution.status == "infeasible"
    assert len(solution.attempts) >= 4  # not declared after the first attempt
    assert any("homotopy" in a.name for a in solution.attempts)
    first = solution.diagnosis[0]
    assert "obstacle 1 'wall'" in first and "mm" in first
    short = float(re.search(r"short by ([\d.]+) mm", first).group(1))
    assert short > 1.0
