"""Experiment design: the multisine reference, the predictions, a short design."""

from __future__ import annotations

import numpy as np
import pytest
from identification_support import DESIGNED

from cartpend_ocp.identify.excite import ExcitationSettings
from cartpend_ocp.identify.information import multisine, predict
from cartpend_ocp.identify.rig import hidden_model, sample_times

NAMES = DESIGNED


def test_the_multisine_has_its_power_in_its_band():
    t = sample_times(20.0)
    force = multisine(t, (0.3, 5.0), rms=1.7)
    assert np.sqrt(np.mean(force[:-1] ** 2)) == pytest.approx(1.7, rel=1e-3)
    power = np.abs(np.fft.rfft(force[:-1])) ** 2
    freqs = np.fft.rfftfreq(force.size - 1, 1 / 200)
    inside = (freqs >= 0.29) & (freqs <= 5.01)
    assert power[inside].sum() > 0.999 * power.sum()


def test_predicted_stds_scale_with_the_noise_and_shrink_with_the_duration(default_scenario):
    prior = hidden_model(default_scenario.model.to_model(), 0.01)
    t = sample_times(6.0)
    force = multisine(t, (0.3, 5.0), rms=1.0)
    s0 = np.array([0.0, np.pi, 0.0, 0.0])
    base = predict(prior, t, force, s0, NAMES, noise=np.array([1e-4, 1e-3]))
    doubled = predict(prior, t, force, s0, NAMES, noise=np.array([2e-4, 2e-3]))
    np.testing.assert_allclose(doubled.std, 2 * base.std, rtol=1e-9)
    half = predict(prior, t[:601], force[:601], s0, NAMES, noise=np.array([1e-4, 1e-3]))
    assert np.all(half.std > base.std)


def test_a_short_design_stays_on_the_rail_and_beats_the_multisine(short_design, default_scenario):
    settings, design = short_design
    limit = default_scenario.limits.force
    assert design.status == "designed"
    assert min(design.rail_margins) >= 0.5 * settings.rail_margin
    assert np.max(np.abs(design.force)) <= settings.force_fraction * limit + 1e-9
    reference_rms = np.sqrt(np.mean(design.reference_force[:-1] ** 2))
    assert design.rms_force <= reference_rms * (1 + 1e-3)
    assert design.std_ratio[DESIGNED.index("friction.cart_coulomb")] < 0.5
    header, first = design.to_csv().splitlines()[:2]
    assert header == "t,F" and first.startswith("0.000000,")


def test_the_profile_is_piecewise_constant_on_its_holds(short_design):
    settings, design = short_design
    per_piece = int(round(settings.hold * settings.rate))
    pieces = design.force[:-1].reshape(-1, per_piece)
    np.testing.assert_array_equal(pieces, pieces[:, :1].repeat(per_piece, axis=1))


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"duration": 0.0}, "duration: must be > 0, got 0"),
        ({"hold": 0.05}, "hold: must be a multiple of 0.02 s, got 0.05"),
        ({"estimate": ("mass",)}, "estimate: unknown parameter 'mass'"),
        ({"force_fraction": 1.5}, r"force_fraction: must lie in \(0, 1\]"),
    ],
)
def test_bad_design_settings_are_refused(changes, message):
    with pytest.raises(ValueError, match=message):
        ExcitationSettings(**changes)
