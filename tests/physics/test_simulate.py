"""CVODES simulation: conservation, dissipation, event location, force signals."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from cartpend_ocp.physics import simulation as simulate_module
from cartpend_ocp.physics.model import CartPendulum
from cartpend_ocp.physics.simulation import (
    Event,
    integrate_grid,
    integrate_interval,
    integrate_intervals,
    simulate,
    state_event,
)
from cartpend_ocp.physics.trajectory import Trajectory

SWINGING = np.array([0.1, np.pi - 1.2, 0.4, 3.0])


def test_energy_is_conserved_without_force_or_friction(model: CartPendulum) -> None:
    run = simulate(model, SWINGING, 0.0, 10.0, dt_out=0.01).trajectory
    energy = model.energy(run.states)
    assert run.t[-1] == pytest.approx(10.0)
    assert np.max(np.abs(energy / energy[0] - 1.0)) < 1e-8


def test_friction_never_adds_energy(friction_model: CartPendulum) -> None:
    run = simulate(friction_model, SWINGING, 0.0, 6.0, dt_out=0.005).trajectory
    energy = friction_model.energy(run.states)
    assert np.max(np.diff(energy)) <= 1e-10 * abs(energy[0])
    assert energy[-1] < energy[0] - 0.1  # and it does dissipate


def test_momentum_grows_by_the_impulse(model: CartPendulum) -> None:
    """d/dt [(M+m) dx + m l cos(theta) dtheta] = F without friction."""
    run = simulate(model, SWINGING, 2.5, 1.3).trajectory
    M, m, l = model.cart_mass, model.pendulum_mass, model.rod_length
    x, th, dx, dth = run.states.T
    momentum = (M + m) * dx + m * l * np.cos(th) * dth
    assert momentum - momentum[0] == pytest.approx(2.5 * (run.t - run.t[0]), abs=1e-9)


def test_interval_round_trip_and_batch(model: CartPendulum) -> None:
    ahead = integrate_interval(model, SWINGING, 4.0, 0.37)
    back = integrate_interval(model, ahead, 4.0, -0.37)
    assert back == pytest.approx(SWINGING, abs=1e-9)
    starts = np.array([SWINGING, ahead, [0.0, np.pi, 0.0, 0.0]])
    batch = integrate_intervals(
        model, starts, np.array([4.0, -2.0, 1.0]), np.array([0.37, 0.1, 0.0])
    )
    assert batch[0] == pytest.approx(ahead, abs=1e-12)
    assert batch[1] == pytest.approx(integrate_interval(model, ahead, -2.0, 0.1), abs=1e-12)
    assert batch[2] == pytest.approx(starts[2], abs=0)


def test_turning_point_located_precisely(model: CartPendulum) -> None:
    """From rest at pi + 0.5 (F = 0) the swing turns at exactly pi - 0.5 (energy, symmetry)."""
    start = np.array([0.0, np.pi + 0.5, 0.0, 0.0])
    times = []
    for dt_out in (0.01, 0.037):
        run = simulate(
            model, start, 0.0, 2.0, dt_out=dt_out, events=[state_event("dtheta", direction=1)]
        )
        hit = run.terminated
        assert hit is not None and abs(hit.state[3]) < 1e-10
        assert hit.state[1] == pytest.approx(np.pi - 0.5, abs=1e-9)
        assert run.trajectory.t[-1] == hit.t and run.trajectory.final == pytest.approx(hit.state)
        times.append(hit.t)
    assert times[0] == pytest.approx(times[1], abs=1e-11)


def test_non_terminal_events_are_recorded(model: CartPendulum) -> None:
    start = np.array([0.0, np.pi + 0.5, 0.0, 0.0])
    crossing = Event("down", lambda t, s: s[1] - np.pi, terminal=False)
    run = simulate(model, start, 0.0, 1.0, events=[crossing])
    assert run.terminated is None and run.trajectory.t[-1] == pytest.approx(1.0)
    assert len(run.events) >= 2
    for hit in run.events:
        assert hit.state[1] == pytest.approx(np.pi, abs=1e-10)
    falls = [hit for hit in run.events if hit.state[3] < 0]
    assert len(falls) == len(run.events) - len([h for h in run.events if h.state[3] > 0])


def test_piecewise_force_switches_exactly_at_its_knots(model: CartPendulum) -> None:
    knots = np.array([0.0, 0.0137, 0.05, 0.2113, 0.3])
    levels = np.array([3.0, -5.0, 1.0, 7.0, 7.0])
    signal = Trajectory(knots, np.zeros((5, 4)), levels)
    run = simulate(model, SWINGING, signal, 0.3, dt_out=0.02).trajectory
    state = SWINGING
    for k in range(4):
        state = integrate_interval(model, state, levels[k], knots[k + 1] - knots[k])
    assert set(knots) <= set(run.t)
    assert run.final == pytest.approx(state, rel=1e-10, abs=1e-10)


def test_force_laws_symbolic_and_numpy_agree(model: CartPendulum) -> None:
    def symbolic(t, s):
        return 2.0 * ca.sin(3.0 * t) - 4.0 * s[1]

    def numpy_only(t, s):
        value = 2.0 * np.sin(3.0 * t) - 4.0 * s[1]
        return float(value) if value == value else 0.0  # Python control flow: no tracing

    a = simulate(model, SWINGING, symbolic, 0.6, dt_out=0.05).trajectory
    b = simulate(model, SWINGING, numpy_only, 0.6, dt_out=0.05).trajectory
    assert a.states == pytest.approx(b.states, abs=1e-8)
    assert a.force[3] == pytest.approx(2.0 * np.sin(3.0 * a.t[3]) - 4.0 * a.states[3, 1])
    const = simulate(model, SWINGING, 1.5, 0.6, dt_out=0.05).trajectory
    law = simulate(model, SWINGING, lambda t, s: 1.5, 0.6, dt_out=0.05).trajectory
    assert law.states == pytest.approx(const.states, abs=1e-12)


def test_chained_steps_are_the_step_by_step_ones_bit_for_bit(model: CartPendulum) -> None:
    """simulate chains its steps in one CasADi call; each still restarts at its node."""
    run = simulate(model, SWINGING, 2.5, 1.3, dt_out=0.01).trajectory
    assert run.t.size == 131  # three runs of RUN_STEPS steps and a short one
    state = SWINGING
    for k in range(run.t.size - 1):
        state = integrate_interval(model, state, 2.5, run.t[k + 1] - run.t[k])
        assert np.array_equal(run.states[k + 1], state)


def test_a_failing_chain_is_stepped_one_by_one(
    model: CartPendulum, monkeypatch: pytest.MonkeyPatch
) -> None:
    chained = simulate(model, SWINGING, 2.5, 0.5, dt_out=0.01)

    def gives_up(**inputs):
        raise RuntimeError("CVODES gave up")

    monkeypatch.setattr(simulate_module, "_chained", lambda model, steps: gives_up)
    stepped = simulate(model, SWINGING, 2.5, 0.5, dt_out=0.01)
    assert np.array_equal(stepped.trajectory.states, chained.trajectory.states)


def test_remembered_intervals_are_what_a_new_integration_gives(model: CartPendulum) -> None:
    run = simulate(model, SWINGING, -1.5, 0.7, dt_out=0.01).trajectory
    s0, force, h = run.states[:-1], run.force[:-1], np.diff(run.t)
    remembered = integrate_intervals(model, s0, force, h)
    assert np.array_equal(remembered, run.states[1:])  # each end is the next node
    simulate_module.forget()
    assert np.array_equal(integrate_intervals(model, s0, force, h), remembered)
    moved = s0.copy()
    moved[3, 0] += 1e-3  # another start: integrated, not remembered
    again = integrate_intervals(model, moved, force, h)
    assert not np.array_equal(again[3], remembered[3])
    assert again[3] == pytest.approx(integrate_interval(model, moved[3], force[3], h[3]), abs=0)


def test_grid_agrees_with_integration_interval_by_interval(model: CartPendulum) -> None:
    times = np.concatenate([[0.2], 0.2 + np.sort(np.random.default_rng(3).uniform(0, 0.9, 40))])
    grid = integrate_grid(model, SWINGING, 3.0, times)
    one_by_one = integrate_intervals(
        model, np.repeat(SWINGING[None, :], 40, axis=0), 3.0, times[1:] - times[0]
    )
    assert grid.shape == (40, 4)
    assert np.max(np.abs(grid - one_by_one)) < 1e-10
