"""The tracking Monte Carlo's pictures and its animation build from a small Monte Carlo."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure
from PIL import Image

from cartpend_ocp.control.closed_loop import Sensor
from cartpend_ocp.control.montecarlo import PlantSpec, monte_carlo
from cartpend_ocp.control.plant import Variation
from cartpend_ocp.control.settings import geometry_of
from cartpend_ocp.control.tvlqr import design
from cartpend_ocp.scenario.loading import load_scenario
from cartpend_ocp.solve.api import solve_scenario
from cartpend_ocp.viz import tracking
from cartpend_ocp.viz.tracking_animation import animate_closed_loop, run_trajectory, shown_run

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


@pytest.fixture(scope="module")
def small():
    scenario = load_scenario(CONFIGS / "obstacle_course.yaml")
    solution = solve_scenario(scenario)
    model = scenario.model.to_model()
    table = design(solution.trajectory, model, scenario.limits.force)
    spec = PlantSpec(
        parameters={"cart_mass": Variation(relative=0.05)}, sensor=Sensor(noise=(1e-4, 1e-3))
    )
    mc = monte_carlo(table, model, spec, geometry_of(scenario), runs=4, seed=0, keep=True)
    return scenario, solution.trajectory, table, mc


def test_every_picture_builds_and_saves(small, tmp_path):
    scenario, plan, table, mc = small
    built = {
        "funnel": tracking.plot_funnel(scenario, plan, mc, tmp_path / "funnel.png"),
        "errors": tracking.plot_tracking_errors(mc, table, plan, tmp_path / "errors.png"),
        "force": tracking.plot_force(mc, table, tmp_path / "force.png"),
        "distributions": tracking.plot_distributions(mc, tmp_path / "distributions.png"),
    }
    for name, figure in built.items():
        assert isinstance(figure, Figure) and figure.axes
        assert (tmp_path / f"{name}.png").stat().st_size > 10_000
    funnel_axes = built["funnel"].axes
    assert len(funnel_axes) == 2 and len(funnel_axes[0].child_axes) == 1  # and the inset
    assert "runs succeed" in funnel_axes[0].get_title()


def test_the_error_is_drawn_from_the_plan(small):
    _, plan, table, mc = small
    figure = tracking.plot_tracking_errors(mc, table, plan)
    line = figure.axes[0].get_lines()[0]
    inside = table.t <= plan.t[-1]
    truth = np.where(inside, plan.state_at(np.minimum(table.t, plan.t[-1]))[:, 0], mc.goal[0])
    median = np.median(1000 * (mc.closed.states[:, :-1, 0] - truth[None]), axis=0)
    np.testing.assert_allclose(line.get_ydata(), median)


def test_the_animation_shows_the_run_closest_to_an_obstacle_beside_the_plan(small, tmp_path):
    scenario, plan, table, mc = small
    k = shown_run(mc)
    assert mc.closed.clearance[k] == np.min(mc.closed.clearance)
    run = run_trajectory(mc, table, k)
    np.testing.assert_array_equal(run.states, mc.closed.states[k])
    assert run.t[-1] == pytest.approx(table.t[-1] + table.period)
    path = animate_closed_loop(scenario, plan, mc, table, tmp_path / "a.gif", fps=4, dpi=50)
    with Image.open(path) as image:
        assert image.n_frames == int(np.ceil(run.duration * 4 - 1e-9)) + 1


def test_the_ghost_moves_with_the_plan_and_rests_at_its_end(small):
    scenario, plan, table, mc = small
    from cartpend_ocp.viz.animation import Scene
    from cartpend_ocp.viz.geometry import bob_path

    run = run_trajectory(mc, table, 0)
    scene = Scene(scenario, run, ghost=plan, dpi=40)
    rod, ring = scene._ghost_parts
    for time in (1.0, 3.7, plan.t[-1] + 0.5):
        scene.show(time)
        state = plan.state_at(min(time, plan.t[-1]))
        np.testing.assert_allclose(ring.center, bob_path(scenario, state)[0], atol=1e-12)
        np.testing.assert_allclose(rod.get_xdata()[0], state[0, 0], atol=1e-12)
    texts = [t.get_text() for t in scene.figure.legends[0].get_texts()]
    assert "optimal at the same time" in texts  # the ghost is named by its label
