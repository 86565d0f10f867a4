"""Calibration: with the plant equal to the estimator's model, the 95 % intervals cover.

50 random logs of 2 s at 200 Hz (random true parameters around the rig's, random multisine
phases, gaussian noise, no quantisation; the plant's smoothing the estimator's 0.01), each
fitted whole. Each parameter's coverage is a binomial count: with a true rate of 95 % it is
below 43 of 50 with probability 0.003, so 43 is the per-parameter bound; pooled over the five
parameters (250 intervals) it lies in [90 %, 99 %] with probability 0.999. (Measured over 200
such logs: 93-96 % per parameter, 94.3 % pooled; over 200 logs of 5 s, 95.9 % pooled.)
"""

from __future__ import annotations

import numpy as np
from identification_support import multisine_force

from cartpend_ocp.identify.api import IdentifySettings, identify
from cartpend_ocp.identify.discrete import PARAMETERS, parameter_vector
from cartpend_ocp.identify.rig import IDEAL_SENSORS, Rig, random_plant, run_rig, sample_times

LOGS, DURATION, SMOOTHING = 50, 2.0, 0.01


def test_the_95_percent_intervals_cover_the_truth(default_scenario, cache):
    nominal = default_scenario.model.to_model()
    settings = IdentifySettings(
        smoothing=SMOOTHING, validate_fraction=0.0, allow_off_rail=True, smoothing_check=False
    )
    t = sample_times(DURATION)
    inside = []
    for i in range(LOGS):
        rng = np.random.default_rng(1000 + i)
        plant = random_plant(nominal, rng, SMOOTHING)
        force = multisine_force(t, 2.5, seed=1000 + i, top=5.8)
        run = run_rig(Rig(plant, IDEAL_SENSORS), t, force, [0.0, np.pi, 0.0, 0.0], seed=i)
        result = identify(run.log, default_scenario, settings, cache)
        assert result.status == "identified", result.message
        truth = parameter_vector(plant)
        inside.append(
            [e.ci95[0] <= truth[PARAMETERS.index(e.name)] <= e.ci95[1] for e in result.estimates]
        )
    coverage = np.mean(inside, axis=0)
    assert np.all(coverage >= 43 / 50), dict(zip(settings.estimate, coverage, strict=True))
    assert 0.90 <= np.mean(inside) <= 0.99
