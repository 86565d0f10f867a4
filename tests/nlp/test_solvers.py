"""Built solvers: assembled derivatives, reuse with new parameters, warm starts, JIT."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from cartpend_ocp.nlp import solvers
from cartpend_ocp.nlp.derivatives import derivative_functions
from cartpend_ocp.nlp.jit import compiler
from cartpend_ocp.nlp.solvers import SolverCache
from cartpend_ocp.nlp.transcription import CollocationProblem, Structure, scenario_parameters
from cartpend_ocp.scenario.loading import load_scenario
from cartpend_ocp.solve.context import SolveContext
from cartpend_ocp.solve.guess import initial_variables, make_guess
from cartpend_ocp.solve.single import solve_problem

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


def _with(scenario, **ocp):
    return scenario.with_changes(ocp=ocp)


@pytest.fixture(scope="module")
def kelly():
    return _with(load_scenario(CONFIGS / "kelly_swingup.yaml"), intervals=30)


def _neighbour(scenario):
    """Model, limits and goal changed: parameters and bounds, same structure."""
    model = scenario.model.model_copy(update={"pendulum_mass": 0.33, "rod_length": 0.55})
    limits = scenario.limits.model_copy(update={"force": 25.0})
    goal = scenario.task.goal.model_copy(update={"x": 0.8})
    task = scenario.task.model_copy(update={"goal": goal})
    return scenario.model_copy(update={"model": model, "limits": limits, "task": task})


def _solve(scenario, cache, **kwargs):
    problem = cache.problem(Structure.of(scenario))
    guess = make_guess(scenario, "linear")
    context = SolveContext.start(scenario, cache=cache)
    return solve_problem(problem, scenario, guess, "linear", context, **kwargs)


FRICTION = {"cart_viscous": 0.3, "cart_coulomb": 0.2, "pendulum_coulomb": 0.01}
"""Friction coefficients for the general (friction) structure's derivatives."""


