"""Velocity reversals of a trajectory: where smoothed Coulomb friction turns over.

With ``B(v) = b_c tanh(v / eps)`` the friction flips from ``-b_c`` to ``+b_c`` while the
velocity ``v`` crosses ``|v| < eps``, which takes ``eps / |dv/dt|`` seconds (the *layer*):
0.3-6 ms on the rig's tasks, against mesh intervals of 20-50 ms. A collocation polynomial of
fixed degree cannot follow the flip inside one interval; the interval defect there is about
``flip h / 2`` (``flip = b_c / inertia``, ``h`` the interval), first order in ``h``.
:func:`find_reversals` locates the flips on a trajectory's interpolant, so that a mesh can be
cut at them (:mod:`cartpend_ocp.solve.phase_mesh`) and pictures can mark them.

A start or goal at rest is a reversal too (the velocity leaves or reaches 0 there), one-sided.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.schema import Scenario

SAMPLES_PER_INTERVAL = 16
"""Points per mesh interval at which the velocities are sampled for sign changes."""
VELOCITY_COLUMNS = {"cart": 2, "pendulum": 3}
"""The state column of each friction joint's velocity (``dx``, ``dtheta``)."""
FLAT = 1e-9
"""Accelerations [m/s^2 or rad/s^2] below this are taken as this (a velocity touching 0)."""
AT_REST = 1e-9
"""A start or goal velocity [m/s or rad/s] at most this is at rest."""


@dataclass(frozen=True)
class Reversal:
    """One velocity reversal of one joint.

    Attributes
    ----------
    time : when the velocity crosses 0 [s].
    joint : ``"cart"`` or ``"pendulum"``.
    acceleration : ``dv/dt`` there [m/s^2 or rad/s^2].
    layer : ``eps / |dv/dt|`` [s], how long the smoothed friction takes to flip.
    flip : the joint's acceleration change from its Coulomb friction turning on
        [m/s^2 or rad/s^2] (:func:`coulomb_acceleration`; twice this across a reversal).
    interior : False for a start or goal at rest (a one-sided flip).
    """

    time: float
    joint: str
    acceleration: float
    layer: float
    flip: float
    interior: bool = True

    @property
    def unresolved_error(self) -> float:
        """Velocity error [m/s or rad/s] of an interval much longer than the layer.

        One that starts or ends at the reversal: its polynomial misses the layer's
        ``integral of (1 - tanh)``, ``layer ln 2``, of the flip.
        """
        return self.flip * self.layer * float(np.log(2.0))


def friction_joints(scenario: Scenario) -> tuple[str, ...]:
    """The joints with Coulomb friction (``cart``, ``pendulum``), in that order."""
    fr = scenario.model.friction
    joints = [("cart", fr.cart_coulomb), ("pendulum", fr.pendulum_coulomb)]
    return tuple(name for name, coulomb in joints if coulomb > 0.0)


def find_reversals(
    scenario: Scenario, trajectory: Trajectory, times: np.ndarray | None = None
) -> tuple[Reversal, ...]:
    """Every sign change of ``dx`` and ``dtheta`` on the trajectory's interpolant, in time order.

    Sampled at ``times`` (K,) [s], the nodes among them (default: :data:`SAMPLES_PER_INTERVAL`
    times per interval), each crossing located by linear interpolation between the two
    samples around it (the layer sized from the slope there).
    Only the joints with Coulomb friction are looked at; a start or goal at rest counts as
    a one-sided reversal. A sample exactly at 0 (a node where the velocity is held at 0)
    takes the sign before it, so that the crossing is found once, at the zero.
    """
    joints = friction_joints(scenario)
    if not joints:
        return ()
    times = _sample_times(trajectory.t) if times is None else np.asarray(times, dtype=float)
    states = trajectory.state_at(times)
    found = []
    for joint in joints:
        column = VELOCITY_COLUMNS[joint]
        found += _crossings(scenario, joint, times, states[:, column])
        found += _rests(scenario, joint, trajectory, times, states[:, column])
    return tuple(sorted(found, key=lambda r: r.time))


def coulomb_acceleration(scenario: Scenario, joint: str) -> float:
    """``b_c / inertia`` [m/s^2 or rad/s^2]: a joint's acceleration from its Coulomb friction.

    The inertia is the joint's own (``M + m`` for the cart, ``m l^2`` for the pendulum),
    times the largest coupling factor ``1 / (1 - m cos^2 / (M + m)) <= (M + m) / M``: an
    upper bound of the change.
    """
    mod, fr = scenario.model, scenario.model.friction
    M, m, l = mod.cart_mass, mod.pendulum_mass, mod.rod_length
    coupling = (M + m) / M
    if joint == "cart":
        return coupling * fr.cart_coulomb / (M + m)
    return coupling * fr.pendulum_coulomb / (m * l**2)


def _sample_times(t: np.ndarray) -> np.ndarray:
    u = np.arange(SAMPLES_PER_INTERVAL) / SAMPLES_PER_INTERVAL
    return np.append((t[:-1, None] + np.diff(t)[:, None] * u[None, :]).ravel(), t[-1])


def _crossings(
    scenario: Scenario, joint: str, times: np.ndarray, velocity: np.ndarray
) -> list[Reversal]:
    """The interior sign changes of ``velocity`` sampled at ``times``."""
    sign = _filled_signs(velocity)
    out = []
    for i in np.flatnonzero(sign[:-1] * sign[1:] < 0):
        v0, v1, t0, t1 = velocity[i], velocity[i + 1], times[i], times[i + 1]
        slope = (v1 - v0) / (t1 - t0)
        out.append(_reversal(scenario, joint, t0 - v0 / slope, slope, True))
    return out


def _filled_signs(velocity: np.ndarray) -> np.ndarray:
    """Signs of ``velocity``, each 0 replaced by the last nonzero sign before it.

    A velocity within :data:`AT_REST` of 0 counts as 0 (a pinned node or an end at rest,
    evaluated on a polynomial, is 0 only to rounding). Zeros before the first nonzero sign
    take that sign.
    """
    sign = np.where(np.abs(velocity) <= AT_REST, 0.0, np.sign(velocity))
    nonzero = np.flatnonzero(sign)
    if nonzero.size == 0:
        return sign
    last = np.maximum.accumulate(np.where(sign != 0, np.arange(sign.size), -1))
    return np.where(last >= 0, sign[np.maximum(last, 0)], sign[nonzero[0]])


def _rests(
    scenario: Scenario,
    joint: str,
    trajectory: Trajectory,
    times: np.ndarray,
    velocity: np.ndarray,
) -> list[Reversal]:
    """The start and the goal, when the joint is at rest there (one-sided reversals)."""
    out = []
    for end, (i, j) in ((0, (0, 1)), (-1, (-2, -1))):
        if abs(trajectory.states[end, VELOCITY_COLUMNS[joint]]) <= AT_REST:
            slope = (velocity[j] - velocity[i]) / (times[j] - times[i])
            out.append(_reversal(scenario, joint, float(times[end]), slope, False))
    return out


def _reversal(
    scenario: Scenario, joint: str, time: float, slope: float, interior: bool
) -> Reversal:
    eps = scenario.model.friction.smoothing
    acceleration = float(slope) if abs(slope) > FLAT else FLAT
    flip = coulomb_acceleration(scenario, joint)
    return Reversal(float(time), joint, acceleration, eps / abs(acceleration), flip, interior)
