"""Experiment design: the multisine reference, the predictions, a short design."""

from __future__ import annotations

import numpy as np
import pytest

from cartpend_ocp.identify.excite import ExcitationSettings, design_excitation
from cartpend_ocp.identify.information import multisine, predict
from cartpend_ocp.identify.rig import hidden_model, sample_times

NAMES = ("cart_mass", "friction.cart_viscous", "friction.cart_coulomb")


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


@pytest.mark.slow
def test_a_short_design_stays_on_the_rail_and_beats_the_multisine(default_scenario):
    prior = hidden_model(default_scenario.model.to_model(), 0.01)
    settings = ExcitationSettings(duration=5.0, hold=0.1, max_iter=60, estimate=NAMES)
    rail, limit = default_scenario.limits.rail, default_scenario.limits.force
    design = design_excitation(prior, rail, limit, settings)
    assert min(design.rail_margins) >= 0.5 * settings.rail_margin
    assert np.max(np.abs(design.force)) <= settings.force_fraction * limit + 1e-9
    reference_rms = np.sqrt(np.mean(design.reference_force[:-1] ** 2))
    assert design.rms_force <= reference_rms * (1 + 1e-3)
    assert design.std_ratio[NAMES.index("friction.cart_coulomb")] < 1.0
    header, first = design.to_csv().splitlines()[:2]
    assert header == "t,F" and first.startswith("0.000000,")
