"""The five-phase rest-to-rest family, frictionless, in closed form and by quadrature.

For a raise ``delta`` [rad] (signed) from the hanging angle ``theta_d`` the family is

1. raise ``theta_d -> theta_t = theta_d + delta`` under ``F1`` (Eq. 2.2);
2. carry at ``theta_t`` for ``t`` [s], ``xdd = a = g tan(theta_t)``, ``F2 = (M+m) a``;
3. swing over ``theta_t -> theta_m = theta_d - delta`` under ``F = 0`` (Eq. 2.2 gives 0);
4. carry at ``theta_m`` for ``t`` [s], ``xdd = -a``, ``F = -F2``;
5. lower ``theta_m -> theta_d`` under ``F5 = -F1``.

Frictionless, every swing is a rest-to-rest transfer whatever the cart does, and momentum
gives the cart exactly: over a constant-force phase from rest in theta at ``theta_a`` with the
cart at speed ``u``, ``(M+m) dx + m l cos(theta) dtheta = (M+m) u + F tau``, so

    x(tau) = x_a + u tau + F tau^2 / (2 (M+m)) - m l (sin theta(tau) - sin theta_a) / (M+m).

The cart's speed gains ``F1 T1 / (M+m)`` in the raise, ``a t`` in the carry, nothing in the
free swing, ``-a t4`` in the second carry and ``-F1 T1 / (M+m)`` in the lowering (``T5 = T1``,
the mirror image reversed in time): the cart ends at rest exactly when both carries last the
same ``t``. The distance covered is then quadratic in ``t``,

    D(t) = D0 + (2 u1 + a T3) t + a t^2,

``D0`` the distance of the three swings alone, ``u1 = F1 T1 / (M+m)``; so ``t`` is the
non-negative root for the goal's distance (closed form), when there is one.

The swing durations are quadratures of the seed's energy integral (Eq. 2.1 with
``psi = alpha(theta0)/alpha(theta)``): ``alpha thd^2 = E(theta)``, where for a force that
brings the pendulum to rest at ``theta_b``

    E(theta) = 4 K sin((theta - theta_a) / 2) sin((theta - theta_b) / 2),
    K = F m l / (M+m) sin(w) + m g l cos(w),   w = (theta_a + theta_b) / 2,

so ``K < 0`` is the condition for the swing to exist. With ``theta = theta_a + (theta_b -
theta_a) (1 - cos phi) / 2`` the integrand of ``t = int dtheta / thd`` becomes smooth on
``phi in [0, pi]``:

    dt / dphi = sqrt(alpha(theta) / (-K sinc(D s^2 / 2) sinc(D c^2 / 2))),

``D = |theta_b - theta_a|``, ``s, c = sin, cos(phi / 2)``, ``sinc(u) = sin(u) / u``: Gauss-
Legendre quadrature converges spectrally. No simulation is needed to scan the raise angle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cartpend_ocp.physics.model import CartPendulum
from cartpend_ocp.physics.obstacles import Obstacle, rod_distance

GAUSS_POINTS = 48
"""Gauss-Legendre points of a swing's duration (spectral: 1e-14 relative from ~30 on)."""
_GAUSS = tuple(np.polynomial.legendre.leggauss(GAUSS_POINTS))
PATH_POINTS = 1000
"""Points along each swing of a :meth:`Member.path` (uniform in ``phi``)."""
CARRY_SPACING = 5e-4
"""Cart travel [m] between the points of a carry in :meth:`Member.path`."""


def pair_force(model: CartPendulum, theta_a: float, theta_b: float) -> float:
    """Eq. 2.2 for the pair [N], unchecked.

    :func:`swing_constant` says whether the swing exists;
    :func:`cartpend_ocp.seed.transfer.frictionless_force` checks and raises.
    """
    M, m, g = model.cart_mass, model.pendulum_mass, model.gravity
    dsin = math.sin(theta_b) - math.sin(theta_a)
    return -(M + m) * g * (math.cos(theta_b) - math.cos(theta_a)) / dsin


