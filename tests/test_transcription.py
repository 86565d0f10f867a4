"""The collocation NLP: coefficients, layout and bounds."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from cartpend_ocp.config import load_scenario
from cartpend_ocp.transcription import CollocationProblem, Structure, lagrange_basis

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


@pytest.mark.parametrize("scheme", ["radau", "legendre"])
def test_hull_points_cover_nodes_and_collocation_points(scheme):
    s = Structure(10, 3, scheme, ("box",), samples=4)
    assert s.hull_tau[0] == 0.0 and s.hull_tau[-1] == pytest.approx(1.0)
    for tau in s.tau:
        assert np.min(np.abs(s.hull_tau - tau)) < 1e-12


def test_lagrange_basis_reproduces_polynomials():
    nodes = np.concatenate([[0.0], ca.collocation_points(4, "radau")])
    u = np.linspace(0, 1, 7)
    values = lagrange_basis(nodes, u) @ (nodes**4 - 2 * nodes)
    np.testing.assert_allclose(values, u**4 - 2 * u, atol=1e-12)


def test_layout_and_bounds():
    scenario = load_scenario(CONFIGS / "obstacle_course.yaml")
    scenario = scenario.with_changes(ocp={"intervals": 5})
    problem = CollocationProblem(Structure.of(scenario))
    bounds = problem.bounds(scenario)
    n = problem.nlp["x"].numel()
    assert bounds["lbx"].size == n and bounds["lbg"].size == problem.nlp["g"].numel()
    lo, hi = problem.split(bounds["lbx"]), problem.split(bounds["ubx"])
    assert (lo.T, hi.T) == (0.5, 6.0)
    np.testing.assert_array_equal(lo.X[:, 0], [-0.35, np.pi, 0, 0])
    np.testing.assert_array_equal(hi.X[:, -1], [0.35, np.pi, 0, 0])
    assert np.all(lo.X[0, 1:-1] == -0.5) and np.all(hi.U == 30.0)
    assert lo.L.shape == (6, 5)
