"""Plans with Coulomb friction reach the tolerance; plans without it are solved as before.

The shipped friction courses are solved by the CI comparison (``tests/runs/
test_ci_comparison.py``, which also re-integrates them by RK4); the swing-up, the quickest, is
solved here through every door: the continuation, its homotopy and its coarse-to-fine fallback.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CONFIGS
from friction_support import rk4_defects

import cartpend_ocp.solve.friction as friction
from cartpend_ocp.check.verification import DEFAULT_TOLERANCES as TOL
from cartpend_ocp.check.verification import verify
from cartpend_ocp.nlp.solvers import SolverCache
from cartpend_ocp.scenario.loading import load_scenario
from cartpend_ocp.solve.api import solve_scenario
from cartpend_ocp.solve.context import SolveContext
from cartpend_ocp.solve.continuation import Search, _coarse_to_fine, _homotopy
from cartpend_ocp.solve.friction import eased, smoothing_path, uses_reversal_mesh

SWING_UP = CONFIGS / "friction_swingup.yaml"


@pytest.fixture(scope="module")
def swing_up():
    return load_scenario(SWING_UP)


@pytest.fixture(scope="module")
def planned(swing_up):
    return solve_scenario(swing_up, cache=SolverCache())


def assert_reaches_the_tolerance(scenario, solution):
    """Verified, again from the returned trajectory alone, and by an independent RK4."""
    assert solution.status == "solved", solution.message
    check = verify(scenario, solution.trajectory)
    assert check.passed and check.max_defect <= TOL.defect
    assert np.max(rk4_defects(scenario, solution.trajectory)) <= 1.2 * TOL.defect
    assert len(solution.fractions) <= 4 * scenario.ocp.intervals


def test_the_swing_up_with_friction_reaches_the_tolerance(swing_up, planned):
    assert_reaches_the_tolerance(swing_up, planned)
    names = [a.name for a in planned.attempts]
    assert names[:2] == ["analytic at smoothing 0.1", "analytic at smoothing 0.03"]
    assert names[-1].startswith("analytic on reversal phases")
    assert [a.status for a in planned.attempts[:2]] == ["converged", "converged"]
    assert planned.iterations == sum(a.iterations for a in planned.attempts)


def test_the_record_says_how_and_the_cuts_are_pinned_nodes(swing_up, planned):
    record = planned.friction
    assert record.mesh == "reversals" and record.smoothing_path == (0.1, 0.03)
    assert sum(record.phases) == len(planned.fractions) and len(record.phases) >= 2
    assert len(record.cuts) == len(record.phases) - 1
    assert [r.smoothing for r in record.rounds] == [0.1, 0.03, 0.01]
    states, t = planned.trajectory.states, planned.trajectory.t
    for node, cut in zip(np.cumsum(record.phases)[:-1], record.cuts, strict=True):
        column = 2 if cut.joint == "cart" else 3
        assert states[node, column] == 0.0  # pinned: exactly at rest there
        assert abs(t[node] - cut.time) < 0.05  # near where the eased solution reversed
        assert 0 < cut.layer < 0.25 * planned.final_time / swing_up.ocp.intervals


@pytest.mark.slow
@pytest.mark.parametrize("fallback", [_homotopy, _coarse_to_fine], ids=lambda f: f.__name__)
def test_the_homotopy_and_the_coarse_mesh_follow_the_reversals_too(swing_up, fallback):
    """Each fallback solves at the first smoothing of the path and ends on reversal phases."""
    scenario = swing_up.with_changes(ocp={"intervals": 60})
    search = Search(scenario, SolveContext.start(scenario, cache=SolverCache()), [], [])
    solution = fallback(search)
    assert_reaches_the_tolerance(scenario, solution)
    assert solution.friction.phases and solution.friction.smoothing_path == (0.1, 0.03)
    names = [a.name for a in search.attempts]
    assert any(n.startswith("homotopy (") or n.endswith("at smoothing 0.1") for n in names)
    assert "on reversal phases (" in names[-1] and search.attempts[-1].status == "solved"
    assert solution in search.candidates
    assert all(c.friction is not None for c in search.candidates)  # at the real smoothing


def test_only_coulomb_friction_with_the_reversal_mesh_takes_the_friction_plan(swing_up):
    assert uses_reversal_mesh(swing_up)
    viscous = swing_up.model.friction.model_copy(
        update={"cart_coulomb": 0.0, "pendulum_coulomb": 0.0}
    )
    assert not uses_reversal_mesh(swing_up.with_changes(model={"friction": viscous}))
    uniform = swing_up.ocp.friction.model_copy(update={"mesh": "uniform"})
    assert not uses_reversal_mesh(swing_up.with_changes(ocp={"friction": uniform}))
    assert eased(swing_up.with_changes(ocp={"friction": uniform})).model == swing_up.model


def test_the_smoothing_path_skips_what_is_not_above_the_scenarios_own(swing_up):
    assert smoothing_path(swing_up) == (0.1, 0.03)
    assert eased(swing_up).model.friction.smoothing == 0.1
    assert eased(swing_up).model.friction.cart_coulomb == swing_up.model.friction.cart_coulomb
    coarse = friction.with_smoothing(swing_up, 0.05)
    assert smoothing_path(coarse) == (0.1,)
    none = swing_up.ocp.friction.model_copy(update={"smoothing_path": ()})
    assert smoothing_path(swing_up.with_changes(ocp={"friction": none})) == ()


@pytest.mark.parametrize("config", ["kelly_swingup.yaml", "no_obstacles.yaml"])
def test_frictionless_plans_never_enter_the_friction_plan(config, monkeypatch):
    """The same solution with the friction plan's entry points made to fail."""
    scenario = load_scenario(CONFIGS / config)
    before = solve_scenario(scenario, cache=SolverCache())

    def refuse(*args, **kwargs):
        raise AssertionError("a frictionless plan entered the friction plan")

    for name in ("solve_with_friction", "from_eased"):
        monkeypatch.setattr(f"cartpend_ocp.solve.continuation.{name}", refuse)
    monkeypatch.setattr("cartpend_ocp.solve.api.solve_with_friction", refuse)
    after = solve_scenario(scenario, cache=SolverCache())
    assert after.status == before.status == "solved"
    assert after.objective == before.objective and after.iterations == before.iterations
    assert np.array_equal(after.trajectory.states, before.trajectory.states)
    assert after.friction is None and after.fractions == before.fractions
