"""The output-error fit: exact recovery from an exact log, both Hessians at one optimum."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from identification_support import multisine_force

from cartpend_ocp.identify.discrete import (
    PARAMETERS,
    SEED_ESTIMATED,
    parameter_vector,
    simulate_samples,
)
from cartpend_ocp.identify.estimate import FitData, ProblemCache, Structure
from cartpend_ocp.identify.initial import equation_error_guess, smooth_log
from cartpend_ocp.identify.log import RigLog
from cartpend_ocp.identify.rig import hidden_model, sample_times
from cartpend_ocp.physics.model import CartPendulum

NOMINAL = CartPendulum(1.0, 0.2, 0.3)
TRUTH = hidden_model(NOMINAL, smoothing=0.01)
INDEX = [PARAMETERS.index(n) for n in SEED_ESTIMATED]


@pytest.fixture(scope="module")
def exact_log() -> tuple[RigLog, np.ndarray]:
    """A 3 s log of the estimator's own discrete model, no noise, and its states."""
    t = sample_times(3.0)
    force = multisine_force(t, 2.5, seed=4)
    states = simulate_samples(
        parameter_vector(TRUTH), 0.01, [0.0, np.pi, 0.1, -0.5], force[:-1], np.diff(t), 4
    )
    return RigLog(t, states[:, 0], states[:, 1], force), states


def _data(log: RigLog) -> FitData:
    smoothed = smooth_log(log)
    guess = equation_error_guess(smoothed, log, parameter_vector(NOMINAL), 0.01)
    return FitData(
        log.measured,
        log.force[:-1],
        log.intervals,
        guess,
        0.01,
        np.array([1e-4, 1e-3]),
        smoothed.states,
    )


@pytest.mark.parametrize("hessian", ["gauss-newton", "exact"])
def test_an_exact_log_gives_the_true_parameters_and_velocities(exact_log, hessian):
    log, states = exact_log
    data = _data(log)
    assert np.max(np.abs(data.params[INDEX] / parameter_vector(TRUTH)[INDEX] - 1)) > 0.01
    fit = ProblemCache().get(Structure(log.samples, SEED_ESTIMATED, 4, hessian)).solve(data)
    assert fit.converged, fit.status
    np.testing.assert_allclose(fit.params[INDEX], parameter_vector(TRUTH)[INDEX], rtol=1e-5)
    np.testing.assert_allclose(fit.states[0, 2:], [0.1, -0.5], atol=1e-6)  # initial rates
    assert fit.max_gap < 1e-9


def test_the_held_parameters_stay(exact_log):
    log, _ = exact_log
    names = ("cart_mass", "friction.cart_viscous")
    data = _data(log)
    truth = parameter_vector(TRUTH)
    data = replace(data, params=np.where(np.isin(np.arange(8), INDEX[2:]), truth, data.params))
    fit = ProblemCache().get(Structure(log.samples, names, 4, "gauss-newton")).solve(data)
    assert fit.converged
    np.testing.assert_array_equal(fit.params[INDEX[2:]], truth[INDEX[2:]])
    np.testing.assert_allclose(fit.params[INDEX[:2]], truth[INDEX[:2]], rtol=1e-5)


def test_the_cache_builds_each_structure_once():
    cache = ProblemCache(size=2)
    a = Structure(50, ("cart_mass",), 2, "gauss-newton")
    assert cache.get(a) is cache.get(a)
    cache.get(replace(a, samples=51))
    cache.get(replace(a, samples=52))
    assert cache.get(a) is not None  # rebuilt after being evicted, no error
