"""The estimator's discrete model: RK4 order, parameter vector, Jacobians."""

from __future__ import annotations

import numpy as np
import pytest

from cartpend_ocp.identify.discrete import (
    PARAMETERS,
    model_of,
    parameter_vector,
    sample_step,
    step_jacobian,
)
from cartpend_ocp.physics.model import CartPendulum, Friction
from cartpend_ocp.physics.simulation import integrate_interval

MODEL = CartPendulum(1.1, 0.2, 0.3, friction=Friction(1.5, 0.4, 1e-3, 2e-3, smoothing=0.1))
STATE = np.array([0.1, 2.6, 0.4, -3.0])


def test_parameter_vector_round_trip():
    vector = parameter_vector(MODEL)
    assert dict(zip(PARAMETERS, vector, strict=True))["friction.cart_coulomb"] == 0.4
    again = model_of(vector, 0.1, MODEL.pulley_radius)
    assert again == MODEL


def test_rk4_is_fourth_order_against_cvodes():
    """Halving the step divides the error over one interval by about 16."""
    h, force = 0.04, 2.5
    exact = integrate_interval(MODEL, STATE, force, h)
    errors = [
        np.max(
            np.abs(
                np.asarray(sample_step(n)(STATE, force, h, parameter_vector(MODEL), 0.1)).ravel()
                - exact
            )
        )
        for n in (1, 2, 4)
    ]
    assert 12 < errors[0] / errors[1] < 20
    assert 12 < errors[1] / errors[2] < 20


def test_step_jacobian_matches_finite_differences():
    params = parameter_vector(MODEL)
    A, B = (np.asarray(m) for m in step_jacobian(4)(STATE, 1.0, 0.005, params, 0.1))
    step = sample_step(4)

    def at(s, p):
        return np.asarray(step(s, 1.0, 0.005, p, 0.1)).ravel()

    for i in range(4):
        d = np.zeros(4)
        d[i] = 1e-6
        np.testing.assert_allclose(
            (at(STATE + d, params) - at(STATE - d, params)) / 2e-6, A[:, i], atol=1e-7
        )
    for j in range(len(PARAMETERS)):
        d = np.zeros(len(PARAMETERS))
        d[j] = 1e-4 * max(abs(params[j]), 1e-3)
        fd = (at(STATE, params + d) - at(STATE, params - d)) / (2 * d[j])
        np.testing.assert_allclose(fd, B[:, j], rtol=1e-5, atol=1e-8)


@pytest.mark.parametrize("substeps", [0, -1])
def test_sample_step_needs_a_substep(substeps):
    with pytest.raises(ValueError, match="substeps: must be >= 1"):
        sample_step(substeps)
