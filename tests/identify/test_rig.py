"""The synthetic rig: encoders, noise, and a near-sign Coulomb friction that sticks."""

from __future__ import annotations

import numpy as np

from cartpend_ocp.identify.rig import Rig, Sensors, hidden_model, run_rig, sample_times
from cartpend_ocp.physics.model import CartPendulum

NOMINAL = CartPendulum(1.0, 0.2, 0.3)


def test_readings_are_whole_encoder_counts():
    t = sample_times(1.0)
    run = run_rig(Rig(hidden_model(NOMINAL)), t, 2.0 * np.sin(5 * t), [0.0, np.pi, 0.0, 0.0])
    counts_x = run.log.x / 0.02e-3
    counts_theta = run.log.theta / (2 * np.pi / 4096)
    np.testing.assert_allclose(counts_x, np.round(counts_x), atol=1e-6)
    np.testing.assert_allclose(counts_theta, np.round(counts_theta), atol=1e-6)


def test_the_noise_has_the_asked_spread():
    t = sample_times(20.0)
    sensors = Sensors(x_noise=0.2e-3, theta_noise=1e-3, x_resolution=0.0, theta_counts=0)
    run = run_rig(Rig(hidden_model(NOMINAL), sensors), t, np.zeros(t.size), [0.0, np.pi, 0.0, 0.0])
    assert 0.19e-3 < np.std(run.log.x - run.states[:, 0]) < 0.21e-3
    assert 0.95e-3 < np.std(run.log.theta - run.states[:, 1]) < 1.05e-3


def test_a_push_below_the_coulomb_friction_does_not_move_the_cart():
    """0.4 N against 0.55 N of Coulomb friction (smoothing 1e-4): the cart creeps by less
    than the smoothing allows (v < 1e-4 m/s), while 0.7 N moves it by centimetres."""
    t = sample_times(1.0)
    rig = Rig(hidden_model(NOMINAL, smoothing=1e-4))
    held = run_rig(rig, t, np.full(t.size, 0.4), [0.0, np.pi, 0.0, 0.0]).states
    moved = run_rig(rig, t, np.full(t.size, 0.7), [0.0, np.pi, 0.0, 0.0]).states
    assert np.max(np.abs(held[:, 0])) < 1e-4
    assert moved[-1, 0] > 0.01
