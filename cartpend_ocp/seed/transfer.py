"""Rest-to-rest swings of the pendulum under a constant force, with and without friction.

A *transfer* takes the pendulum from rest in theta at ``theta_a`` (the cart moving at any
speed) to rest at ``theta_b`` under one constant force. Without friction the force is the
seed's Eq. 2.2 for the pair (``docs/model.md``), whatever the cart does:

    F = -(M+m) g (cos theta_b - cos theta_a) / (sin theta_b - sin theta_a)

With friction the theta-dynamics feel ``F - B_c(dx)`` and ``B_p(dtheta)``, so the force
depends on the cart's speed along the way; it is found by a one-dimensional root find on the
force: for each trial force the swing is simulated (CVODES) until ``dtheta`` first returns to
zero (:func:`come_to_rest`), and the force is adjusted until that angle is ``theta_b``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cartpend_ocp.physics.model import CartPendulum
from cartpend_ocp.physics.simulation import integrate_grid, integrate_interval
from cartpend_ocp.seed.analytic import raise_force

FORMULA = "frictionless formula"
"""``forces_from`` of a transfer whose force is Eq. 2.2."""
ROOT_FIND = "friction root find"
"""``forces_from`` of a transfer whose force was found by simulation and a root find."""
GRID_STEPS = 48
"""Output steps of the one CVODES run that brackets the return to rest."""
LONGEST_SWING = 20.0
"""Longest swing [s] looked at before a trial force counts as never coming to rest."""
ANGLE_TOL = 1e-11
"""The root find stops when the rest angle is this close to ``theta_b`` [rad]."""
MAX_TRIALS = 40
"""Most trial forces of one root find (each phase of the bracket search counts)."""
ACCEPT = 1e-9
"""Largest miss [rad] of the rest angle a friction root find may return."""


class TransferError(ValueError):
    """No constant force takes the pendulum from rest to rest between the two angles."""


@dataclass(frozen=True)
class Transfer:
    """One rest-to-rest swing under a constant force.

    Attributes
    ----------
    force : the constant force [N].
    duration : time from rest to rest [s].
    start, end : states ``(x, theta, dx, dtheta)`` at the two rests (4,) [m, rad, m/s, rad/s].
    target : the angle aimed at [rad]; ``end[1]`` misses it by ``miss``.
    forces_from : :data:`FORMULA` or :data:`ROOT_FIND`.
    trials : simulations the root find needed (0 for the formula's force, which is simulated
        once).
    """

    force: float
    duration: float
    start: np.ndarray
    end: np.ndarray
    target: float
    forces_from: str
    trials: int = 0

    @property
    def miss(self) -> float:
        """``end[1] - target`` [rad]."""
        return float(self.end[1] - self.target)


def has_friction(model: CartPendulum) -> bool:
    """True when any friction coefficient of ``model`` is non-zero."""
    f = model.friction
    coefficients = (f.cart_viscous, f.cart_coulomb, f.pendulum_viscous, f.pendulum_coulomb)
    return any(v != 0.0 for v in coefficients)


def frictionless_force(model: CartPendulum, theta_a: float, theta_b: float) -> float:
    """Eq. 2.2 for the pair [N] (the seed's :func:`~cartpend_ocp.analytic.raise_force`).

    Raises
    ------
    TransferError
        When no constant force swings the frictionless pendulum from ``theta_a`` to
        ``theta_b`` (equal sines, or it turns back or moves away).
    """
    try:
        return raise_force(model, theta_a, theta_b)
    except ValueError as err:
        raise TransferError(str(err)) from None


def come_to_rest(
    model: CartPendulum, start: np.ndarray, force: float, horizon: float
) -> tuple[float, np.ndarray]:
    """Time [s] and state (4,) where ``dtheta`` first returns to zero after ``start`` (4,).

    ``start`` is at rest in theta; the pendulum swings under the constant ``force`` [N].
    One CVODES run over ``horizon`` [s] (doubled until the return is inside it, up to
    :data:`LONGEST_SWING`) brackets the return; Newton's method on the time, safeguarded by
    bisection, from the grid point before it locates it to ~1e-15 s.

    Raises
    ------
    TransferError
        When the pendulum does not start to move, or does not come to rest within
        :data:`LONGEST_SWING` (it goes over the top).
    """
    start = np.asarray(start, dtype=float)
    push = float(model.derivative(start, force)[3])
    if abs(push) < 1e-12:
        raise TransferError(
            f"under F = {force:.6g} N the pendulum stays at rest at theta = {start[1]:.6g} rad"
        )
    sense = math.copysign(1.0, push)
    while horizon <= LONGEST_SWING:
        times = np.linspace(0.0, horizon, GRID_STEPS + 1)
        states = integrate_grid(model, start, force, times)
        turned = np.flatnonzero(sense * states[:, 3] <= 0.0)
        if turned.size:
            k = int(turned[0])
            before = start if k == 0 else states[k - 1]
            h = _rest_step(model, before, force, float(times[k + 1] - times[k]), sense)
            return float(times[k] + h), integrate_interval(model, before, force, h)
        horizon *= 2.0
    raise TransferError(
        f"under F = {force:.6g} N the pendulum from theta = {start[1]:.6g} rad does not come "
        f"to rest within {LONGEST_SWING:g} s"
    )


def _rest_step(
    model: CartPendulum, state: np.ndarray, force: float, width: float, sense: float
) -> float:
    """The time ``h`` in ``(0, width]`` [s] at which ``dtheta`` first returns to zero.

    ``dtheta`` has the sign ``sense`` at ``state`` (or is zero at the very start).
    """
    lo, hi = 0.0, width
    h = 0.5 * width
    for _ in range(80):
        end = integrate_interval(model, state, force, h)
        rate = sense * float(end[3])
        if rate > 0.0:
            lo = h
        elif rate < 0.0:
            hi = h
        else:
            return h
        slope = sense * float(model.derivative(end, force)[3])
        step = -rate / slope if slope < 0.0 else -math.inf
        h_next = h + step if lo < h + step < hi else 0.5 * (lo + hi)
        if abs(h_next - h) <= 1e-14 or hi - lo <= 1e-14:
            return h_next
        h = h_next
    return h


def transfer(model: CartPendulum, start: np.ndarray, theta_b: float) -> Transfer:
    """The constant-force swing from ``start`` (4,), at rest in theta, to rest at ``theta_b``.

    Without friction the force is Eq. 2.2 (:data:`FORMULA`); with friction it is found by
    :func:`friction_force` (:data:`ROOT_FIND`), starting from Eq. 2.2. Either way the swing
    is simulated, so ``end`` and ``duration`` are what the model does under the force.

    Raises
    ------
    TransferError
        When no constant force does it.
    """
    start = np.asarray(start, dtype=float)
    formula = frictionless_force(model, start[1], theta_b)
    if not has_friction(model):
        duration, end = come_to_rest(model, start, formula, _horizon(model))
        return Transfer(formula, duration, start, end, theta_b, FORMULA)
    return friction_force(model, start, theta_b, formula)


def friction_force(
    model: CartPendulum, start: np.ndarray, theta_b: float, guess: float
) -> Transfer:
    """The constant force [N] that brings the pendulum to rest at ``theta_b`` [rad] with friction.

    From ``start`` (4,), at rest in theta, with the friction of ``model``.
    A one-dimensional root find on the force: each trial is simulated until ``dtheta``
    returns to zero (:func:`come_to_rest`) and its miss ``theta_rest - theta_b`` is the
    residual; secant steps from ``guess`` (the frictionless force [N]) and ``guess`` plus the
    cart friction at the starting speed, then Illinois false position once the miss changes
    sign. The trial with the least miss is returned.

    Raises
    ------
    TransferError
        When no trial comes within :data:`ACCEPT` of ``theta_b`` in :data:`MAX_TRIALS`.
    """
    start = np.asarray(start, dtype=float)
    horizon = _horizon(model)
    sense = math.copysign(1.0, theta_b - start[1])
    trials: list[Transfer] = []

    def miss(force: float) -> float:
        if sense * float(model.derivative(start, force)[3]) <= 0.0:
            return -math.inf  # it does not move towards theta_b at all
        try:
            duration, end = come_to_rest(model, start, force, horizon)
        except TransferError:
            return math.inf  # it never comes to rest: over the top, far beyond theta_b
        trials.append(Transfer(force, duration, start, end, theta_b, ROOT_FIND))
        return sense * float(end[1] - theta_b)

    second = guess + float(model.friction.cart(start[2])) + 0.01 * (abs(guess) + 0.1)
    _secant(miss, guess, second)
    if not trials or min(abs(t.miss) for t in trials) > ACCEPT:
        found = f"best miss {min(abs(t.miss) for t in trials):.3g} rad" if trials else "none"
        raise TransferError(
            f"friction root find: no constant force brings the pendulum from theta = "
            f"{start[1]:.6g} rad to rest at {theta_b:.6g} rad ({found} in {len(trials)} trials)"
        )
    best = min(trials, key=lambda t: abs(t.miss))
    return Transfer(
        best.force, best.duration, start, best.end, theta_b, ROOT_FIND, trials=len(trials)
    )


def _secant(fun: Callable[[float], float], x0: float, x1: float) -> float:
    """A root of ``fun`` by secant steps, then Illinois false position once bracketed.

    ``fun`` may return ``+inf`` or ``-inf`` (far past or short of the root): such a trial
    halves the step back towards the last finite one.
    """
    f0, f1 = fun(x0), fun(x1)
    for _ in range(MAX_TRIALS):
        if math.isfinite(f1) and abs(f1) <= ANGLE_TOL:
            return x1
        if not math.isfinite(f1):
            x1 = 0.5 * (x0 + x1)
            f1 = fun(x1)
            continue
        if math.isfinite(f0) and f0 * f1 < 0.0:
            return _illinois(fun, x0, f0, x1, f1)
        step = -f1 * (x1 - x0) / (f1 - f0) if math.isfinite(f0) and f1 != f0 else x1 - x0
        x0, f0 = x1, f1
        x1, f1 = x1 + step, fun(x1 + step)
    return x1


def _illinois(fun: Callable[[float], float], a: float, fa: float, b: float, fb: float) -> float:
    """A root of ``fun`` inside the bracket ``[a, b]`` (``fa fb < 0``).

    False position, the value at an end kept twice halved (Illinois).
    """
    for _ in range(MAX_TRIALS):
        c = b - fb * (b - a) / (fb - fa)
        if not min(a, b) < c < max(a, b):
            c = 0.5 * (a + b)
        fc = fun(c)
        if not math.isfinite(fc):
            c = 0.5 * (a + b)
            fc = fun(c)
        if abs(fc) <= ANGLE_TOL or abs(b - a) <= 1e-15 * max(1.0, abs(c)):
            return c
        if fc * fb < 0.0:
            a, fa = b, fb
        else:
            fa *= 0.5
        b, fb = c, fc
    return b


def _horizon(model: CartPendulum) -> float:
    """First horizon [s] for :func:`come_to_rest`: a small-swing period, ``2 pi sqrt(l/g)``."""
    return 2.0 * math.pi * math.sqrt(model.rod_length / model.gravity)
