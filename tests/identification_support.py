"""Synthetic logs shared by the tests."""

from __future__ import annotations

import numpy as np

from cartpend_ocp.identify.rig import Rig, RigRun, Sensors, hidden_model, run_rig, sample_times
from cartpend_ocp.physics.model import CartPendulum

DESIGNED = ("cart_mass", "friction.cart_viscous", "friction.cart_coulomb")
"""The parameters the tests' short excitation design is made for."""


def multisine_force(t: np.ndarray, rms: float, seed: int, top: float = 6.0) -> np.ndarray:
    """A random-phase multisine (harmonics of 0.2 Hz up to ``top`` Hz) of ``rms`` [N]."""
    rng = np.random.default_rng(seed)
    freqs = np.arange(1, int(top / 0.2) + 1) * 0.2
    phases = rng.uniform(0, 2 * np.pi, freqs.size)
    force = np.sin(2 * np.pi * freqs[None, :] * t[:, None] + phases[None, :]).sum(axis=1)
    return force * rms / np.std(force)


def synthetic_run(
    nominal: CartPendulum,
    duration: float,
    *,
    seed: int = 0,
    smoothing: float = 1e-4,
    sensors: Sensors | None = None,
    rms: float = 2.5,
) -> RigRun:
    """The hidden rig behind ``nominal`` driven by a multisine from rest at x = 0."""
    t = sample_times(duration)
    rig = Rig(hidden_model(nominal, smoothing), sensors or Sensors())
    return run_rig(rig, t, multisine_force(t, rms, seed), [0.0, np.pi, 0.0, 0.0], seed=seed)
