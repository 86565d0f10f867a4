"""Plant draws and the Monte Carlo: reproducible with the seed, whatever the split."""

from __future__ import annotations

import pickle
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from cartpend_ocp.control.closed_loop import Runs, Sensor
from cartpend_ocp.control.montecarlo import Job, PlantSpec, Success, monte_carlo, run_job
from cartpend_ocp.control.plant import PARAMETERS, PlantParameters, Variation, draw
from cartpend_ocp.control.stepper import Geometry
from cartpend_ocp.control.tvlqr import design
from cartpend_ocp.physics.model import CartPendulum

MODEL = CartPendulum(1.0, 0.2, 0.3)
SPEC = PlantSpec(
    parameters={
        "cart_mass": Variation(relative=0.1),
        "rod_length": Variation(relative=0.01, distribution="normal"),
        "friction.cart_coulomb": Variation(relative=0.3, nominal=0.45),
        "friction.cart_viscous": Variation(absolute=0.5, nominal=1.8),
    },
    sensor=Sensor(noise=(2e-4, 1.5e-3), delay=1),
)


def test_draws_respect_their_distributions():
    plants = draw(PlantParameters.of(MODEL), dict(SPEC.parameters), 7, np.arange(400), 1e-4)
    assert np.all(np.abs(plants.cart_mass - 1.0) <= 0.1 + 1e-15)
    assert np.std(plants.cart_mass) == pytest.approx(0.2 / np.sqrt(12), rel=0.15)  # uniform
    assert np.std(plants.rod_length) == pytest.approx(0.003, rel=0.15)  # normal
    assert np.all(np.abs(plants.rod_length - 0.3) <= 3 * 0.003 + 1e-15)  # truncated at 3
    assert np.all(np.abs(plants.cart_coulomb - 0.45) <= 0.135 + 1e-15)
    assert np.all(np.abs(plants.cart_viscous - 1.8) <= 0.5 + 1e-15)
    assert np.all(plants.pendulum_mass == 0.2) and np.all(plants.smoothing == 1e-4)


def test_a_fixed_variation_and_an_unknown_name():
    nominal = PlantParameters.of(MODEL)
    fixed = {"cart_mass": Variation(relative=-0.08, distribution="fixed")}
    np.testing.assert_allclose(draw(nominal, fixed, 0, np.arange(3), 1e-4).cart_mass, 0.92)
    with pytest.raises(ValueError, match="plant.parameters.cart_mas: unknown"):
        draw(nominal, {"cart_mas": Variation(relative=0.1)}, 0, np.arange(3), 1e-4)
    assert "friction.cart_coulomb" in PARAMETERS


def test_a_run_is_drawn_the_same_alone_or_in_a_batch():
    nominal = PlantParameters.of(MODEL)
    batch = draw(nominal, dict(SPEC.parameters), 11, np.arange(10), 1e-4)
    alone = draw(nominal, dict(SPEC.parameters), 11, np.array([6]), 1e-4)
    assert alone.cart_mass[0] == batch.cart_mass[6]
    assert alone.rod_length[0] == batch.rod_length[6]


@pytest.fixture(scope="module")
def kelly_table(kelly):
    scenario, solution = kelly
    return scenario, design(solution.trajectory, scenario.model.to_model(), scenario.limits.force)


def run(kelly_table, seed, runs=6, **options):
    scenario, table = kelly_table
    geometry = Geometry(scenario.obstacles.shapes(), scenario.limits.rail)
    model = scenario.model.to_model()
    return monte_carlo(table, model, SPEC, geometry, runs=runs, seed=seed, **options)


def test_the_monte_carlo_is_reproducible_with_its_seed_however_it_is_split(kelly_table):
    """Run k depends on the seed and k alone: in one vector, or in three jobs on an executor
    (worker processes and Dask: ``tests/cli/test_track.py``)."""
    first = run(kelly_table, 5)
    with ThreadPoolExecutor(1) as pool:
        again = run(kelly_table, 5, jobs=3, executor=pool)
    other = run(kelly_table, 6)
    for loop in ("closed", "open"):
        a, b = getattr(first, loop), getattr(again, loop)
        for name in ("final", "clearance", "rail_margins", "peak_force", "saturated"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert not np.array_equal(first.closed.final, other.closed.final)
    assert first.summary() == again.summary()


def test_a_job_pickles_and_runs_the_same(kelly_table):
    scenario, table = kelly_table
    geometry = Geometry(scenario.obstacles.shapes(), scenario.limits.rail)
    nominal = PlantParameters.of(scenario.model.to_model())
    job = Job(table, nominal, SPEC, geometry, table.reference[0], 3, 4, 2, (True,))
    copy = pickle.loads(pickle.dumps(job))
    np.testing.assert_array_equal(run_job(copy)[0].final, run_job(job)[0].final)


def test_the_summary_reports_both_loops_and_the_plant(kelly_table):
    mc = run(kelly_table, 5)
    summary = mc.summary()
    assert set(summary) >= {"closed_loop", "open_loop", "plant", "runs", "seed"}
    assert summary["closed_loop"]["success_rate"] == mc.rate("closed")
    assert summary["plant"]["parameters"]["cart_mass"]["relative"] == 0.1
    assert summary["closed_loop"]["least_clearance"]["p0"] is None  # no obstacles
    # the swing-up ends upright: open loop it falls, closed loop it is held there
    assert mc.rate("open") == 0.0
    assert np.all(np.abs(mc.closed.final[:, 1]) < 0.05)
    assert np.all(np.abs(mc.open.final[:, 1]) > 1.0)


def test_success_tolerances_decide():
    runs = Runs(
        final=np.array([[0.005, 0, 0, 0], [0.02, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]]),
        clearance=np.array([0.01, 0.01, -0.001, 0.01]),
        rail_margins=np.array([[0, 0], [0, 0], [0, 0], [0.01, -1e-6]]),
        peak_force=np.zeros(4),
        saturated=np.zeros(4),
    )
    outcome = Success(x=0.01).of(runs, np.zeros(4))
    assert outcome["success"].tolist() == [True, False, False, False]
    assert outcome["on_rail"].tolist() == [True, True, True, False]