def swing_constant(model: CartPendulum, theta_a: float, theta_b: float, force: float) -> float:
    """``K`` [N m] of the energy integral.

    The swing from rest to rest exists iff ``K < 0`` (and ``|theta_b - theta_a| < 2 pi``).
    """
    M, m, l, g = model.cart_mass, model.pendulum_mass, model.rod_length, model.gravity
    w = 0.5 * (theta_a + theta_b)
    return force * m * l / (M + m) * math.sin(w) + m * g * l * math.cos(w)


def _rate_of_time(
    model: CartPendulum, theta_a: float, theta_b: float, force: float, phi: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``dt / dphi`` [s] at ``phi`` (any shape) and ``theta(phi)`` [rad]."""
    M, m, l = model.cart_mass, model.pendulum_mass, model.rod_length
    span = abs(theta_b - theta_a)
    phi = np.asarray(phi, dtype=float)
    theta = theta_a + (theta_b - theta_a) * 0.5 * (1.0 - np.cos(phi))
    alpha = m * l**2 - m**2 * l**2 * np.cos(theta) ** 2 / (M + m)
    k = swing_constant(model, theta_a, theta_b, force)
    s2, c2 = np.sin(0.5 * phi) ** 2, np.cos(0.5 * phi) ** 2
    sinc = np.sinc(span * s2 / (2 * math.pi)) * np.sinc(span * c2 / (2 * math.pi))
    return np.sqrt(alpha / (-k * sinc)), theta


def swing_duration(model: CartPendulum, theta_a: float, theta_b: float, force: float) -> float:
    """Time [s] from rest at ``theta_a`` to rest at ``theta_b`` under ``force`` [N].

    ``force`` is Eq. 2.2's for the pair; by Gauss-Legendre quadrature; nan when the swing does
    not exist.
    """
    if (
        not swing_constant(model, theta_a, theta_b, force) < 0
        or abs(theta_b - theta_a) >= 2 * math.pi
    ):
        return math.nan
    nodes, weights = _GAUSS
    rate, _ = _rate_of_time(model, theta_a, theta_b, force, 0.5 * math.pi * (nodes + 1.0))
    return float(0.5 * math.pi * np.dot(weights, rate))


def swing_path(
    model: CartPendulum, theta_a: float, theta_b: float, force: float, points: int = PATH_POINTS
) -> tuple[np.ndarray, np.ndarray]:
    """Times (points,) [s] from the start and angles (points,) [rad] along the swing.

    Uniform in ``phi``: the cumulative trapezoid of ``dt/dphi``, scaled to
    :func:`swing_duration`.
    """
    phi = np.linspace(0.0, math.pi, points)
    rate, theta = _rate_of_time(model, theta_a, theta_b, force, phi)
    t = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(phi))])
    return t * swing_duration(model, theta_a, theta_b, force) / t[-1], theta


@dataclass(frozen=True)
class Member:
    """One member of the family: the raise ``delta`` and the carries ``t`` [s].

    Attributes
    ----------
    delta : signed raise [rad]; ``theta_t = theta_down + delta``, ``theta_m = theta_down -
        delta``.
    theta_down : the hanging angle of the start and the goal [rad].
    forces : ``(F1, F2, F5)`` [N]: raise, first carry (the second is ``-F2``), lowering.
    durations : ``(T1, T3, T5)`` [s]: raise, swing over, lowering.
    carry : ``t`` [s], each carry's duration; None when no ``t >= 0`` reaches the goal.
    shortest : ``D0`` [m], the signed distance without carries.
    """

    delta: float
    theta_down: float
    forces: tuple[float, float, float]
    durations: tuple[float, float, float]
    carry: float | None
    shortest: float

    @property
    def duration(self) -> float:
        """Whole duration [s] (the carries of length 0 when ``carry`` is None)."""
        return sum(self.durations) + 2.0 * (self.carry or 0.0)

    @property
    def peak_force(self) -> float:
        """Largest ``|F|`` [N]; the carry force counts only when the carries last."""
        f1, f2, f5 = self.forces
        return max(abs(f1), abs(f5), abs(f2) if (self.carry or 0.0) > 0.0 else 0.0)

    def effort(self) -> float:
        """``integral F^2 dt`` [N^2 s]."""
        (f1, f2, f5), (t1, _, t5) = self.forces, self.durations
        return f1**2 * t1 + f5**2 * t5 + 2.0 * f2**2 * (self.carry or 0.0)

    def path(self, model: CartPendulum, x_start: float, near: Windows | None = None) -> np.ndarray:
        """Cart position and angle along the whole transfer, (K, 2) [m, rad].

        The swings are sampled uniformly in ``phi`` (:data:`PATH_POINTS` each). A carry holds
        its angle while the cart covers an x-range: that range's ends, and every
        :data:`CARRY_SPACING` inside the cart positions ``near`` (``(low, high)`` pairs [m];
        None: the whole range), where the rod may come close to an obstacle. With ``carry``
        None, the transfer without carries.
        """
        M, m, l = model.cart_mass, model.pendulum_mass, model.rod_length
        lever = m * l / (M + m)
        theta_t, theta_m = self.theta_down + self.delta, self.theta_down - self.delta
        f1, _, f5 = self.forces
        t, accel = self.carry or 0.0, model.gravity * math.tan(theta_t)
        pieces, x, speed = [], x_start, 0.0
        for theta_a, theta_b, force, hold in (
            (self.theta_down, theta_t, f1, t),
            (theta_t, theta_m, 0.0, t),
            (theta_m, self.theta_down, f5, None),
        ):
            tau, theta = swing_path(model, theta_a, theta_b, force)
            xs = (
                x
                + speed * tau
                + force * tau**2 / (2 * (M + m))
                - lever * (np.sin(theta) - math.sin(theta_a))
            )
            pieces.append(np.column_stack([xs, theta]))
            x, speed = xs[-1], speed + force * tau[-1] / (M + m)
            if hold is not None:
                pieces.append(_carry_path(x, speed, accel, hold, theta_b, near))
                x, speed = x + speed * hold + 0.5 * accel * hold**2, speed + accel * hold
                accel = -accel
        return np.vstack(pieces)


Windows = tuple[tuple[float, float], ...]
"""Cart positions ``(low, high)`` [m] where a carry's path is sampled densely."""


def _carry_path(
    x: float, speed: float, accel: float, hold: float, theta: float, near: Windows | None
) -> np.ndarray:
    """(K, 2): the x-range one carry of ``hold`` [s] covers, at its held angle ``theta``.

    The range's ends (the start, the end and a turning point inside), and every
    :data:`CARRY_SPACING` within each of ``near`` (all of it when None).
    """
    ends = [x, x + speed * hold + 0.5 * accel * hold**2]
    if accel != 0.0 and 0.0 < -speed / accel < hold:
        ends.append(x - 0.5 * speed**2 / accel)
    low, high = min(ends), max(ends)
    inside = [(low, high)] if near is None else near
    dense = [
        np.arange(max(a, low), min(b, high), CARRY_SPACING)
        for a, b in inside
        if min(b, high) > max(a, low)
    ]
    xs = np.concatenate([np.array(ends), *dense])
    return np.column_stack([xs, np.full(xs.size, theta)])


def near_obstacles(obstacles: tuple[Obstacle, ...], rod_length: float, needed: float) -> Windows:
    """Cart positions [m] where a rod of ``rod_length`` [m] may come within ``needed`` [m].

    Of any of ``obstacles``, at any angle: each obstacle's x-extent widened by the rod's
    length, ``needed`` and one :data:`CARRY_SPACING`.
    """
    reach = rod_length + needed + CARRY_SPACING
    return tuple((low - reach, high + reach) for low, high in map(_horizontal_extent, obstacles))


def member(
    model: CartPendulum, theta_down: float, delta: float, distance: float | None
) -> Member | None:
    """The family's member for the raise ``delta`` [rad] reaching ``distance`` [m].

    ``distance`` is signed, goal minus start; None: no carries. None when one of the member's
    swings does not exist.
    """
    theta_t, theta_m = theta_down + delta, theta_down - delta
    M, m, l, g = model.cart_mass, model.pendulum_mass, model.rod_length, model.gravity
    if abs(math.sin(delta)) < 1e-9 or abs(math.cos(theta_t)) < 1e-9:
        return None
    f1 = pair_force(model, theta_down, theta_t)
    f5 = pair_force(model, theta_m, theta_down)
    t1 = swing_duration(model, theta_down, theta_t, f1)
    t3 = swing_duration(model, theta_t, theta_m, 0.0)
    t5 = swing_duration(model, theta_m, theta_down, f5)
    if not all(math.isfinite(v) for v in (t1, t3, t5)):
        return None
    lever = m * l / (M + m)
    u1 = f1 * t1 / (M + m)
    x1 = f1 * t1**2 / (2 * (M + m)) - lever * (math.sin(theta_t) - math.sin(theta_down))
    x3 = u1 * t3 - lever * (math.sin(theta_m) - math.sin(theta_t))
    x5 = u1 * t5 + f5 * t5**2 / (2 * (M + m)) - lever * (math.sin(theta_down) - math.sin(theta_m))
    accel = g * math.tan(theta_t)
    shortest = x1 + x3 + x5
    carry = (
        None if distance is None else carry_duration(shortest, 2 * u1 + accel * t3, accel, distance)
    )
    return Member(delta, theta_down, (f1, (M + m) * accel, f5), (t1, t3, t5), carry, shortest)


def carry_duration(shortest: float, slope: float, accel: float, distance: float) -> float | None:
    """Least ``t >= 0`` [s] with ``shortest + slope t + accel t^2 = distance``, or None."""
    gap = distance - shortest
    if abs(gap) <= 1e-15:
        return 0.0
    if abs(accel) < 1e-15:
        t = gap / slope if slope != 0 else -1.0
        return t if t >= 0 else None
    disc = slope**2 + 4.0 * accel * gap
    if disc < 0:
        return None
    root = math.sqrt(disc)
    # the two roots, written without cancellation
    q = -0.5 * (slope + math.copysign(root, slope))
    candidates = [q / accel, -gap / q] if q != 0 else [-slope / (2 * accel)]
    found = sorted(t for t in candidates if t >= 0.0)
    return found[0] if found else None


def least_clearance(
    path: np.ndarray, obstacles: tuple[Obstacle, ...], rod_length: float, needed: float
) -> float:
    """Least signed rod distance [m] to any obstacle along ``path`` (K, 2); inf without any.

    The exact distance is computed only where the rod's horizontal extent comes within
    ``needed`` [m] of an obstacle's; elsewhere the horizontal gap, a lower bound of the
    distance, stands for it (so a value above ``needed`` may be an underestimate).
    """
    reach = rod_length * np.sin(path[:, 1])
    left, right = path[:, 0] + np.minimum(reach, 0.0), path[:, 0] + np.maximum(reach, 0.0)
    least = math.inf
    for obstacle in obstacles:
        low, high = _horizontal_extent(obstacle)
        gap = np.maximum(low - right, left - high)
        near = gap <= needed
        if np.any(near):
            states = np.column_stack([path[near], np.zeros((int(near.sum()), 2))])
            least = min(least, float(np.min(rod_distance(obstacle, rod_length, states))))
        if not np.all(near):
            least = min(least, float(np.min(gap[~near])))
    return least


def _horizontal_extent(obstacle: Obstacle) -> tuple[float, float]:
    """``(x_min, x_max)`` [m] of a box or a circle."""
    if hasattr(obstacle, "radius"):
        return obstacle.center[0] - obstacle.radius, obstacle.center[0] + obstacle.radius
    return obstacle.x
