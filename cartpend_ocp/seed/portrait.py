"""Phase portraits of the reduced theta-dynamics (seed Figs. 1.8, 2.3, 2.4).

Under a constant force ``F`` and without friction the pendulum angle obeys
``alpha(th) thdd + beta(th) thd^2 + gamma(th) = 0`` (``CONTRACT.md`` §1). Its equilibria are the
roots of ``gamma``: ``F cos(th) / (M+m) = g sin(th)``, i.e. ``tan(th) = F / ((M+m) g)``, one
centre and one saddle per turn. A constant force shifts the whole portrait along ``theta``.

Under ``F`` the cart accelerates at ``F / (M+m)`` at rest in theta, and the centre is the angle
where the rod lies along the effective gravity ``(-F/(M+m), -g)`` (the bob below the rail), the
saddle the opposite one. So the analytic carry (``F2 = (M+m) g tan(theta_t)``) holds the
pendulum at a *centre* when ``theta_t`` keeps the bob below the rail and at a saddle only when
the rod is raised beyond horizontal (the seed's Fig. 2.4 has the latter case).

Figures are built on :class:`matplotlib.figure.Figure` directly: no pyplot, no global backend.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import casadi as ca
import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, MultipleLocator

from cartpend_ocp.physics.dense import DENSE_SAMPLES, dense_times
from cartpend_ocp.physics.model import CartPendulum
from cartpend_ocp.physics.simulate import cvodes_options
from cartpend_ocp.physics.trajectory import Trajectory

DEFAULT_THETA_RANGE = (-0.25 * math.pi, 2.25 * math.pi)
"""Angle window [rad] of a portrait: one turn about the hanging position, and a margin."""
SEPARATRIX_SAMPLES = 1500
"""Output points of one separatrix branch."""
PATH_SAMPLES = DENSE_SAMPLES
"""Points at which a trajectory's path is drawn (on its interpolant, nodes included)."""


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


# --- the picture ----------------------------------------------------------------------------
_KIND_STYLE = {
    "centre": {"marker": "o", "color": "white", "label": "centre"},
    "saddle": {"marker": "X", "color": "tab:red", "label": "saddle"},
    "degenerate": {"marker": "s", "color": "0.45", "label": "degenerate"},
}


def plot_portrait(
    model: CartPendulum,
    force: float = 0.0,
    *,
    trajectories: Sequence[Trajectory] = (),
    theta_range: tuple[float, float] = DEFAULT_THETA_RANGE,
    dtheta_range: tuple[float, float] | None = None,
    path: str | Path | None = None,
) -> Figure:
    """Phase portrait ``(theta, thd)`` of the reduced dynamics under a constant ``force`` [N].

    Draws the flow (streamlines), the equilibria marked by type, the saddles' separatrices and
    the ``(theta, dtheta)`` paths of ``trajectories`` (by their labels, sampled densely by
    :func:`phase_path`). ``dtheta_range`` [rad/s] defaults to 1.4 times the separatrices'
    reach, widened to 1.15 times the trajectories' reach where they come within 5 % of its
    edge. Saved as PNG when ``path`` is given.
    """
    rest = equilibria(model, force, (theta_range[0] - 1.0, theta_range[1] + 1.0))
    curves = [
        branch
        for point in rest
        if point.kind == "saddle"
        for branch in separatrices(model, force, point, theta_range=theta_range)
    ]
    paths = [phase_path(trajectory) for trajectory in trajectories]
    if dtheta_range is None:
        dtheta_range = _default_dtheta_range(curves, paths)
    fig = Figure(figsize=(9.0, 5.5), layout="constrained")
    ax = fig.add_subplot()
    _draw_flow(ax, model, force, theta_range, dtheta_range)
    for k, curve in enumerate(curves):
        ax.plot(
            curve[:, 0],
            curve[:, 1],
            color="tab:green",
            lw=1.6,
            label="separatrix" if k == 0 else None,
        )
    for trajectory, drawn in zip(trajectories, paths, strict=True):
        ax.plot(*drawn.T, lw=2.2, label=trajectory.label or "trajectory")
    _draw_equilibria(ax, rest, theta_range)
    _decorate(ax, force, theta_range, dtheta_range)
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig


def phase_path(trajectory: Trajectory, samples: int = PATH_SAMPLES) -> np.ndarray:
    """``(theta, dtheta)`` (K, 2) of a trajectory sampled densely with ``state_at``.

    At least ``samples`` times, the nodes among them (:func:`~cartpend_ocp.physics.dense.dense_times`):
    between the nodes the path follows the trajectory's own interpolant (collocation
    polynomial, exact re-simulation or spline), not straight segments.
    """
    return trajectory.state_at(dense_times(trajectory, samples))[:, [1, 3]]


def _default_dtheta_range(
    curves: Sequence[np.ndarray], paths: Sequence[np.ndarray]
) -> tuple[float, float]:
    """1.4 times the separatrices' angular-speed reach, or 1.15 times the paths' beyond it."""
    reach = max((float(np.max(np.abs(c[:, 1]))) for c in curves), default=10.0)
    top = max((float(np.max(np.abs(p[:, 1]))) for p in paths), default=0.0)
    half = 1.15 * top if top > 0.95 * 1.4 * reach else 1.4 * reach
    return -half, half


def _draw_flow(ax, model: CartPendulum, force: float, theta_range, dtheta_range) -> None:
    theta = np.linspace(*theta_range, 160)
    dtheta = np.linspace(*dtheta_range, 120)
    th, thd = np.meshgrid(theta, dtheta)
    _, thdd = model.reduced_rhs(th, thd, force)
    ax.streamplot(th, thd, thd, thdd, density=1.0, color="0.65", linewidth=0.7, arrowsize=0.9)


def _draw_equilibria(ax, rest: Sequence[Equilibrium], theta_range) -> None:
    shown = set()
    for point in rest:
        if not theta_range[0] <= point.theta <= theta_range[1]:
            continue
        style = dict(_KIND_STYLE[point.kind])
        if point.kind in shown:
            style.pop("label")
        shown.add(point.kind)
        ax.plot(
            point.theta,
            0.0,
            linestyle="none",
            markersize=10,
            markeredgecolor="k",
            zorder=5,
            **style,
        )


def _decorate(ax, force: float, theta_range, dtheta_range) -> None:
    ax.set_xlim(*theta_range)
    ax.set_ylim(*dtheta_range)
    ax.xaxis.set_major_locator(MultipleLocator(math.pi / 2))
    ax.xaxis.set_major_formatter(FuncFormatter(_pi_label))
    ax.set_xlabel("pendulum angle θ [rad] (θ = π hangs down)")
    ax.set_ylabel("angular velocity θ̇ [rad/s]")
    ax.set_title(f"Reduced θ-dynamics under a constant force F = {force:.4g} N (no friction)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", framealpha=0.9)


def _pi_label(value: float, _position: int) -> str:
    halves = round(value / (math.pi / 2))
    if abs(value - halves * math.pi / 2) > 1e-9:
        return f"{value:.2f}"
    names = {0: "0", 1: "π/2", -1: "-π/2", 2: "π", -2: "-π"}
    if halves in names:
        return names[halves]
    return f"{halves // 2}π" if halves % 2 == 0 else f"{halves}π/2"
