"""Static pictures: real PNGs of the expected size, with the expected things drawn in them."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from pictures_support import (
    ROOT,
    assert_real_image,
    colour_fraction,
    course,
    image_array,
    smooth_move,
    synthetic_run,
)

from cartpend_ocp.physics.trajectory import Phase
from cartpend_ocp.runs import record
from cartpend_ocp.scenario.loading import load_scenario
from cartpend_ocp.viz import geometry, phase, style, time_series


@pytest.fixture(scope="module")
def scenario():
    return course()


@pytest.fixture(scope="module")
def pair(scenario):
    optimal = smooth_move(scenario, duration=1.6, lift=1.5, label="optimal")
    analytic = smooth_move(scenario, duration=2.4, lift=1.35, label="analytic", phases=True)
    return optimal, analytic


def test_time_series_png_size_and_colours(tmp_path, scenario, pair):
    path = tmp_path / "ts.png"
    time_series.plot_time_series(scenario, pair, path)
    assert_real_image(path, size=(1200, 950))
    pixels = image_array(path)
    for label in ("optimal", "analytic"):
        assert colour_fraction(pixels, style.STYLES[label]["color"]) > 0.001, label
    assert colour_fraction(pixels, style.LIMIT_COLOR) > 0.0005


def test_time_series_draws_limits_and_phase_boundaries(scenario, pair):
    figure = time_series.plot_time_series(scenario, pair)
    x_axes, force_axes = figure.axes[0], figure.axes[4]
    assert _horizontal_levels(x_axes) >= set(scenario.limits.rail)
    limit = scenario.limits.force
    assert _horizontal_levels(force_axes) >= {-limit, limit}
    boundaries = {p.end for p in pair[1].phases[:-1]}
    assert _vertical_levels(x_axes) >= boundaries
    assert {t.get_text() for t in x_axes.texts} >= {"raise", "carry", "lower"}
    labels = [t.get_text() for t in figure.legends[0].get_texts()]
    assert labels[:2] == ["optimal", "analytic"]


def test_time_series_marks_the_five_phases_of_the_completed_method(scenario, pair):
    optimal, analytic = pair
    names = ("raise", "carry", "swing", "brake", "lower")
    fifth = analytic.duration / 5
    spans = tuple(Phase(name, k * fifth, (k + 1) * fifth) for k, name in enumerate(names))
    figure = time_series.plot_time_series(scenario, [optimal, replace(analytic, phases=spans)])
    x_axes = figure.axes[0]
    assert {t.get_text() for t in x_axes.texts} >= set(names)
    assert _vertical_levels(x_axes) >= {p.end for p in spans[:-1]}


def test_time_series_axes_carry_units(scenario, pair):
    figure = time_series.plot_time_series(scenario, pair)
    for ax in figure.axes:
        if ax.get_visible():
            assert "[" in ax.get_ylabel() and "]" in ax.get_ylabel()
    assert figure.axes[-1].get_xlabel() == "time t [s]"


def test_time_series_without_obstacles_says_so_where_the_clearance_would_be(tmp_path, pair):
    scenario = load_scenario(ROOT / "configs" / "no_obstacles.yaml")
    path = tmp_path / "ts.png"
    figure = time_series.plot_time_series(scenario, pair, path)
    assert_real_image(path, size=(1200, 950))
    slot = figure.axes[5]
    assert not slot.axison and not figure.legends
    assert "no obstacles" in " ".join(t.get_text() for t in slot.texts)
    labels = [t.get_text() for t in slot.get_legend().get_texts()]
    assert labels[:2] == ["optimal", "analytic"]
    assert not slot.get_lines()  # no phase boundaries drawn across the empty slot
    figure.canvas.draw()
    assert figure.axes[3].get_xlabel() == "time t [s]"
    assert any(label.get_text() for label in figure.axes[3].get_xticklabels())


def test_time_series_scaled_to_the_optimum_when_the_other_runs_away(scenario, pair):
    optimal, analytic = pair
    ahead = np.zeros_like(analytic.states)
    ahead[:, 0] = 3.0 * (analytic.t / analytic.t[-1]) ** 2  # a cart that does not stop
    runaway = replace(analytic, states=analytic.states + ahead)
    figure = time_series.plot_time_series(scenario, [optimal, runaway])
    x_axes, force_axes = figure.axes[0], figure.axes[4]
    low, high = x_axes.get_ylim()
    rail = scenario.limits.rail
    assert low < rail[0] and rail[1] < high < runaway.states[:, 0].max()
    notes = [t.get_text() for t in x_axes.get_legend().get_texts()]
    assert notes == [f"analytic up to {runaway.states[:, 0].max():.3g} m"]
    # a force limit far beyond both forces is named instead of shown
    peak = max(np.abs(optimal.force).max(), np.abs(runaway.force).max())
    assert scenario.limits.force > 5 * peak
    assert force_axes.get_ylim()[1] < scenario.limits.force
    notes = [t.get_text() for t in force_axes.get_legend().get_texts()]
    assert notes == [f"force limit ±{scenario.limits.force:g} N off the scale"]


def test_geometry_png_shows_obstacles_and_both_paths(tmp_path, scenario, pair):
    path = tmp_path / "geometry.png"
    figure = geometry.plot_geometry(scenario, pair, path)
    width, height = (figure.get_size_inches() * figure.dpi).round().astype(int)
    assert_real_image(path, size=(width, height))
    pixels = image_array(path)
    assert colour_fraction(pixels, style.OBSTACLE_FACE, tolerance=8) > 0.01
    for label in ("optimal", "analytic"):
        assert colour_fraction(pixels, style.STYLES[label]["color"]) > 0.001, label


def test_geometry_bob_path_lines_end_where_the_trajectory_ends(scenario, pair):
    figure = geometry.plot_geometry(scenario, pair)
    ax = figure.axes[0]
    path_line = next(line for line in ax.get_lines() if line.get_label() == "optimal bob path")
    model = scenario.model.to_model()
    end = np.array(model.bob_position(pair[0].final))
    assert np.allclose(path_line.get_xydata()[-1], end, atol=1e-9)


def test_geometry_limits_hold_the_rail_and_the_reach(scenario, pair):
    (x0, x1), (y0, y1) = geometry.geometry_limits(scenario, pair)
    length = scenario.model.rod_length
    assert x0 < scenario.limits.rail[0] - length and x1 > scenario.limits.rail[1] + length
    assert y0 < -length and y1 > length


def test_pi_labels():
    assert [style.pi_label(k * np.pi / 4) for k in (0, 2, 3, 4, -4)] == [
        "0",
        "π/2",
        "3π/4",
        "π",
        "-π",
    ]


def test_phase_png(tmp_path, scenario, pair):
    path = tmp_path / "phase.png"
    phase.plot_phase(scenario, pair, path)
    assert_real_image(path)
    pixels = image_array(path)
    for label in ("optimal", "analytic"):
        assert colour_fraction(pixels, style.STYLES[label]["color"], tolerance=40) > 5e-4, label


def test_plot_run_writes_the_three_pngs(tmp_path):
    run_dir = synthetic_run(tmp_path / "run")
    written = record.plot_run(run_dir)
    assert [p.name for p in written] == ["time_series.png", "geometry.png", "phase.png"]
    for path in written:
        assert path.parent == run_dir / "plots"
        assert_real_image(path)


def test_load_run_restores_phases_and_labels(tmp_path):
    run = record.load_run(synthetic_run(tmp_path / "run"))
    assert run.optimal.label == "optimal" and run.analytic.label == "analytic"
    assert [p.name for p in run.analytic.phases] == ["raise", "carry", "lower"]
    # summary.json's phases are used (the synthetic ones: thirds of 2.4 s), not recomputed
    assert [p.end for p in run.analytic.phases] == pytest.approx([0.8, 1.6, 2.4], abs=1e-12)
    assert phase.raise_force_of(run.trajectories) == pytest.approx(
        float(run.analytic.force_at(run.analytic.phases[0].end / 2))
    )


def test_load_run_without_stored_phases_recomputes_them(tmp_path):
    """Run directories from before summary.json listed the phases still get them."""
    from cartpend_ocp.seed.analytic import analytic_trajectory

    run_dir = synthetic_run(tmp_path / "run")
    summary = json.loads((run_dir / "summary.json").read_text())
    del summary["analytic"]["phases"]
    (run_dir / "summary.json").write_text(json.dumps(summary))
    run = record.load_run(run_dir)
    assert run.analytic.phases == analytic_trajectory(run.scenario).trajectory.phases


def _horizontal_levels(ax) -> set[float]:
    return {
        float(line.get_ydata()[0])
        for line in ax.get_lines()
        if len(set(line.get_ydata())) == 1 and len(line.get_ydata()) == 2
    }


def _vertical_levels(ax) -> set[float]:
    return {
        float(line.get_xdata()[0])
        for line in ax.get_lines()
        if len(set(line.get_xdata())) == 1 and len(line.get_xdata()) == 2
    }