@pytest.mark.parametrize(
    ("config", "friction"),
    [("obstacle_course.yaml", {}), ("kelly_swingup.yaml", {}), ("kelly_swingup.yaml", FRICTION)],
    ids=["course", "kelly", "kelly-friction"],
)
def test_assembled_derivatives_match_casadi_ad(config, friction):
    """The Jacobian and Hessian assembled per interval equal CasADi's AD of the whole NLP,
    for the friction-free structures and the general one."""
    scenario = _with(load_scenario(CONFIGS / config), intervals=4, degree=3)
    model = scenario.model.friction.model_copy(update=friction)
    scenario = scenario.with_changes(model={"friction": model})
    problem = CollocationProblem(Structure.of(scenario))
    assert problem.structure.friction == bool(friction)
    nlp, functions = problem.nlp, derivative_functions(problem)
    rng = np.random.default_rng(1)
    w = rng.normal(size=problem.size)
    p = scenario_parameters(scenario)
    lam = rng.normal(size=nlp["g"].numel())
    lam_g = ca.MX.sym("lam_g", nlp["g"].numel())
    lagrangian = 0.7 * nlp["f"] + ca.dot(lam_g, nlp["g"])
    reference = ca.Function(
        "reference",
        [nlp["x"], nlp["p"], lam_g],
        [nlp["g"], ca.jacobian(nlp["g"], nlp["x"]), ca.triu(ca.hessian(lagrangian, nlp["x"])[0])],
    )
    g_ref, jac_ref, hess_ref = (m.full() for m in reference(w, p, lam))
    g, jac = functions["jac_g"](w, p)
    hess = functions["hess_lag"](w, p, 0.7, lam)
    assert g.shape == g_ref.shape and g.nnz() == 0  # Ipopt reads jac_g's Jacobian alone
    np.testing.assert_allclose(jac.full(), jac_ref, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(hess.full(), hess_ref, rtol=1e-10, atol=1e-10)
    assert hess.sparsity().is_triu()


def test_ipopt_reads_only_the_jacobian_of_jac_g(kelly):
    """With NaN as ``jac_g``'s (unread) ``g``, Ipopt takes the steps it takes with CasADi's own
    derivatives of the whole NLP: same iterations, same optimum."""
    problem = CollocationProblem(Structure.of(kelly))
    functions = derivative_functions(problem)
    w, p = problem.nlp["x"], problem.nlp["p"]
    nan = ca.MX(ca.DM.nan(problem.nlp["g"].numel(), 1))
    jac = functions["jac_g"](w, p)[1]
    functions["jac_g"] = ca.Function("nlp_jac_g", [w, p], [nan, jac], ["x", "p"], ["g", "jac"])
    x0 = initial_variables(problem, kelly, make_guess(kelly, "linear")).vector()
    args = {**problem.bounds(kelly), "x0": x0, "p": scenario_parameters(kelly)}
    quiet = {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes"}}
    ours = ca.nlpsol("ours", "ipopt", problem.nlp, {**quiet, **functions})
    theirs = ca.nlpsol("theirs", "ipopt", problem.nlp, quiet)
    a, b = ours(**args), theirs(**args)
    assert ours.stats()["success"] and theirs.stats()["success"]
    assert ours.stats()["iter_count"] == theirs.stats()["iter_count"]
    np.testing.assert_allclose(a["x"].full(), b["x"].full(), atol=1e-7)


def test_reused_solver_matches_a_fresh_one(kelly):
    cache = SolverCache()
    _solve(kelly, cache)
    other = _neighbour(kelly)
    reused = _solve(other, cache)
    assert reused.build_seconds == 0.0  # the cached solver served it
    fresh = _solve(other, SolverCache())
    assert reused.solved and fresh.solved
    assert reused.objective == pytest.approx(fresh.objective, rel=1e-8)
    np.testing.assert_allclose(reused.trajectory.states, fresh.trajectory.states, atol=1e-6)


def test_neighbour_warm_start_is_short_and_reaches_the_same_optimum(kelly):
    cache = SolverCache()
    source = _solve(kelly, cache)
    other = _with(kelly).model_copy(
        update={"model": kelly.model.model_copy(update={"pendulum_mass": 0.31})}
    )
    cold = _solve(other, cache)
    warm = _solve(other, cache, iterate=source.iterate)
    assert warm.solved and warm.warm_start == "neighbour"
    assert warm.iterations < cold.iterations
    assert warm.objective == pytest.approx(cold.objective, rel=1e-7)


def test_jit_matches_the_virtual_machine(kelly, tmp_path, monkeypatch):
    if compiler() is None:
        pytest.skip("no C compiler on this machine: the JIT path is off")
    monkeypatch.setenv("CARTPEND_OCP_CACHE", str(tmp_path))
    plain = _solve(kelly, SolverCache())
    compiled = _solve(_with(kelly, jit=True), SolverCache())
    assert list((tmp_path / "jit").glob("nlp_*.so")), "no library in the disk cache"
    assert compiled.solved and compiled.iterations == plain.iterations
    assert compiled.objective == pytest.approx(plain.objective, rel=1e-10)
    np.testing.assert_allclose(compiled.trajectory.states, plain.trajectory.states, atol=1e-9)


def test_a_compiled_structure_is_loaded_without_deriving_it_again(kelly, tmp_path, monkeypatch):
    if compiler() is None:
        pytest.skip("no C compiler on this machine: the JIT path is off")
    monkeypatch.setenv("CARTPEND_OCP_CACHE", str(tmp_path))
    scenario = _with(kelly, jit=True)
    first = _solve(scenario, SolverCache())
    libraries = sorted((tmp_path / "jit").glob("nlp_*.so"))

    def refuse(problem):
        raise AssertionError("derived again")

    monkeypatch.setattr(solvers, "derivative_functions", refuse)
    again = _solve(scenario, SolverCache())  # a new process would see the same disk cache
    assert again.objective == first.objective and again.iterations == first.iterations
    assert sorted((tmp_path / "jit").glob("nlp_*.so")) == libraries
    monkeypatch.undo()
    monkeypatch.setenv("CARTPEND_OCP_CACHE", str(tmp_path))
    for library in libraries:  # an index entry whose library is gone: built again
        library.unlink()
    rebuilt = _solve(scenario, SolverCache())
    assert rebuilt.objective == first.objective
    assert sorted((tmp_path / "jit").glob("nlp_*.so")) == libraries


def test_a_process_leaves_no_ipopt_log_behind(tmp_path):
    """Each built solver writes Ipopt's output to a temporary file; the process removes them."""
    script = (
        "from cartpend_ocp import load_scenario\n"
        "from cartpend_ocp.solve.api import solve_scenario\n"
        f"s = load_scenario({str(CONFIGS / 'kelly_swingup.yaml')!r})\n"
        "s = s.with_changes(ocp={'intervals': 20})\n"
        "solution = solve_scenario(s, guess='linear', continuation=False)\n"
        "assert 'EXIT' in solution.log\n"
    )
    env = {**os.environ, "TMPDIR": str(tmp_path)}
    subprocess.run([sys.executable, "-c", script], check=True, env=env, timeout=120)
    assert not list(tmp_path.glob("ipopt-*.txt"))


_BLAS_THREADS = (
    "import ctypes, json\n"
    "from pathlib import Path\n"
    "import casadi as ca\n"
    "from cartpend_ocp import load_scenario\n"
    "from cartpend_ocp.solve.api import solve_scenario\n"
    "blas = ctypes.CDLL(str(Path(ca.__file__).parent / 'libcasadi-tp-openblas.so.0'))\n"
    "before = blas.openblas_get_num_threads()\n"
    f"s = load_scenario({str(CONFIGS / 'kelly_swingup.yaml')!r})\n"
    "s = s.with_changes(ocp={'intervals': 20})\n"
    "assert 'EXIT' in solve_scenario(s, guess='linear', continuation=False).log\n"
    "maps = [line.split()[-1] for line in open('/proc/self/maps') if 'openblas' in line]\n"
    "print(json.dumps([before, blas.openblas_get_num_threads(), sorted(set(maps))]))\n"
)


@pytest.mark.skipif(
    not sys.platform.startswith("linux"), reason="reads CasADi's Linux OpenBLAS and /proc"
)
@pytest.mark.parametrize("variable", [None, "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"])
def test_casadis_blas_runs_on_one_thread_unless_the_environment_says(variable):
    env = {
        k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")
    }
    if variable is not None:
        env[variable] = "2"
    out = subprocess.run(
        [sys.executable, "-c", _BLAS_THREADS], env=env, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    before, after, loaded = json.loads(out.stdout.strip().splitlines()[-1])
    casadi_blas = [path for path in loaded if "libcasadi-tp-openblas" in path]
    assert len(casadi_blas) == 1  # the library MUMPS uses is the one set
    if variable is not None:
        assert before == after == 2
    elif before == 1:
        pytest.skip("one core: OpenBLAS starts on one thread anyway")
    else:
        assert after == 1
