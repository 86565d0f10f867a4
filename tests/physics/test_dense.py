"""Dense samples shared by the pictures: the right times, the right states, computed once."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pictures_support import synthetic_run

from cartpend_ocp.physics import dense
from cartpend_ocp.physics.model import CartPendulum
from cartpend_ocp.physics.simulation import integrate_interval, simulate
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.runs import record
from cartpend_ocp.viz import animation
from cartpend_ocp.viz.portrait import plot_portrait

TOLERANCE = 1e-9
"""Largest state difference [m, rad, m/s, rad/s] allowed between two exact re-simulations
(both run CVODES at rtol 1e-13; a wrong output order or time would be off by 1e-3 or more)."""


@pytest.fixture(scope="module")
def swing(model: CartPendulum) -> Trajectory:
    """Nodes every 50 ms of a real motion under a piecewise-constant force (one second)."""
    t = np.linspace(0.0, 1.0, 21)
    force = 8.0 * np.sin(7.0 * t) + 3.0 * np.sign(np.cos(11.0 * t))
    signal = Trajectory(t, np.zeros((t.size, 4)), force)
    return simulate(model, [0.0, math.pi, 0.0, 0.0], signal, 1.0, dt_out=0.05).trajectory


def test_dense_times_hold_the_nodes_and_split_each_interval_evenly(swing):
    times = dense.dense_times(swing, 400)
    assert times.size >= 400 and np.all(np.diff(times) > 0)
    assert np.isin(swing.t, times).all()
    parts = dense.interval_parts(swing, 400)
    steps = np.diff(times).reshape(-1, parts)
    assert np.allclose(steps, np.diff(swing.t)[:, None] / parts, rtol=1e-9, atol=0)


def test_simulated_table_agrees_with_an_independent_simulation(model, swing):
    """The mapped grid integration against simulate() on a fine grid (its own stepper)."""
    shared = dense.with_simulated_sampler(model, swing, count=400)
    table = shared.sampler
    assert isinstance(table, dense.TableSampler)
    fine = simulate(model, swing.initial, swing, 1.0, dt_out=1.0 / 400).trajectory
    assert fine.t.size == table.times.size
    assert np.max(np.abs(fine.t - table.times)) < 1e-12
    assert np.max(np.abs(table.states - fine.states)) < TOLERANCE
    assert np.array_equal(shared.state_at(swing.t), swing.states)  # nodes keep their states


def test_off_table_times_are_integrated_from_their_node(model, swing):
    shared = dense.with_simulated_sampler(model, swing, count=400)
    times = np.array([0.0123, 0.5, 0.777, 0.999])
    for time, state in zip(times, shared.state_at(times), strict=True):
        k = int(np.searchsorted(swing.t, time, side="right") - 1)
        expected = integrate_interval(model, swing.states[k], swing.force[k], time - swing.t[k])
        assert np.max(np.abs(state - expected)) < TOLERANCE


def test_tabulated_asks_the_interpolant_once_and_answers_bit_for_bit(swing):
    calls = []

    def circle(times):
        calls.append(np.size(times))
        times = np.atleast_1d(times)
        return np.column_stack([np.cos(times), np.sin(times), -np.sin(times), np.cos(times)])

    own = Trajectory(swing.t, circle(swing.t), swing.force, sampler=circle)
    calls.clear()
    times = dense.dense_times(own)
    shared = dense.tabulated(own, times)
    assert calls == [times.size]
    for _ in range(3):
        assert np.array_equal(shared.state_at(times), circle(times))
    assert calls == [times.size, times.size, times.size, times.size]  # the direct calls only
    calls.clear()
    shared.state_at(np.array([0.3, times[5]]))
    assert calls == [1]  # only the time not in the table


def test_plot_run_and_animate_run_integrate_few_points_one_by_one(tmp_path, monkeypatch):
    """The pictures of a run share one dense table per trajectory; only the rod snapshots,
    the refined closest approach and the animation frames are integrated from the nodes."""
    integrated = []
    grid_calls = []
    per_point = dense.integrate_intervals
    by_grid = dense.simulated_states

    def counting(model, s0, force, h):
        integrated.append(np.size(h))
        return per_point(model, s0, force, h)

    def counting_grid(model, trajectory, parts):
        grid_calls.append(trajectory.t.size)
        return by_grid(model, trajectory, parts)

    monkeypatch.setattr(dense, "integrate_intervals", counting)
    monkeypatch.setattr(dense, "simulated_states", counting_grid)
    run_dir = synthetic_run(tmp_path / "run")
    record.plot_run(run_dir)
    assert len(grid_calls) == 2  # optimal and analytic, once each
    snapshots, refined = 13, 42
    assert sum(integrated) <= 2 * (snapshots + 2 * refined)
    integrated.clear()
    record.animate_run(run_dir, fps=10)
    frames = animation.frame_count(record.load_run(run_dir).optimal.duration, 1.0, 10)
    assert sum(integrated) <= frames and len(integrated) == 1


def test_portrait_window_holds_a_trajectory_faster_than_the_separatrices(model):
    t = np.linspace(0.0, 1.0, 50)
    theta = math.pi + 2 * math.pi * t  # a full turn at 2 pi rad/s ... and a fast kick
    dtheta = np.full_like(t, 2 * math.pi) + 40.0 * np.exp(-(((t - 0.5) / 0.05) ** 2))
    fast = Trajectory(t, np.column_stack([0 * t, theta, 0 * t, dtheta]), 0 * t, label="fast")
    fig = plot_portrait(model, 0.0, trajectories=[fast])
    low, high = fig.axes[0].get_ylim()
    assert high >= 1.1 * dtheta.max() and low <= -1.1 * dtheta.max()
