"""The collocation NLP: coefficients, layout and bounds."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from cartpend_ocp.nlp.derivatives import derivative_functions
from cartpend_ocp.nlp.transcription import (
    MODEL_PARAMETERS,
    CollocationProblem,
    Structure,
    lagrange_basis,
    line_variables,
    scenario_parameters,
)
from cartpend_ocp.scenario.loading import load_scenario

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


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


def test_dual_box_has_face_multipliers_and_no_corner_rows():
    scenario = load_scenario(CONFIGS / "obstacle_course.yaml").with_changes(ocp={"intervals": 5})
    dual_scenario = scenario.with_changes(ocp={"separation": "dual"})
    line, dual = (CollocationProblem(Structure.of(s)) for s in (scenario, dual_scenario))
    assert dual.structure.obstacle_kinds == ("box", "circle")
    assert dual.size - line.size == 5  # a fourth line variable per interval for the box
    assert line.interval.size1_out(0) - dual.interval.size1_out(0) == 4  # its corner rows
    bounds = dual.bounds(dual_scenario)
    lo, hi = dual.split(bounds["lbx"]), dual.split(bounds["ubx"])
    assert lo.L.shape == (7, 5)
    assert np.all(lo.L[:4] == 0.0) and np.all(np.isinf(hi.L[:4]))  # lam >= 0
    np.testing.assert_array_equal(lo.L[4:6], -1.0)  # the circle keeps its line


def test_face_multipliers_reproduce_the_line_normal():
    structure = Structure(1, 1, "radau", ("box", "circle"), separation="dual")
    lines = np.array([[0.6], [-0.8], [0.3], [0.0], [1.0], [2.0]])
    lam = line_variables(structure, lines)
    np.testing.assert_array_equal(lam[:4, 0], [0.0, 0.6, 0.8, 0.0])
    np.testing.assert_allclose(-np.array([lam[0] - lam[1], lam[2] - lam[3]]).ravel(), [0.6, -0.8])
    np.testing.assert_array_equal(lam[4:, 0], [0.0, 1.0, 2.0])


@pytest.mark.parametrize("separation", ["line", "dual"])
def test_clearance_rows_measure_the_gap_to_the_box(separation):
    """A pendulum hanging at rest 0.2 m left of a box: the rod rows read 0.2 - margin."""
    structure = Structure(1, 2, "radau", ("box",), separation=separation)
    problem = CollocationProblem(structure)
    rest = [-0.2, np.pi, 0.0, 0.0]
    line = [0.0, 1.0, 0.0, 0.0] if separation == "dual" else [1.0, 0.0, 0.0]  # face x_min
    z = np.concatenate([rest * 3, [0.0, 1.0], line, rest])
    model = [1.0, 0.2, 0.5, 9.81, 0.0, 0.0, 0.0, 0.0, 0.01]
    box = [0.0, 0.1, -1.0, -0.2]
    assert len(model) == MODEL_PARAMETERS
    for margin, sign in ((0.19, 1.0), (0.21, -1.0)):
        p = np.array(model + box + [margin, 1.0, 0.0])
        rows, _ = problem.interval(z, p, 1.0)
        rows = np.asarray(rows).ravel()
        points = structure.hull_tau.size
        start = 4 * structure.degree + 4 + structure.rail_tau.size
        assert rows[start] == pytest.approx(1.0)  # a . a
        rod = rows[start + 1 : start + 1 + 2 * points]
        np.testing.assert_allclose(rod, sign * 0.01, atol=1e-12)
        if separation == "line":  # the corners beyond the line: their x
            np.testing.assert_allclose(rows[start + 1 + 2 * points :], [0.0, 0.1, 0.1, 0.0])
        else:
            assert rows.size == start + 1 + 2 * points


def _with_friction(scenario, **coefficients):
    friction = scenario.model.friction.model_copy(update=coefficients)
    return scenario.with_changes(model={"friction": friction})


def test_structure_has_friction_terms_when_a_coefficient_is_not_zero():
    kelly = load_scenario(CONFIGS / "kelly_swingup.yaml")
    assert not Structure.of(kelly).friction
    for key in ("cart_viscous", "cart_coulomb", "pendulum_viscous", "pendulum_coulomb"):
        assert Structure.of(_with_friction(kelly, **{key: 0.1})).friction
    assert not Structure.of(_with_friction(kelly, smoothing=0.5)).friction
    assert Structure.of(kelly) != Structure.of(_with_friction(kelly, cart_viscous=0.1))


@pytest.mark.parametrize("config", ["kelly_swingup.yaml", "obstacle_course.yaml"])
def test_friction_free_structure_matches_the_general_one_without_friction(config):
    """Rows, Jacobian and Hessian of the Lagrangian equal the general structure's at zero
    friction, with fewer Jacobian nonzeros (the cart velocity's, which cancel)."""
    scenario = load_scenario(CONFIGS / config).with_changes(ocp={"intervals": 3})
    free = Structure.of(scenario)
    problems = [CollocationProblem(s) for s in (free, replace(free, friction=True))]
    rng = np.random.default_rng(2)
    w = rng.normal(size=problems[0].size)
    p = scenario_parameters(scenario)
    lam = rng.normal(size=problems[0].nlp["g"].numel())
    values = []
    for problem in problems:
        nlp = problem.nlp
        g = ca.Function("g", [nlp["x"], nlp["p"]], [nlp["g"]])(w, p)
        functions = derivative_functions(problem)
        jac = functions["jac_g"](w, p)[1]
        values.append([g, jac, functions["hess_lag"](w, p, 0.7, lam)])
    for a, b in zip(*values, strict=True):
        np.testing.assert_allclose(a.full(), b.full(), rtol=1e-12, atol=1e-12)
    assert values[0][1].nnz() < values[1][1].nnz()
