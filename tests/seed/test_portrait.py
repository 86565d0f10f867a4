"""Phase portraits of the reduced dynamics: equilibria, their types, separatrices, the picture."""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib.figure import Figure

from cartpend_ocp.physics.model import CartPendulum
from cartpend_ocp.physics.simulation import simulate, state_event
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.seed.portrait import equilibria, separatrices
from cartpend_ocp.viz.portrait import PATH_SAMPLES, plot_portrait


def potential(model: CartPendulum, theta: np.ndarray, force: float) -> np.ndarray:
    """``int gamma dtheta`` [J]: with it ``alpha thd^2 / 2 + potential`` is conserved."""
    M, m, l, g = model.cart_mass, model.pendulum_mass, model.rod_length, model.gravity
    return force * m * l / (M + m) * np.sin(theta) + m * g * l * np.cos(theta)


def test_unforced_centre_hangs_and_saddles_stand(model: CartPendulum) -> None:
    found = equilibria(model, 0.0, (-1.0, 2 * math.pi + 1.0))
    assert [e.kind for e in found] == ["saddle", "centre", "saddle"]
    assert [e.theta for e in found] == pytest.approx([0.0, math.pi, 2 * math.pi], abs=1e-14)
    M, m, l, g = model.cart_mass, model.pendulum_mass, model.rod_length, model.gravity
    omega = math.sqrt(g * (M + m) / (l * M))
    assert np.sort(found[0].eigenvalues.real) == pytest.approx([-omega, omega], rel=1e-12)
    assert np.sort(found[1].eigenvalues.imag) == pytest.approx([-omega, omega], rel=1e-12)


@pytest.mark.parametrize("force", [-20.0, -3.0, 5.0, 43.0])
def test_forced_equilibria_where_tan_theta_is_force_over_weight(
    model: CartPendulum, force: float
) -> None:
    """gamma = 0  <=>  F cos(th) / (M+m) = g sin(th)  <=>  tan(th) = F / ((M+m) g)."""
    weight = (model.cart_mass + model.pendulum_mass) * model.gravity
    shift = math.atan(force / weight)
    found = equilibria(model, force, (-1.6, 2 * math.pi + 1.6))
    candidates = shift + math.pi * np.arange(-1, 4)
    expected = candidates[(candidates >= -1.6) & (candidates <= 2 * math.pi + 1.6)]
    assert np.array([e.theta for e in found]) == pytest.approx(expected, abs=1e-12)
    for point in found:
        hanging_side = math.cos(point.theta) < 0  # bob below the rail
        assert point.kind == ("centre" if hanging_side else "saddle")


def test_separatrix_branches_stay_on_the_saddle_level(model: CartPendulum) -> None:
    force = 8.0
    saddle = next(e for e in equilibria(model, force) if e.kind == "saddle")
    level = potential(model, saddle.theta, force)
    branches = separatrices(model, force, saddle, theta_range=(-1.0, 7.0))
    assert len(branches) == 4
    for branch in branches:
        alpha = model.reduced(branch[:, 0], force)[0]
        energy = 0.5 * alpha * branch[:, 1] ** 2 + potential(model, branch[:, 0], force)
        assert np.max(np.abs(energy - level)) < 1e-9
        assert np.ptp(branch[:, 0]) > 1.0  # it really went somewhere


def test_separatrix_bounds_the_swing_amplitude(model: CartPendulum) -> None:
    """A swing started just inside the F = 0 separatrix turns back, just outside it rotates."""
    saddle = equilibria(model, 0.0)[0]
    top = max(np.max(b[:, 1]) for b in separatrices(model, 0.0, saddle))
    turn = state_event("dtheta", direction=-1)
    inside = simulate(model, [0, math.pi, 0, 0.995 * top], 0.0, 2.0, events=[turn])
    outside = simulate(model, [0, math.pi, 0, 1.005 * top], 0.0, 2.0, events=[turn])
    assert inside.terminated is not None
    assert outside.terminated is None and outside.trajectory.final[1] > 2 * math.pi


def test_plot_portrait_draws_and_saves(model: CartPendulum, tmp_path) -> None:
    turn = state_event("dtheta", direction=-1)
    swing = simulate(model, [0, math.pi, 0, 0], 6.0, 2.0, events=[turn]).trajectory
    swing = swing.with_label("raise under 6 N")
    path = tmp_path / "portrait.png"
    fig = plot_portrait(model, 6.0, trajectories=[swing], path=path)
    assert isinstance(fig, Figure)
    assert path.stat().st_size > 20_000 and path.read_bytes()[:4] == b"\x89PNG"
    ax = fig.axes[0]
    labels = {text.get_text() for text in ax.get_legend().get_texts()}
    assert {"centre", "saddle", "separatrix", "raise under 6 N"} <= labels
    assert "F = 6 N" in ax.get_title()
    assert "[rad]" in ax.get_xlabel() and "[rad/s]" in ax.get_ylabel()


def test_trajectories_drawn_on_their_interpolant_not_through_the_nodes(model) -> None:
    """Five nodes of a circle in (theta, dtheta): the line follows the circle between them."""
    omega, amplitude = 2 * math.pi, 0.5

    def circle(t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        zero = np.zeros_like(t)
        theta = math.pi + amplitude * np.cos(omega * t)
        return np.column_stack([zero, theta, zero, -amplitude * omega * np.sin(omega * t)])

    t = np.linspace(0.0, 1.0, 5)
    loop = Trajectory(t, circle(t), np.zeros(5), label="loop", sampler=circle)
    fig = plot_portrait(model, 0.0, trajectories=[loop])
    line = next(ln for ln in fig.axes[0].get_lines() if ln.get_label() == "loop")
    drawn = line.get_xydata()
    assert len(drawn) >= PATH_SAMPLES
    # every drawn point lies on the circle (a chord between the nodes would cut inside it)
    radius = np.hypot((drawn[:, 0] - math.pi) / amplitude, drawn[:, 1] / (amplitude * omega))
    assert np.max(np.abs(radius - 1.0)) < 1e-12
    assert all(np.any(np.all(np.isclose(drawn, node), axis=1)) for node in circle(t)[:, [1, 3]])
