"""Shared, costly results of the identify room's tests: one identification, one design."""

from __future__ import annotations

import pytest
from identification_support import DESIGNED, synthetic_run

from cartpend_ocp.identify.api import identify
from cartpend_ocp.identify.estimate import ProblemCache
from cartpend_ocp.identify.excite import ExcitationSettings, design_excitation
from cartpend_ocp.identify.rig import hidden_model


@pytest.fixture(scope="session")
def cache() -> ProblemCache:
    """Built output-error problems, shared (one build per log length)."""
    return ProblemCache(size=8)


@pytest.fixture(scope="session")
def identified(default_scenario, cache):
    """A 10 s log of the near-sign rig (smoothing 1e-4) with quantised encoders, identified
    with the default settings (a quarter held out, the smoothing check)."""
    run = synthetic_run(default_scenario.model.to_model(), 10.0, seed=3, rms=2.0)
    return run, identify(run.log, default_scenario, cache=cache)


@pytest.fixture(scope="session")
def short_design(default_scenario):
    """A 4 s design for three parameters on a prior with the rig's frictions."""
    prior = hidden_model(default_scenario.model.to_model(), 0.01)
    settings = ExcitationSettings(duration=4.0, max_iter=25, estimate=DESIGNED)
    rail, limit = default_scenario.limits.rail, default_scenario.limits.force
    return settings, design_excitation(prior, tuple(rail), limit, settings)
