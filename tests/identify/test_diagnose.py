"""Warnings: reversal counting, parameters not identified."""

from __future__ import annotations

import numpy as np

from cartpend_ocp.identify.diagnose import _parameter_warnings, count_reversals
from cartpend_ocp.identify.result import ParameterEstimate


def test_count_reversals_of_a_sine():
    """Three periods from just after an upward crossing: six crossings, but after the last
    the sine does not reach the speed again, so five reversals count."""
    t = np.linspace(0.0, 3.0, 3001)
    assert count_reversals(np.sin(2 * np.pi * t + 0.1), 0.5) == 5
    assert count_reversals(np.sin(2 * np.pi * t + 1.0), 0.5) == 6
    assert count_reversals(np.sin(2 * np.pi * t + 0.1), 1.5) == 0


def test_a_dither_around_zero_is_no_reversal():
    rng = np.random.default_rng(0)
    assert count_reversals(0.001 * rng.standard_normal(1000), 0.01) == 0


def _estimate(value, std):
    return ParameterEstimate("friction.cart_coulomb", value, std, (0, 0), std, 0.5, "N")


def test_a_wide_estimate_is_not_identified():
    (line,) = _parameter_warnings(_estimate(0.1, 0.08))
    assert line.startswith("friction.cart_coulomb: not identified") and "80 %" in line
    assert _parameter_warnings(_estimate(0.1, 0.01)) == []


def test_an_estimate_on_its_bound_is_flagged():
    (line,) = _parameter_warnings(_estimate(0.0, 0.01))
    assert "at its lower bound 0" in line
