"""The stage-wise layout for fatrop: the same NLP as the block one, exact derivatives, and
fatrop reaching Ipopt's optimum."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from cartpend_ocp.nlp.jit import compiler
from cartpend_ocp.nlp.solvers import SolverCache
from cartpend_ocp.nlp.stagewise import STATE, StagewiseProblem, fatrop_functions
from cartpend_ocp.nlp.transcription import CollocationProblem, Structure, scenario_parameters
from cartpend_ocp.scenario.loading import load_scenario
from cartpend_ocp.solve.api import solve_scenario
from cartpend_ocp.solve.single import converged

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


def _course(intervals=4, degree=3):
    scenario = load_scenario(CONFIGS / "obstacle_course.yaml")
    return scenario.with_changes(ocp={"intervals": intervals, "degree": degree})


@pytest.fixture(scope="module")
def course():
    scenario = _course()
    base = CollocationProblem(Structure.of(scenario))
    return scenario, base, StagewiseProblem(base)


def test_points_rows_and_bounds_map_both_ways(course):
    """Block -> stage -> block is the identity for variables and rows; every copy of T after
    stage 0 is free and the start and goal stay bounds."""
    scenario, base, stages = course
    rng = np.random.default_rng(3)
    w = rng.normal(size=base.size)
    assert np.array_equal(stages.block_point(stages.stage_point(w)), w)
    g = rng.normal(size=base.nlp["g"].numel())
    rows, sign = stages.row_map
    assert np.array_equal(stages.block_rows(stages.stage_rows(g)), g)
    assert (sign == 0).sum() == scenario.ocp.intervals  # one time gap per stage
    bounds = stages.arguments(base.bounds(scenario))
    assert np.all(np.isinf(bounds["lbx"][stages.later_times]))
    assert np.all(bounds["lbg"][sign == 0] == 0) and np.all(bounds["ubg"][sign == 0] == 0)
    start = np.array(scenario.task.start.values())
    assert np.array_equal(bounds["lbx"][:4], start) and np.array_equal(bounds["ubx"][:4], start)
    duration = scenario.task.duration
    assert (bounds["lbx"][4], bounds["ubx"][4]) == (duration.min, duration.max)


def test_stage_nlp_equals_the_block_nlp(course):
    """At any point the stage-wise objective and rows are the block NLP's (the gaps are the
    negated continuity rows; the time gaps vanish where every copy of T is equal)."""
    scenario, base, stages = course
    p = scenario_parameters(scenario)
    rng = np.random.default_rng(4)
    w = rng.normal(size=base.size)
    block = ca.Function("b", [base.nlp["x"], base.nlp["p"]], [base.nlp["f"], base.nlp["g"]])
    stage = ca.Function("s", [stages.nlp["x"], stages.nlp["p"]], [stages.nlp["f"], stages.nlp["g"]])
    f_block, g_block = (np.asarray(v).ravel() for v in block(w, p))
    f_stage, g_stage = (np.asarray(v).ravel() for v in stage(stages.stage_point(w), p))
    assert f_stage == pytest.approx(f_block, rel=1e-12)
    _, sign = stages.row_map
    assert np.all(g_stage[sign == 0] == 0)
    assert np.allclose(stages.block_rows(g_stage), g_block, rtol=1e-12, atol=1e-12)


def test_fatrop_derivatives_match_casadi_ad(course):
    """The assembled gradient, Jacobian, Lagrangian gradient and full symmetric Hessian equal
    CasADi's AD of the whole stage-wise NLP; the gaps' coefficient of x_{k+1} is exactly 1 and
    no row of a stage reaches past x_{k+1} (fatrop's structure)."""
    scenario, _, stages = course
    functions = fatrop_functions(stages)
    nlp = stages.nlp
    rng = np.random.default_rng(5)
    w, p = rng.normal(size=stages.size), scenario_parameters(scenario)
    lam = rng.normal(size=nlp["g"].numel())
    lam_g = ca.MX.sym("lam_g", nlp["g"].numel())
    lagrangian = 0.7 * nlp["f"] + ca.dot(lam_g, nlp["g"])
    x, pp = nlp["x"], nlp["p"]
    reference = ca.Function(
        "reference",
        [x, pp, lam_g],
        [ca.gradient(nlp["f"], x), nlp["g"], ca.jacobian(nlp["g"], x), ca.gradient(lagrangian, x),
         ca.hessian(lagrangian, x)[0]],
    )  # fmt: skip
    grad, g, jac, grad_l, hess = (np.array(ca.densify(v)) for v in reference(w, p, lam))
    assert np.allclose(np.array(functions["grad_f"](w, p)), grad, atol=1e-12)
    g_ours, jac_ours = functions["jac_g"](w, p)
    assert np.allclose(np.array(g_ours), g, atol=1e-12)
    assert np.allclose(np.array(ca.densify(jac_ours)), jac, atol=1e-10)
    grad_ours, hess_ours = functions["hess_lag"](w, p, 0.7, lam)
    assert np.allclose(np.array(grad_ours), grad_l, atol=1e-10)
    assert np.allclose(np.array(ca.densify(hess_ours)), hess, atol=1e-9)
    width, rows = STATE + stages.controls, stages.rows
    for k in range(scenario.ocp.intervals):
        block, next_state = jac[k * rows : (k + 1) * rows], (k + 1) * width
        assert np.array_equal(block[:STATE, next_state : next_state + STATE], np.eye(STATE))
        assert not block[:, (k + 1) * width + STATE :].any()
        assert not block[STATE:, (k + 1) * width :].any()


def test_fatrop_reaches_the_ipopt_optimum_on_kelly():
    """Kelly's swing-up at N = 100: fatrop and Ipopt end at the same optimum (1e-6 relative)
    and the same trajectory, both verified."""
    kelly = load_scenario(CONFIGS / "kelly_swingup.yaml")
    cache = SolverCache()
    ipopt = solve_scenario(kelly, continuation=False, cache=cache)
    fatrop = solve_scenario(
        kelly.with_changes(solver={"backend": "fatrop"}), continuation=False, cache=cache
    )
    assert ipopt.solved and fatrop.solved, fatrop.message
    assert fatrop.objective == pytest.approx(ipopt.objective, rel=1e-6)
    assert ipopt.objective == pytest.approx(58.888, abs=1e-3)
    assert np.allclose(fatrop.trajectory.states, ipopt.trajectory.states, atol=1e-5)
    assert fatrop.message.startswith("fatrop: ")


def test_fatrop_free_final_time():
    """The default course's structure (free T, obstacles) on a small mesh: fatrop converges
    with the final time strictly inside its bounds."""
    scenario = _course(intervals=30).with_changes(
        ocp={"coarse_meshes": ()}, solver={"backend": "fatrop"}
    )
    first = solve_scenario(scenario, continuation=False, cache=SolverCache())
    assert converged(first), first.message
    assert scenario.task.duration.min < first.final_time < scenario.task.duration.max


def test_fatrop_replans_from_a_neighbour():
    """Kelly re-planned for a heavier pole from the last solution's point (primal alone:
    fatrop takes no multipliers): a few iterations to the fresh solve's optimum."""
    kelly = load_scenario(CONFIGS / "kelly_swingup.yaml").with_changes(solver={"backend": "fatrop"})
    cache = SolverCache()
    first = solve_scenario(kelly, continuation=False, cache=cache)
    heavier = kelly.with_changes(model={"pendulum_mass": 0.33})
    again = solve_scenario(heavier, neighbour=first, continuation=False, cache=cache)
    fresh = solve_scenario(heavier, continuation=False, cache=cache)
    assert again.solved and fresh.solved
    assert again.iterations <= 8 < fresh.iterations
    assert again.objective == pytest.approx(fresh.objective, rel=1e-6)


@pytest.mark.skipif(compiler() is None, reason="no C compiler")
def test_fatrop_jit_builds_once_and_loads_after(tmp_path, monkeypatch):
    """With ``ocp.jit`` the built fatrop solver is kept on disk: a second cache loads it (no
    new library, no new solver file) and solves to the same point."""
    monkeypatch.setenv("CARTPEND_OCP_CACHE", str(tmp_path))
    kelly = load_scenario(CONFIGS / "kelly_swingup.yaml").with_changes(
        ocp={"intervals": 20, "jit": True}, solver={"backend": "fatrop"}
    )
    first = solve_scenario(kelly, continuation=False, cache=SolverCache())
    files = sorted(p.name for p in tmp_path.rglob("*") if p.is_file())
    assert any(name.endswith(".casadi") for name in files)
    again = solve_scenario(kelly, continuation=False, cache=SolverCache())
    assert sorted(p.name for p in tmp_path.rglob("*") if p.is_file()) == files
    assert converged(first) and first.status == again.status
    assert np.array_equal(first.iterate.x, again.iterate.x)
