"""Known trajectories and an independent integrator for the friction tests."""

from __future__ import annotations

import numpy as np

from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.schema import Scenario

OMEGA, A, B = 5.0, 0.3, 2.0
"""``dx = A sin(OMEGA t)``, ``dtheta = B cos(OMEGA t)`` in :func:`sine_trajectory`."""
RK4_STEP = 1e-4
"""Longest sub-step [s] of :func:`rk4_defects`: every interval takes as many steps as the
longest needs, so a graded interval of 1 ms takes steps of a few microseconds (on the
swing-up the defects agree with those at 2e-5 to 1e-12)."""


def sine_trajectory(nodes: np.ndarray) -> Trajectory:
    """dx = A sin(w t), dtheta = B cos(w t) (positions their integrals), with an exact sampler.

    The cart reverses at k pi / w (at rest at t = 0), the pendulum at (k + 1/2) pi / w.
    """

    def states(t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return np.stack(
            [
                -A / OMEGA * np.cos(OMEGA * t),
                np.pi + B / OMEGA * np.sin(OMEGA * t),
                A * np.sin(OMEGA * t),
                B * np.cos(OMEGA * t),
            ],
            axis=-1,
        )

    return Trajectory(nodes, states(nodes), np.zeros(nodes.size), sampler=states)


def rk4_defects(scenario: Scenario, trajectory: Trajectory) -> np.ndarray:
    """Interval defects (N,) by classical RK4 with steps of at most :data:`RK4_STEP`.

    All intervals at once, each from its node under its constant force: a second integrator
    beside the verification's CVODES.
    """
    model = scenario.model.to_model()
    s, force = trajectory.states[:-1].copy(), trajectory.force[:-1]
    h = np.diff(trajectory.t)
    steps = int(np.ceil(h.max() / RK4_STEP))
    dt = (h / steps)[:, None]

    def f(x: np.ndarray) -> np.ndarray:
        return model.derivative(x, force)

    for _ in range(steps):
        k1 = f(s)
        k2 = f(s + dt / 2 * k1)
        k3 = f(s + dt / 2 * k2)
        k4 = f(s + dt * k3)
        s = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.max(np.abs(s - trajectory.states[1:]), axis=1)
