"""Phase portraits of the reduced theta-dynamics (seed Figs. 1.8, 2.3, 2.4).

Under a constant force ``F`` and without friction the pendulum angle obeys
``alpha(th) thdd + beta(th) thd^2 + gamma(th) = 0`` (``docs/model.md``). Its equilibria are the
roots of ``gamma``: ``F cos(th) / (M+m) = g sin(th)``, i.e. ``tan(th) = F / ((M+m) g)``, one
centre and one saddle per turn. A constant force shifts the whole portrait along ``theta``.

Under ``F`` the cart accelerates at ``F / (M+m)`` at rest in theta, and the centre is the angle
where the rod lies along the effective gravity ``(-F/(M+m), -g)`` (the bob below the rail), the
saddle the opposite one. So the analytic carry (``F2 = (M+m) g tan(theta_t)``) holds the
pendulum at a *centre* when ``theta_t`` keeps the bob below the rail and at a saddle only when
the rod is raised beyond horizontal (the seed's Fig. 2.4 has the latter case).

The picture of a portrait is :func:`cartpend_ocp.viz.portrait.plot_portrait`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from cartpend_ocp.physics.model import CartPendulum
from cartpend_ocp.physics.simulation import cvodes_options

DEFAULT_THETA_RANGE = (-0.25 * math.pi, 2.25 * math.pi)
"""Angle window [rad] of a portrait: one turn about the hanging position, and a margin."""
SEPARATRIX_SAMPLES = 1500
"""Output points of one separatrix branch."""


@dataclass(frozen=True)
class Equilibrium:
    """A rest point ``(theta, 0)`` of the reduced dynamics.

    Attributes
    ----------
    theta : angle [rad].
    kind : ``"centre"`` (imaginary eigenvalues), ``"saddle"`` (real, opposite signs) or
        ``"degenerate"`` (a double zero eigenvalue).
    eigenvalues : (2,) of the Jacobian of ``(thd, thdd)`` w.r.t. ``(theta, thd)`` [1/s].
    eigenvectors : (2, 2), columns matching ``eigenvalues``.
    """

    theta: float
    kind: str
    eigenvalues: np.ndarray
    eigenvectors: np.ndarray


@lru_cache(maxsize=32)
def _reduced_functions(model: CartPendulum) -> tuple[ca.Function, ca.Function]:
    """``rhs(z[2], F) -> dz[2]`` and its Jacobian ``(z, F) -> (2, 2)``."""
    z, force = ca.SX.sym("z", 2), ca.SX.sym("F")
    dz = ca.vertcat(*model.reduced_rhs(z[0], z[1], force))
    rhs = ca.Function("reduced_rhs", [z, force], [dz])
    return rhs, ca.Function("reduced_jac", [z, force], [ca.jacobian(dz, z)])


@lru_cache(maxsize=32)
def _branch_integrator(model: CartPendulum, samples: int) -> ca.Function:
    """CVODES for the reduced system on ``samples`` equal steps over ``p = [F, duration]``."""
    z, p = ca.SX.sym("z", 2), ca.SX.sym("p", 2)
    ode = p[1] * ca.vertcat(*model.reduced_rhs(z[0], z[1], p[0]))
    grid = list(np.linspace(0.0, 1.0, samples + 1)[1:])
    dae = {"x": z, "p": p, "ode": ode}
    return ca.integrator("branch", "cvodes", dae, 0.0, grid, cvodes_options())


def reduced_jacobian(model: CartPendulum, force: float, theta: float) -> np.ndarray:
    """Jacobian (2, 2) of the reduced right-hand side at ``(theta, 0)`` [1/s, 1/s^2]."""
    return np.asarray(_reduced_functions(model)[1]([theta, 0.0], force))


def equilibria(
    model: CartPendulum, force: float, theta_range: tuple[float, float] = DEFAULT_THETA_RANGE
) -> tuple[Equilibrium, ...]:
    """Rest points of the reduced dynamics under ``force`` [N] in ``theta_range`` [rad].

    Found numerically: sign changes of ``gamma`` on a fine grid, refined by Newton's method,
    then classified by the eigenvalues of the Jacobian (see :class:`Equilibrium`).
    """
    lo, hi = theta_range
    grid = np.linspace(lo, hi, max(64, int(64 * (hi - lo))) + 1)
    values = model.reduced(grid, force)[2]
    brackets = np.flatnonzero(np.sign(values[:-1]) != np.sign(values[1:]))
    roots = sorted(_refine_root(model, force, grid[k], grid[k + 1]) for k in brackets)
    distinct = [r for i, r in enumerate(roots) if i == 0 or r - roots[i - 1] > 1e-9]
    return tuple(_classify(model, force, root) for root in distinct if lo <= root <= hi)


def _refine_root(model: CartPendulum, force: float, a: float, b: float) -> float:
    """Newton on ``gamma`` from the bracket's midpoint, kept inside ``[a, b]``."""
    M, m, l, g = model.cart_mass, model.pendulum_mass, model.rod_length, model.gravity
    theta = 0.5 * (a + b)
    for _ in range(50):
        gamma = model.reduced(theta, force)[2]
        slope = -force * m * l * math.sin(theta) / (M + m) - m * g * l * math.cos(theta)
        step = gamma / slope
        theta = min(max(theta - step, a), b)
        if abs(step) < 1e-15:
            break
    return theta


