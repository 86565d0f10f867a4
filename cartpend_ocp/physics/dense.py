"""Dense samples of trajectories for the pictures, computed once and shared.

Every picture draws a trajectory at the times of :func:`dense_times` (its nodes, each node
interval split into equal parts). :func:`tabulated` evaluates a trajectory's interpolant at
such times once and answers later ``state_at`` calls at those times from the table, so the
time series, geometry, phase portrait and animation of a run share one evaluation.

A trajectory read from CSV has lost its interpolant; :func:`with_simulated_sampler` restores
it by integrating the model from each node under the node's force. Its table on the dense
grid comes from one mapped CVODES call with an output grid inside every node interval (one
integration per interval, not one per sample); other times are integrated from their node.
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import lru_cache

import casadi as ca
import numpy as np

from cartpend_ocp.physics.model import CartPendulum
from cartpend_ocp.physics.simulation import cvodes_options, integrate_intervals, unit_time_ode
from cartpend_ocp.physics.trajectory import StateSampler, Trajectory

DENSE_SAMPLES = 2000
"""Least number of times at which a picture samples a trajectory (nodes included)."""


def interval_parts(trajectory: Trajectory, count: int = DENSE_SAMPLES) -> int:
    """Equal parts per node interval that give at least ``count`` times in all."""
    return max(1, math.ceil((count - 1) / (trajectory.t.size - 1)))


def dense_times(trajectory: Trajectory, count: int = DENSE_SAMPLES) -> np.ndarray:
    """At least ``count`` times [s]: the nodes, and each node interval split in equal parts.

    Equally spaced where the nodes are; denser where the nodes crowd (where the motion is
    fast). The same trajectory always gives the same times, bit for bit, so that a table
    made with them (:func:`tabulated`) answers every picture's request.
    """
    t = trajectory.t
    parts = interval_parts(trajectory, count)
    inner = t[:-1, None] + np.diff(t)[:, None] * (np.arange(parts) / parts)[None, :]
    return np.append(inner.ravel(), t[-1])


class TableSampler:
    """States looked up at tabulated times; other times passed on to ``fallback``.

    Parameters
    ----------
    times : (K,) strictly increasing times [s].
    states : (K, 4) the states there.
    fallback : the interpolant asked for every time not in ``times`` (in one call).
    """

    def __init__(self, times: np.ndarray, states: np.ndarray, fallback: StateSampler) -> None:
        self.times = np.asarray(times, dtype=float)
        self.states = np.asarray(states, dtype=float).reshape(self.times.size, 4)
        self.fallback = fallback

    def __call__(self, times: np.ndarray) -> np.ndarray:
        """States (K, 4) at ``times`` (K,) [s]."""
        times = np.atleast_1d(np.asarray(times, dtype=float))
        idx = np.clip(np.searchsorted(self.times, times), 0, self.times.size - 1)
        hit = self.times[idx] == times
        out = np.empty((times.size, 4))
        out[hit] = self.states[idx[hit]]
        if not hit.all():
            out[~hit] = np.asarray(self.fallback(times[~hit]), dtype=float).reshape(-1, 4)
        return out


def tabulated(trajectory: Trajectory, times: np.ndarray) -> Trajectory:
    """The trajectory with its states at ``times`` evaluated once (one ``state_at`` call).

    Later ``state_at`` calls at those times are answered from the table, bit for bit what
    the trajectory's own interpolant gave; other times still go to that interpolant.
    """
    times = np.unique(np.clip(np.asarray(times, dtype=float), trajectory.t[0], trajectory.t[-1]))
    sampler = trajectory.sampler
    if isinstance(sampler, TableSampler):
        times = np.union1d(sampler.times, times)
        states = trajectory.state_at(times)
        return replace(trajectory, sampler=TableSampler(times, states, sampler.fallback))
    fallback = sampler or (lambda ts: trajectory.state_at(ts))
    return replace(trajectory, sampler=TableSampler(times, trajectory.state_at(times), fallback))


def with_simulated_sampler(
    model: CartPendulum, trajectory: Trajectory, count: int = DENSE_SAMPLES
) -> Trajectory:
    """The trajectory sampled between its nodes by integrating the model (CVODES).

    Holding each node's force from the node's state reproduces the motion between the nodes
    (to the solver's defect), rather than splines through the nodes. At the nodes the states
    are the trajectory's own. The :func:`dense_times` for ``count`` are tabulated at once by
    :func:`simulated_states`.
    """
    t, states, force = trajectory.t, trajectory.states, trajectory.force

    def from_node(times: np.ndarray) -> np.ndarray:
        idx = np.clip(np.searchsorted(t, times, side="right") - 1, 0, t.size - 1)
        return integrate_intervals(model, states[idx], force[idx], times - t[idx])

    table = TableSampler(
        dense_times(trajectory, count),
        simulated_states(model, trajectory, interval_parts(trajectory, count)),
        from_node,
    )
    return replace(trajectory, sampler=table)


def simulated_states(model: CartPendulum, trajectory: Trajectory, parts: int) -> np.ndarray:
    """States (K, 4) at ``dense_times`` with ``parts`` per interval, by re-simulation.

    Each interval is integrated once from its node under its force, with outputs at the
    fractions ``1/parts, ..., (parts-1)/parts`` of it; the nodes keep their own states.
    """
    t, nodes = trajectory.t, trajectory.states
    intervals = t.size - 1
    inside = np.empty((intervals, 0, 4))
    if parts > 1:
        params = np.vstack([trajectory.force[:-1], np.diff(t)])
        grid = _grid_integrator(model, parts).map(intervals)
        out = np.asarray(grid(x0=nodes[:-1].T, p=params)["xf"])
        inside = out.reshape(4, intervals, parts - 1).transpose(1, 2, 0)
    table = np.concatenate([nodes[:-1, None, :], inside], axis=1).reshape(-1, 4)
    return np.vstack([table, nodes[-1:]])


@lru_cache(maxsize=32)
def _grid_integrator(model: CartPendulum, parts: int) -> ca.Function:
    """CVODES ``(x0[4], p=[F, h]) -> xf[4 x (parts-1)]`` at ``j/parts`` of an interval."""
    grid = list(np.arange(1, parts) / parts)
    dae = unit_time_ode(model)
    return ca.integrator("dense_interval", "cvodes", dae, 0.0, grid, cvodes_options())
