"""The mesh of a :class:`~cartpend_ocp.nlp.phases.PhaseProblem` from a solution's reversals.

:func:`design_phases` cuts the horizon at the interior velocity reversals of a solution
(:func:`~cartpend_ocp.check.reversals.find_reversals`), grades the mesh of each phase towards
its ends (:func:`~cartpend_ocp.solve.grading.graded_nodes` with the cuts as anchors) and pins
the reversing joint's velocity at each cut. Reversals closer together than :data:`MIN_PHASE`
(or to the start or goal) are not all cut: of two, the one whose flip costs more unresolved
is kept (the cart's, usually); the mesh is graded towards both anyway.

The layout (intervals per phase) fixes the NLP's shape; the rest (shares, local fractions,
pins) are numbers given at solve time, so a layout that repeats reuses its built solver.
Counts are padded to a multiple of :data:`PAD` by halving the longest intervals, so that
layouts that differ by an interval or two share one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from cartpend_ocp.check.reversals import VELOCITY_COLUMNS, Reversal, find_reversals
from cartpend_ocp.nlp.phases import PhaseDesign, Pin
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.solve.grading import (
    GROWTH,
    PINNED_LAYERS,
    SAFETY,
    graded_nodes,
    halved_spans,
    side_widths,
)

MIN_PHASE = 0.02
"""Shortest phase [s]: reversals closer than this to each other or to an end are not cut."""
PAD = 8
"""Interval counts are rounded up to a multiple of this."""
SLOW_LAYER = 0.25
"""A reversal whose layer exceeds this share of the base interval is not cut (see
:func:`choose_cuts`); the mesh is only graded towards it."""


@dataclass(frozen=True, eq=False)
class Layout:
    """A phase mesh designed from a solution.

    Attributes
    ----------
    counts : intervals per phase (the NLP's shape).
    design : shares, local fractions and pins (numbers at solve time).
    nodes : (N+1,) the designed node times [s] on the solution's horizon.
    reversals : every reversal found (cut or not).
    cuts : the reversals the phases are cut at, in time order.
    """

    counts: tuple[int, ...]
    design: PhaseDesign
    nodes: np.ndarray
    reversals: tuple[Reversal, ...]
    cuts: tuple[Reversal, ...]

    @property
    def intervals(self) -> int:
        """N, the total interval count."""
        return int(sum(self.counts))


def design_phases(
    scenario: Scenario,
    trajectory: Trajectory,
    base_intervals: int,
    tolerance: float,
    *,
    caps: Sequence[tuple[float, float, float]] = (),
    growth: float = GROWTH,
    safety: float = SAFETY,
    layers: float = PINNED_LAYERS,
) -> Layout:
    """The phase layout for ``trajectory``: cut at its reversals, graded towards them.

    Parameters
    ----------
    scenario : what the trajectory solves (friction coefficients, smoothing).
    trajectory : a solution (its collocation polynomial is searched for reversals).
    base_intervals : N of the uniform mesh whose width ``T / N`` is never exceeded.
    tolerance : the interval defect wanted [SI].
    caps : ``(start, end, width)`` as shares of the horizon: the mesh is at most ``width``
        on each span (the halved intervals of earlier rounds that failed the dense check,
        :func:`failed_spans`; they accumulate over the rounds).
    growth, safety, layers : the grading (:mod:`~cartpend_ocp.solve.grading`).
    """
    T = trajectory.duration
    reversals = find_reversals(scenario, trajectory)
    cuts = choose_cuts(reversals, T, T / base_intervals)
    base = np.linspace(0.0, T, base_intervals + 1)
    caps = [(a * T, b * T, w * T) for a, b, w in caps]
    weight = end_weight(scenario.ocp.degree, scenario.ocp.collocation)
    sides = [
        side_widths(r, tolerance, r in cuts or not r.interior, weight, safety, layers)
        for r in reversals
    ]
    nodes = graded_nodes(base, sides, [c.time for c in cuts], growth, caps)
    counts = _phase_counts(nodes, [c.time for c in cuts])
    nodes, counts = _padded(nodes, counts, PAD)
    return Layout(counts, _design(nodes, counts, cuts), nodes, reversals, tuple(cuts))


def failed_spans(trajectory: Trajectory, marked: np.ndarray) -> list[tuple[float, float, float]]:
    """``(start, end, half width)`` of each ``marked`` interval, as shares of the horizon.

    Shares, so that they still apply when the next solve changes the final time.
    """
    T = trajectory.duration
    return [
        (a / T, b / T, w / T) for a, b, w in halved_spans(trajectory.t - trajectory.t[0], marked)
    ]


def end_weight(degree: int, collocation: str) -> float:
    """The collocation's quadrature weight at ``tau = 1`` (0 when no point is there)."""
    tau = ca.collocation_points(degree, collocation)
    if abs(tau[-1] - 1.0) > 1e-12:
        return 0.0
    _, _, B = ca.collocation_coeff(tau)
    return float(np.asarray(B).ravel()[-1])


def choose_cuts(reversals: Sequence[Reversal], duration: float, width: float) -> list[Reversal]:
    """The reversals to cut the mesh at.

    Interior reversals at least :data:`MIN_PHASE` from each other and from the ends, whose
    layer is shorter than :data:`SLOW_LAYER` base intervals ``width`` [s]; of two too close,
    the one whose flip would cost more unresolved. A slow reversal (a velocity crossing 0
    with a small slope, a cart nearly at rest) is left uncut: the mesh graded towards it,
    with intervals no shorter than its layer, follows its flip; pinned, its time would be
    ill-determined (``1 / |dv/dt|``), and the phase lengths with it (``benchmarks/README.md``).
    """
    interior = [
        r
        for r in reversals
        if r.interior
        and r.layer < SLOW_LAYER * width
        and MIN_PHASE <= r.time <= duration - MIN_PHASE
    ]
    chosen: list[Reversal] = []
    for reversal in sorted(interior, key=lambda r: -r.unresolved_error):
        if all(abs(reversal.time - c.time) >= MIN_PHASE for c in chosen):
            chosen.append(reversal)
    return sorted(chosen, key=lambda r: r.time)


def _phase_counts(nodes: np.ndarray, cuts: list[float]) -> list[int]:
    """Intervals in each phase (the cuts are nodes)."""
    positions = [int(np.argmin(np.abs(nodes - c))) for c in cuts]
    edges = [0, *positions, nodes.size - 1]
    return [b - a for a, b in zip(edges[:-1], edges[1:], strict=True)]


def _padded(
    nodes: np.ndarray, counts: list[int], multiple: int
) -> tuple[np.ndarray, tuple[int, ...]]:
    """Halve the longest intervals (not across a cut) until the total is a multiple."""
    counts = list(counts)
    while sum(counts) % multiple:
        k = int(np.argmax(np.diff(nodes)))
        nodes = np.insert(nodes, k + 1, 0.5 * (nodes[k] + nodes[k + 1]))
        phase = int(np.searchsorted(np.cumsum(counts), k, side="right"))
        counts[phase] += 1
    return nodes, tuple(counts)


def _design(nodes: np.ndarray, counts: tuple[int, ...], cuts: list[Reversal]) -> PhaseDesign:
    """Shares, local fractions and pins of a phase mesh."""
    h = np.diff(nodes)
    phase_of = np.repeat(np.arange(len(counts)), counts)
    durations = np.bincount(phase_of, weights=h)
    local = h / durations[phase_of]
    boundaries = np.cumsum(counts)[:-1]
    pins = tuple(
        Pin(int(node), VELOCITY_COLUMNS[cut.joint])
        for node, cut in zip(boundaries, cuts, strict=True)
    )
    return PhaseDesign(durations / durations.sum(), local, pins)