def _classify(model: CartPendulum, force: float, theta: float) -> Equilibrium:
    values, vectors = np.linalg.eig(reduced_jacobian(model, force, theta))
    scale = float(np.max(np.abs(values))) or 1.0
    if np.all(np.abs(values.real) < 1e-9 * scale) and scale > 1e-12:
        kind = "centre"
    elif values.real.min() < 0 < values.real.max():
        kind = "saddle"
    else:
        kind = "degenerate"
    return Equilibrium(theta=float(theta), kind=kind, eigenvalues=values, eigenvectors=vectors)


def separatrices(
    model: CartPendulum,
    force: float,
    saddle: Equilibrium,
    *,
    duration: float = 6.0,
    offset: float = 1e-7,
    theta_range: tuple[float, float] | None = None,
) -> tuple[np.ndarray, ...]:
    """The four branches of a saddle's stable and unstable manifolds.

    Each branch starts ``offset`` (in ``(theta [rad], thd [rad/s])``) from the saddle along an
    eigenvector and is integrated for up to ``duration`` [s]: forwards along the unstable
    direction, backwards along the stable one. A branch ends when it leaves ``theta_range``
    (with a margin of 0.5 rad) or comes back near a saddle.

    Returns
    -------
    tuple of (K, 2) arrays ``(theta, thd)``: unstable +, unstable -, stable +, stable -.
    """
    order = np.argsort(saddle.eigenvalues.real)[::-1]  # unstable first
    span = None if theta_range is None else (theta_range[0] - 0.5, theta_range[1] + 0.5)
    saddles = [saddle.theta + 2 * math.pi * k for k in (-1, 0, 1)]
    branches = []
    for index, sign_of_time in zip(order, (1.0, -1.0), strict=True):
        vector = np.real(saddle.eigenvectors[:, index])
        for side in (1.0, -1.0):
            start = np.array([saddle.theta, 0.0]) + side * offset * vector / np.linalg.norm(vector)
            path = _integrate_branch(model, force, start, sign_of_time * duration)
            branches.append(_truncate(path, saddles, span))
    return tuple(branches)


def _integrate_branch(
    model: CartPendulum, force: float, start: np.ndarray, duration: float
) -> np.ndarray:
    integrator = _branch_integrator(model, SEPARATRIX_SAMPLES)
    path = np.asarray(integrator(x0=start, p=[force, duration])["xf"]).T
    return np.vstack([start, path])


def _truncate(
    path: np.ndarray, saddles: Sequence[float], span: tuple[float, float] | None
) -> np.ndarray:
    """Cut a branch where it leaves ``span`` or, once clear of its start, nears a saddle."""
    end = path.shape[0]
    if span is not None:
        outside = np.flatnonzero((path[:, 0] < span[0]) | (path[:, 0] > span[1]))
        end = int(outside[0]) + 1 if outside.size else end
    near = np.min([np.hypot(path[:, 0] - s, path[:, 1]) for s in saddles], axis=0)
    away = np.flatnonzero(near > 0.2)
    if away.size:
        back = np.flatnonzero(near[away[0] :] < 1e-2)
        end = min(end, away[0] + int(back[0]) + 1) if back.size else end
    return path[:end]
