"""The pictures build from real results (object API) and save."""

from __future__ import annotations

import io

import pytest
from identification_support import synthetic_run
from matplotlib.figure import Figure

from cartpend_ocp.identify.api import IdentifySettings, identify
from cartpend_ocp.identify.excite import ExcitationSettings, design_excitation
from cartpend_ocp.identify.rig import hidden_model
from cartpend_ocp.viz.identification import (
    plot_correlation,
    plot_excitation,
    plot_fit,
    plot_residuals,
)


@pytest.fixture(scope="module")
def result(default_scenario):
    run = synthetic_run(default_scenario.model.to_model(), 4.0, seed=5)
    return identify(run.log, default_scenario, IdentifySettings(allow_off_rail=True))


def _saved(figure: Figure) -> bytes:
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=40)
    return buffer.getvalue()


@pytest.mark.parametrize(
    ("make", "axes"), [(plot_fit, 2), (plot_residuals, 2), (plot_correlation, 2)]
)
def test_identification_figures(result, make, axes):
    figure = make(result)
    assert isinstance(figure, Figure) and len(figure.axes) == axes
    assert _saved(figure).startswith(b"\x89PNG")


@pytest.mark.slow
def test_plot_excitation(default_scenario):
    prior = hidden_model(default_scenario.model.to_model(), 0.01)
    settings = ExcitationSettings(duration=3.0, hold=0.1, max_iter=10)
    excitation = design_excitation(prior, default_scenario.limits.rail, 30.0, settings)
    figure = plot_excitation(excitation)
    assert len(figure.axes) == 4
    assert _saved(figure).startswith(b"\x89PNG")
