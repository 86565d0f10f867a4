"""The phase portrait picture.

The flow of the reduced theta-dynamics under a constant force, its equilibria by type, the saddles'
separatrices and trajectories' (theta, dtheta) paths.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, MultipleLocator

from cartpend_ocp.physics.dense import DENSE_SAMPLES, dense_times
from cartpend_ocp.physics.model import CartPendulum
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.seed.portrait import DEFAULT_THETA_RANGE, Equilibrium, equilibria, separatrices

Span = tuple[float, float]
"""A (low, high) range of an axis."""
PATH_SAMPLES = DENSE_SAMPLES
"""Points at which a trajectory's path is drawn (on its interpolant, nodes included)."""
MAX_FORCE_WEIGHTS = 100.0
"""Largest constant force of a portrait, in weights of the cart and bob, ``(M + m) g``: at
100 weights the rest points already lean 89.4 degrees, and the separatrices' speeds make the
integration slow (3.5 s for the AAU rig here; a million newtons did not finish in two minutes)."""


def force_bound(model: CartPendulum) -> float:
    """The largest ``|force|`` [N] :func:`plot_portrait` draws for ``model``."""
    return MAX_FORCE_WEIGHTS * (model.cart_mass + model.pendulum_mass) * model.gravity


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
    edge. Saved when ``path`` is given (its suffix is the format).

    Raises
    ------
    ValueError
        For a ``force`` that is not finite or beyond :func:`force_bound`.
    """
    if not abs(force) <= force_bound(model):
        raise ValueError(
            f"force {force:g} N: must be a finite number of at most {force_bound(model):.4g} N "
            f"in size ({MAX_FORCE_WEIGHTS:g} times the weight (M + m) g)"
        )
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

    At least ``samples`` times, the nodes among them
    (:func:`~cartpend_ocp.physics.dense.dense_times`):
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


def _draw_flow(
    ax: Axes, model: CartPendulum, force: float, theta_range: Span, dtheta_range: Span
) -> None:
    theta = np.linspace(*theta_range, 160)
    dtheta = np.linspace(*dtheta_range, 120)
    th, thd = np.meshgrid(theta, dtheta)
    _, thdd = model.reduced_rhs(th, thd, force)
    ax.streamplot(th, thd, thd, thdd, density=1.0, color="0.65", linewidth=0.7, arrowsize=0.9)


def _draw_equilibria(ax: Axes, rest: Sequence[Equilibrium], theta_range: Span) -> None:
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


def _decorate(ax: Axes, force: float, theta_range: Span, dtheta_range: Span) -> None:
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
