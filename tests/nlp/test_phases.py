"""The NLP on phases: the uniform NLP with one phase, exact derivatives, pins that hold."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from cartpend_ocp.nlp.derivatives import derivative_functions
from cartpend_ocp.nlp.phases import PhaseDesign, PhaseProblem, Pin, build_problem
from cartpend_ocp.nlp.solvers import SolverCache
from cartpend_ocp.nlp.transcription import CollocationProblem, Structure, scenario_parameters
from cartpend_ocp.scenario.loading import load_scenario
from cartpend_ocp.solve.context import SolveContext
from cartpend_ocp.solve.guess import make_guess
from cartpend_ocp.solve.phases import solve_on_phases
from cartpend_ocp.solve.single import solve_problem

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


def phased(structure: Structure, counts: tuple[int, ...]) -> Structure:
    return replace(structure, intervals=sum(counts), phases=counts)


def test_the_cache_builds_a_phase_problem_only_for_a_structure_with_phases():
    structure = Structure.of(load_scenario(CONFIGS / "kelly_swingup.yaml"))
    assert type(build_problem(structure)) is CollocationProblem
    assert isinstance(build_problem(phased(structure, (60, 40))), PhaseProblem)
    with pytest.raises(ValueError, match="do not split"):
        PhaseProblem(replace(structure, phases=(60, 30)))


def test_one_uniform_phase_is_the_uniform_nlp():
    """Kelly's swing-up on one phase of equal intervals: the uniform NLP's optimum, node by node."""
    scenario = load_scenario(CONFIGS / "kelly_swingup.yaml")
    guess = make_guess(scenario, "linear")
    structure = Structure.of(scenario)
    context = SolveContext.start(scenario, cache=SolverCache())
    problem = context.cache.problem(phased(structure, (structure.intervals,)))
    ours = solve_on_phases(
        problem, PhaseDesign.uniform(structure.intervals), scenario, guess, "linear", context
    )
    theirs = solve_problem(context.cache.problem(structure), scenario, guess, "linear", context)
    assert ours.objective == pytest.approx(theirs.objective, rel=1e-9)
    assert np.max(np.abs(ours.trajectory.states - theirs.trajectory.states)) < 1e-7
    assert ours.objective == pytest.approx(58.8883, abs=1e-3)  # Kelly at N = 100
    np.testing.assert_allclose(ours.fractions, 0.01, rtol=1e-12)


@pytest.mark.parametrize("config", ["kelly_swingup.yaml", "friction_course.yaml"])
def test_assembled_derivatives_equal_casadi_ad_of_the_whole_nlp(config):
    """Jacobian, Lagrangian Hessian and gradient assembled per interval (with the shares and
    the sum row) equal CasADi's AD of the whole NLP at a random point."""
    scenario = load_scenario(CONFIGS / config).with_changes(ocp={"intervals": 7})
    problem = PhaseProblem(phased(Structure.of(scenario), (2, 1, 4)))
    functions = derivative_functions(problem)
    w, p, g, f = (problem.nlp[k] for k in ("x", "p", "g", "f"))
    rng = np.random.default_rng(7)
    x = rng.normal(size=problem.size)
    params = problem.parameters(scenario_parameters(scenario), rng.uniform(0.2, 1.0, 7))
    lam = rng.normal(size=g.size1())
    reference = ca.Function(
        "reference",
        [w, p],
        [
            ca.jacobian(g, w),
            ca.triu(ca.hessian(f + ca.dot(ca.MX(lam), g), w)[0]),
            ca.gradient(f, w),
        ],
    )
    jac_ref, hess_ref, grad_ref = (np.array(ca.densify(m)) for m in reference(x, params))
    jac = np.array(ca.densify(functions["jac_g"](x, params)[1]))
    hess = np.array(ca.densify(functions["hess_lag"](x, params, 1.0, lam)))
    grad = np.array(functions["grad_f"](x, params)[1]).ravel()
    assert g.size1() == problem.interval.size1_out(0) * 7 + 1  # the sum row
    assert np.abs(jac - jac_ref).max() < 1e-10
    assert np.abs(hess - hess_ref).max() < 1e-10 * (1.0 + np.abs(hess_ref).max())
    assert np.abs(grad - grad_ref.ravel()).max() < 1e-10


def test_pins_hold_and_the_mesh_follows_the_shares():
    """Three phases of Kelly's swing-up, the cart's velocity pinned at two nodes: it is exactly
    0 there, the shares sum to 1 within their bounds, the node times are T times the
    cumulated shares, and the intervals keep their relative lengths within a phase."""
    scenario = load_scenario(CONFIGS / "kelly_swingup.yaml").with_changes(ocp={"intervals": 60})
    local = np.tile(np.linspace(1.0, 2.0, 20), 3)
    design = PhaseDesign(np.array([0.3, 0.4, 0.3]), local, (Pin(20, 2), Pin(40, 2)))
    context = SolveContext.start(scenario, cache=SolverCache())
    problem = context.cache.problem(phased(Structure.of(scenario), (20, 20, 20)))
    guess = make_guess(scenario, "linear")
    solution = solve_on_phases(problem, design, scenario, guess, "linear", context)
    assert solution.stats["return_status"] == "Solve_Succeeded"
    _, shares = problem.split_all(solution.iterate.x)
    assert abs(shares.sum() - 1.0) < 1e-8
    assert np.all(shares >= 0.25 * design.shares - 1e-12)
    assert np.all(shares <= 4 * design.shares + 1e-12)
    dx, t, T = solution.trajectory.states[:, 2], solution.trajectory.t, solution.final_time
    assert dx[20] == 0.0 and dx[40] == 0.0
    assert t[20] == pytest.approx(T * shares[0], rel=1e-7)
    assert t[40] == pytest.approx(T * (shares[0] + shares[1]), rel=1e-7)
    h = np.diff(t)
    np.testing.assert_allclose(h[1:20] / h[0], local[1:20] / local[0], rtol=1e-9)
