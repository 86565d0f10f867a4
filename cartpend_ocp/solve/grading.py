"""Meshes graded towards the velocity reversals: fine where friction flips, coarse elsewhere.

A mesh is described by a *width function* ``w(t)`` [s], the interval length wanted at time
``t``, and built by equidistribution: between fixed anchors (the start, the goal, the pinned
reversals) the nodes split the integral of ``1 / w`` into equal whole parts, so no interval
is longer than ``w`` wants (up to the slope of ``w`` across it). The width function is the
least of the base mesh's width (``T / N``, or finer where an earlier round halved failing
intervals) and, per graded side of a reversal, a staircase of widths ``w0``, ``growth w0``,
``growth^2 w0``... away from it (:func:`staircase`).

Widths at a reversal (:func:`side_widths`), ``budget = safety * tolerance``:

* at a node where a joint's velocity is 0 (a pinned reversal, a start or goal at rest), the
  two sides differ. The interval *after* the node starts there (``tau = 0`` is no
  collocation point); if it is much longer than the layer ``eps / |dv/dt|`` its polynomial
  misses ``flip layer ln 2`` of velocity
  (:attr:`~cartpend_ocp.check.reversals.Reversal.unresolved_error`), so it is graded to
  ``layers`` layers only when that exceeds the budget (rarely for the pendulum's small
  Coulomb torque). The interval *before* the node ends there, and Radau's last collocation
  point is the node, where ``tanh(0) = 0``: the quadrature then weighs a friction that is off
  by ``b_c`` with the last weight ``B_d`` (1/9 at degree 3, 1/16 at 4), a velocity error
  ``B_d h flip``. So its width is at most ``budget / (B_d flip)``, or ``layers`` layers
  (which resolve the flip), whichever is larger.
* inside an interval (a reversal not cut): the defect is about ``flip h / 2``, so
  ``w0 = max(layer, 2 budget / flip)`` on both sides.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from cartpend_ocp.check.reversals import Reversal

GROWTH = 3.0
"""Ratio of neighbouring interval lengths away from a reversal."""
SAFETY = 0.3
"""Share of the defect tolerance the grading aims at."""
PINNED_LAYERS = 1.5
"""Centre width of a graded reversal at a node, in layers ``eps / |dv/dt|``."""
GRID = 20_000
"""Points of the uniform part of the grid on which the width function is integrated."""


Side = tuple[float, float | None, float | None]
"""A graded reversal: ``(time [s], width before [s] or None, width after [s] or None)``."""


def side_widths(
    reversal: Reversal,
    tolerance: float,
    at_node: bool,
    end_weight: float,
    safety: float = SAFETY,
    layers: float = PINNED_LAYERS,
) -> Side:
    """The interval lengths wanted just before and after ``reversal`` (module docstring).

    ``end_weight`` is the collocation's quadrature weight at ``tau = 1`` (0 for Legendre,
    whose points are all inside the interval). None: that side is not graded.
    """
    budget = safety * tolerance
    if not at_node:
        w0 = max(reversal.layer, 2.0 * budget / reversal.flip)
        return reversal.time, w0, w0
    resolved = layers * reversal.layer
    after = resolved if reversal.unresolved_error > budget else None
    if end_weight == 0.0:  # no collocation point at the node: both sides as the one after
        return reversal.time, after, after
    return reversal.time, max(resolved, budget / (end_weight * reversal.flip)), after


def graded_nodes(
    base_nodes: np.ndarray,
    sides: Sequence[Side],
    anchors: Sequence[float] = (),
    growth: float = GROWTH,
    caps: Sequence[tuple[float, float, float]] = (),
) -> np.ndarray:
    """Mesh nodes (K+1,) from ``base_nodes`` (N+1,) graded towards ``sides``.

    The first and last base node and every time in ``anchors`` are nodes of the result;
    each ``(start, end, width)`` of ``caps`` [s] bounds the width on that span (the halved
    intervals of an earlier round that failed).
    """
    t0, t1 = float(base_nodes[0]), float(base_nodes[-1])
    edges = [edge for start, end, _ in caps for edge in (start, end)]
    grid = np.union1d(_grid(t0, t1, sides, growth), np.clip([*base_nodes, *edges], t0, t1))
    k = np.clip(np.searchsorted(base_nodes, grid, side="right") - 1, 0, base_nodes.size - 2)
    width = np.diff(base_nodes)[k]
    for start, end, cap in caps:
        width = np.where((grid >= start) & (grid <= end), np.minimum(width, cap), width)
    for time, before, after in sides:
        for w0, here in ((before, grid <= time), (after, grid >= time)):
            if w0 is not None:
                graded = staircase(np.abs(grid - time), w0, growth)
                width = np.where(here, np.minimum(width, graded), width)
    fixed = np.unique(np.clip([t0, t1, *anchors], t0, t1))
    return equidistribute(grid, width, fixed)


def staircase(distance: np.ndarray, w0: float, growth: float) -> np.ndarray:
    """The graded widths [s] at ``distance`` [s] from a reversal.

    ``w0 growth^j`` on the ``j``-th interval out, whose inner edge is
    ``w0 (growth^j - 1) / (growth - 1)`` away. A staircase rather than the line
    ``w0 + (growth - 1) distance``: equidistribution puts an interval where
    ``integral 1 / w`` reaches 1, which on the line lets the interval at the reversal grow
    to ``(e - 1) w0``; on the staircase the wanted intervals are exactly its steps.
    """
    steps = np.floor(np.log1p(distance * (growth - 1.0) / w0) / np.log(growth) + 1e-12)
    return w0 * growth ** np.maximum(steps, 0.0)


def _grid(t0: float, t1: float, sides: Sequence[Side], growth: float = GROWTH) -> np.ndarray:
    """A uniform grid of :data:`GRID` points, finer near each reversal.

    A tenth of the width there, and a point just either side of every staircase edge (so
    that no step is smeared).
    """
    parts = [np.linspace(t0, t1, GRID + 1)]
    for time, before, after in sides:
        for w0, sign in ((before, -1.0), (after, 1.0)):
            if w0 is None:
                continue
            parts.append(time + sign * w0 * np.linspace(0.0, 30.0, 301))
            edges = w0 * (growth ** np.arange(1, 40) - 1.0) / (growth - 1.0)
            edges = edges[edges < t1 - t0]
            offsets = np.concatenate([edges * (1 - 1e-9), edges * (1 + 1e-9)])
            parts.append(time + sign * offsets)
    grid = np.unique(np.concatenate(parts))
    return grid[(grid >= t0) & (grid <= t1)]


def equidistribute(grid: np.ndarray, width: np.ndarray, anchors: np.ndarray) -> np.ndarray:
    """Nodes splitting ``integral 1 / w`` into equal whole parts between sorted ``anchors``."""
    density = 1.0 / width
    steps = 0.5 * (density[1:] + density[:-1]) * np.diff(grid)
    cumulative = np.concatenate([[0.0], np.cumsum(steps)])
    nodes = [anchors[:1]]
    for a, b in zip(anchors[:-1], anchors[1:], strict=True):
        ia, ib = np.interp([a, b], grid, cumulative)
        count = max(1, int(np.ceil(ib - ia - 1e-9)))
        inner = np.interp(np.linspace(ia, ib, count + 1)[1:], cumulative, grid)
        inner[-1] = b
        nodes.append(inner)
    return np.concatenate(nodes)


def halved_spans(nodes: np.ndarray, marked: np.ndarray) -> list[tuple[float, float, float]]:
    """``(start, end, half width)`` [s] of each ``marked`` interval (N,) of ``nodes``."""
    k = np.flatnonzero(marked)
    return [(float(nodes[i]), float(nodes[i + 1]), 0.5 * float(nodes[i + 1] - nodes[i])) for i in k]
