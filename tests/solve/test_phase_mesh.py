"""Graded meshes: anchors kept, widths within the width function, the side rules."""

import numpy as np
import pytest
from conftest import CONFIGS
from friction_support import OMEGA, sine_trajectory

from cartpend_ocp.check.reversals import Reversal
from cartpend_ocp.solve.grading import GROWTH, graded_nodes, halved_spans, side_widths
from cartpend_ocp.solve.phase_mesh import end_weight


def test_anchors_are_nodes_and_widths_grow_geometrically():
    base = np.linspace(0.0, 3.0, 101)  # 30 ms
    sides = [(1.0, 0.5e-3, 2e-3), (2.0, 1e-3, None)]
    nodes = graded_nodes(base, sides, anchors=[1.0, 2.0])
    h = np.diff(nodes)
    assert nodes[0] == 0.0 and nodes[-1] == 3.0
    assert np.min(np.abs(nodes - 1.0)) == 0.0 and np.min(np.abs(nodes - 2.0)) == 0.0
    k1 = int(np.flatnonzero(nodes == 1.0)[0])
    assert 0.9 <= h[k1 - 1] / 0.5e-3 <= 1.001 and 0.9 <= h[k1] / 2e-3 <= 1.001
    assert np.all(h <= 0.03 * (1 + 1e-9))
    k2 = int(np.flatnonzero(nodes == 2.0)[0])
    ratios = np.delete(h[1:] / h[:-1], [k1 - 1, k2 - 1])  # the sides differ at the anchors
    assert np.max(np.maximum(ratios, 1 / ratios)) < GROWTH * 1.1  # graded elsewhere
    assert 0.9 <= h[k2 - 1] / 1e-3 <= 1.001 and h[k2] > 0.02  # no grading after


def test_the_graded_intervals_are_the_staircase():
    """Anchored at a reversal, the intervals out from it are w0, 2 w0, 4 w0...: never longer,
    and at most 10 % shorter (the segment's whole count of intervals is spread over it)."""
    base = np.linspace(0.0, 1.0, 51)  # 20 ms
    nodes = graded_nodes(base, [(0.4, 1e-3, 1e-3)], anchors=[0.4])
    k = int(np.flatnonzero(nodes == 0.4)[0])
    after, before = np.diff(nodes[k : k + 5]), -np.diff(nodes[k - 4 : k + 1][::-1])
    wanted = np.minimum(1e-3 * GROWTH ** np.arange(4), 0.02)  # never above the base width
    for got in (after, before):
        assert np.all(got <= wanted * 1.001) and np.all(got >= 0.9 * wanted)
    assert np.all(np.diff(nodes) <= 0.02 * (1 + 1e-9))


def test_halved_spans_cap_the_width():
    """Every interval holds at most one unit of ``integral 1 / w`` (by fine quadrature), with
    ``w`` halved on the marked interval; the count is the integral rounded up."""
    nodes = np.linspace(0.0, 1.0, 11)
    marked = np.zeros(10, dtype=bool)
    marked[3] = True
    refined = graded_nodes(nodes, [], caps=halved_spans(nodes, marked))

    def width(t):
        return np.where((t >= 0.3) & (t <= 0.4), 0.05, 0.1)

    for a, b in zip(refined[:-1], refined[1:], strict=True):
        t = np.linspace(a, b, 20001)
        assert np.trapezoid(1.0 / width(t), t) <= 1.0 + 1e-3
    assert refined.size - 1 in (11, 12)  # integral 11, rounded up


def test_side_rules_at_a_pinned_node():
    budget_tol = 1e-4
    slow = Reversal(1.0, "cart", 7.0, 0.01 / 7.0, 0.64)  # cart: flip costs 6e-4 unresolved
    small = Reversal(1.0, "pendulum", 30.0, 0.01 / 30.0, 0.12)  # pendulum: 2.8e-5 unresolved
    weight = end_weight(3, "radau")
    assert weight == pytest.approx(1 / 9)
    _, before, after = side_widths(slow, budget_tol, True, weight, safety=0.3, layers=1.0)
    assert after == pytest.approx(slow.layer)
    assert before == pytest.approx(max(slow.layer, 0.3e-4 / (weight * 0.64)))
    _, before, after = side_widths(small, budget_tol, True, weight, safety=0.3, layers=1.0)
    assert after is None  # the interval starting at the node misses only 2.8e-5
    assert before == pytest.approx(0.3e-4 / (weight * 0.12))  # Radau's end point sees tanh(0)
    assert end_weight(3, "legendre") == 0.0


def test_a_phase_mesh_is_cut_and_pinned_at_the_known_reversals():
    """dx = A sin(w t): the cart reverses at k pi / w. The design cuts there (the cart has the
    larger flip), pins dx at those nodes, keeps every interval within T / N and the shares
    and local fractions consistent with the nodes."""
    from cartpend_ocp.scenario.loading import load_scenario
    from cartpend_ocp.solve.phase_mesh import PAD, design_phases

    scenario = load_scenario(CONFIGS / "friction_swingup.yaml")
    T, base = 2.0, 50
    layout = design_phases(scenario, sine_trajectory(np.linspace(0.0, T, 41)), base, 1e-4)
    cart_zeros = np.pi / OMEGA * np.arange(1, 4)
    cuts = [c.time for c in layout.cuts if c.joint == "cart"]
    np.testing.assert_allclose(cuts, cart_zeros, atol=1e-4)
    boundaries = np.cumsum(layout.counts)[:-1]
    for pin, node, cut in zip(layout.design.pins, boundaries, layout.cuts, strict=True):
        assert pin.node == node and layout.nodes[node] == pytest.approx(cut.time, abs=1e-12)
        assert pin.column == (2 if cut.joint == "cart" else 3)
    assert layout.intervals % PAD == 0 and layout.intervals > base
    h = np.diff(layout.nodes)
    assert np.all(h > 0) and np.all(h <= T / base * (1 + 1e-9))
    phase_of = np.repeat(np.arange(len(layout.counts)), layout.counts)
    rebuilt = layout.design.shares[phase_of] * layout.design.local * T
    np.testing.assert_allclose(rebuilt, h, rtol=1e-9)
    for node in boundaries:  # graded towards every cut, finest at the cut
        assert h[node - 1] < 0.25 * T / base and h[node] <= h[node + 2]
