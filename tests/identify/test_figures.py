"""The pictures draw what they claim: the readings and the free simulation, the held-out
part, the noise band, the correlation matrix's numbers, the predicted stds."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.patches import Polygon, Rectangle
from pictures_support import assert_real_image

from cartpend_ocp.viz.identification import (
    plot_correlation,
    plot_excitation,
    plot_fit,
    plot_residuals,
)


def _spans(ax) -> list[tuple[float, float]]:
    """The x extents of the shaded spans (axvspan) of ``ax``."""
    return [
        (float(p.get_xy()[:, 0].min()), float(p.get_xy()[:, 0].max()))
        for p in ax.patches
        if isinstance(p, Polygon)
    ] + [
        (p.get_x(), p.get_x() + p.get_width())
        for p in ax.patches
        if isinstance(p, Rectangle) and p.get_height() > 0
    ]


def test_the_fit_shows_the_readings_the_simulation_and_the_held_out_part(identified, tmp_path):
    run, result = identified
    figure = plot_fit(result, tmp_path / "fit.png")
    assert_real_image(tmp_path / "fit.png", size=(1000, 600))
    x_axes = figure.axes[0]
    measured, simulated = (line.get_ydata() for line in x_axes.get_lines()[:2])
    np.testing.assert_array_equal(measured, run.log.x)
    np.testing.assert_array_equal(simulated, result.validation.simulated[:, 0])
    split_time = run.log.t[result.validation.split]
    assert any(abs(low - split_time) < 1e-9 for low, _ in _spans(x_axes))


def test_the_residuals_are_drawn_against_the_noise_band(identified):
    run, result = identified
    figure = plot_residuals(result)
    for c, ax in enumerate(figure.axes):
        residual = ax.get_lines()[0].get_ydata()
        expected = 1e3 * (run.log.measured[:, c] - result.validation.simulated[:, c])
        np.testing.assert_allclose(residual, expected)
        heights = [
            p.get_height() if isinstance(p, Rectangle) else np.ptp(p.get_xy()[:, 1])
            for p in ax.patches
        ]
        assert any(h == pytest.approx(4e3 * result.noise[c]) for h in heights)


def test_the_correlation_matrix_is_shown_with_its_numbers(identified):
    _, result = identified
    figure = plot_correlation(result)
    np.testing.assert_array_equal(figure.axes[0].images[0].get_array(), result.correlation)
    numbers = [float(t.get_text()) for t in figure.axes[0].texts]
    np.testing.assert_allclose(numbers, np.round(result.correlation.ravel(), 2), atol=1e-9)


def test_the_excitation_shows_both_profiles_and_the_predicted_stds(short_design, tmp_path):
    _, design = short_design
    figure = plot_excitation(design, tmp_path / "excitation.png")
    assert_real_image(tmp_path / "excitation.png", size=(1100, 900))
    force_axes, bars = figure.axes[0], figure.axes[3]
    drawn = [line.get_ydata() for line in force_axes.get_lines()]
    np.testing.assert_array_equal(drawn[0], design.force)
    np.testing.assert_array_equal(drawn[1], design.reference_force)
    heights = np.array([p.get_height() for p in bars.patches])
    n = len(design.design.names)
    np.testing.assert_allclose(heights[:n] / heights[n:], design.std_ratio, rtol=1e-12)
