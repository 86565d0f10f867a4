"""identify(): a synthetic rig identified end to end against the targets, its JSON body, the
identified scenario, the refusals and the warnings."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from identification_support import synthetic_run

from cartpend_ocp.identify.api import IdentifySettings, identify
from cartpend_ocp.identify.discrete import PARAMETERS, parameter_vector
from cartpend_ocp.identify.log import LogError, RigLog
from cartpend_ocp.identify.result import identified_scenario, identified_yaml
from cartpend_ocp.identify.rig import (
    ACCURACY_TARGETS,
    IDEAL_SENSORS,
    Rig,
    hidden_model,
    run_rig,
)
from cartpend_ocp.scenario.loading import parse_scenario


def test_the_estimates_meet_the_targets(identified, default_scenario):
    _, result = identified
    assert result.status == "identified", result.message
    plant = hidden_model(default_scenario.model.to_model())
    truth = dict(zip(PARAMETERS, parameter_vector(plant), strict=True))
    for name, tolerance in ACCURACY_TARGETS.items():
        assert abs(result.estimate(name).value / truth[name] - 1) < tolerance, name


def test_the_json_body_has_the_contract_keys(identified):
    _, result = identified
    body = json.loads(json.dumps(result.to_json()))
    assert body["status"] == "identified"
    assert set(body["estimates"]) == set(ACCURACY_TARGETS)
    for entry in body["estimates"].values():
        low, high = entry["ci95"]
        assert low < entry["value"] < high and entry["std"] > 0
        assert entry["smoothing_shift"] is not None
        assert entry["total_std"] >= entry["robust_std"] > 0
        assert high - low == pytest.approx(2 * 1.959964 * entry["std"], rel=1e-6)
    assert set(body["residual_rms"]) == {"x", "theta"}
    assert body["samples"] == 2001 and body["fitted_samples"] == 1501
    assert body["seconds"] > 0
    assert set(body["validation"]) >= {"validate_fraction", "fit", "held_out"}
    assert len(body["correlation"]["matrix"]) == 5


def test_the_residuals_are_at_the_noise_level(identified):
    """The sensors' noise is 0.15 mm and 0.75 mrad plus quantisation (0.44 mrad): the fit's
    residuals are near it, neither far below (over-fitting) nor far above (a bad fit)."""
    _, result = identified
    x, theta = result.residual_rms
    assert 0.13e-3 < x < 0.25e-3
    assert 0.8e-3 < theta < 1.2e-3


def test_the_identified_scenario_is_valid_and_keeps_the_planner_smoothing(
    identified, default_scenario
):
    _, result = identified
    scenario = identified_scenario(default_scenario, result)
    assert scenario.name == f"{default_scenario.name}-identified"
    assert scenario.model.cart_mass == pytest.approx(result.estimate("cart_mass").value)
    coulomb = result.estimate("friction.cart_coulomb").value
    assert scenario.model.friction.cart_coulomb == pytest.approx(coulomb)
    assert scenario.model.friction.smoothing == default_scenario.model.friction.smoothing
    assert scenario.model.pendulum_mass == default_scenario.model.pendulum_mass
    again = parse_scenario(yaml.safe_load(identified_yaml(default_scenario, result)))
    assert again.model == scenario.model


def test_a_failed_fit_is_a_result_not_an_exception(default_scenario, cache):
    run = synthetic_run(default_scenario.model.to_model(), 3.0, seed=1)
    settings = IdentifySettings(max_iter=1, hessian="gauss-newton")
    result = identify(run.log, default_scenario, settings, cache)
    assert result.status == "failed"
    assert "did not converge" in result.message


def test_no_held_out_part_without_validation(default_scenario, cache):
    run = synthetic_run(default_scenario.model.to_model(), 3.0, seed=2, sensors=IDEAL_SENSORS)
    result = identify(run.log, default_scenario, IdentifySettings(validate_fraction=0.0), cache)
    assert result.validation.split == run.log.samples
    assert result.validation.held_out is None
    assert "held_out" not in result.to_json()["validation"]


def test_a_log_without_cart_reversals_is_warned_about(default_scenario, cache):
    """Pushed one way only, the cart's Coulomb friction is a constant force offset."""
    t = np.arange(801) * 0.005
    force = 1.5 + 0.8 * np.sin(2 * np.pi * 1.3 * t)
    rig = Rig(hidden_model(default_scenario.model.to_model(), 1e-4))
    run = run_rig(rig, t, force, [-0.45, np.pi, 0.0, 0.0])
    settings = IdentifySettings(validate_fraction=0.0, allow_off_rail=True)
    result = identify(run.log, default_scenario, settings, cache)
    assert any(
        w.startswith("friction.cart_coulomb: the cart reverses 0 times") for w in result.warnings
    )


def test_bad_logs_are_refused_before_fitting(default_scenario):
    t = np.arange(60) * 0.005
    log = RigLog(t, np.zeros(60), np.full(60, np.pi), np.zeros(60), source="short.csv")
    with pytest.raises(LogError, match="short.csv: 45 samples to fit, too few"):
        identify(log, default_scenario)
    off = RigLog(t * 10, np.linspace(0, 0.7, 60), np.full(60, np.pi), np.zeros(60))
    with pytest.raises(LogError, match="off the rail"):
        identify(off, default_scenario, IdentifySettings(estimate=("cart_mass",)))


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"estimate": ("cart_mas",)}, "estimate: unknown parameter 'cart_mas'"),
        ({"hessian": "newton"}, "hessian: must be auto, gauss-newton or exact"),
        ({"validate_fraction": 1.0}, r"validate_fraction: must lie in \[0, 1\)"),
        ({"smoothing": 0.0}, "smoothing: must be > 0"),
    ],
)
def test_bad_settings_are_refused_in_one_line(changes, message):
    with pytest.raises(ValueError, match=message):
        IdentifySettings(**changes)


def test_the_smoothing_bias_is_reported_and_ci95_total_covers_it(identified, default_scenario):
    """Against a near-sign plant the smoothed model's bias exceeds the statistical spread: the
    statistical intervals miss the truth, the warning says so, ci95_total (the smoothing
    check's shift added) covers it."""
    _, result = identified
    plant = hidden_model(default_scenario.model.to_model())
    truth = dict(zip(PARAMETERS, parameter_vector(plant), strict=True))
    assert any(w.startswith("smoothed-friction model error") for w in result.warnings)
    missed = [e.name for e in result.estimates if not e.ci95[0] <= truth[e.name] <= e.ci95[1]]
    assert missed
    for e in result.estimates:
        low, high = e.to_dict()["ci95_total"]
        assert low <= truth[e.name] <= high, e.name
