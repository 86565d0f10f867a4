"""The collocation NLP on a mesh of phases whose lengths are variables: :class:`PhaseProblem`.

A mesh cut at the velocity reversals of an earlier solution (:mod:`cartpend_ocp.solve.friction`)
has *phases*: phase ``p`` holds ``n_p`` intervals (:attr:`Structure.phases`, which fixes the
NLP's shape); its share of the horizon ``S_p`` is a decision variable with ``sum_p S_p = 1``,
and within it the intervals keep fixed relative lengths ``local_k`` (parameters, summing to 1
in each phase), so that

    h_k = T S_p(k) local_k.

At each inner phase boundary the velocity of the joint that reverses there is held at 0 by a
bound on that node's state (:class:`Pin`). The reversal is then a mesh node wherever the
optimiser moves it, and the intervals graded towards it move with it. The phases add as many
variables (the shares) as equations (the pins and the sum): the optimiser gets no freedom to
place the mesh where the discretisation error pays (free interval lengths without pins
lowered the objective by exploiting that error; ``benchmarks/README.md``).

Everything else is :class:`~cartpend_ocp.nlp.transcription.CollocationProblem`'s: its interval
function (which takes its ``fraction`` as an input) is wrapped with ``fraction = S local`` and
mapped over the mesh; the derivatives are assembled per interval as there
(:func:`cartpend_ocp.nlp.derivatives.derivative_functions`). With one phase, ``S = 1`` is
fixed by its bounds and there is no sum row: the NLP is then the uniform one on the mesh
``local``.

The shares, local fractions and pins are numbers given at solve time (a :class:`PhaseDesign`),
so one built solver serves every mesh of one layout.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from cartpend_ocp.nlp.transcription import (
    CollocationProblem,
    Structure,
    Variables,
    parameter_count,
)
from cartpend_ocp.scenario.schema import Scenario

SHARE_RANGE = (0.25, 4.0)
"""Each phase's share may shrink or grow by these factors from its design value."""


@dataclass(frozen=True)
class Pin:
    """A node where a joint's velocity is held at 0 (``column`` 2: ``dx``, 3: ``dtheta``)."""

    node: int
    column: int


@dataclass(frozen=True, eq=False)
class PhaseDesign:
    """The solve-time numbers of a phase mesh (its layout is the problem's structure).

    Attributes
    ----------
    shares : (P,) each phase's designed share of the horizon (the start and the centre of
        the bounds of ``S``).
    local : (N,) each interval's share of its phase (summing to 1 per phase).
    pins : the nodes where a joint's velocity is held at 0 (the inner phase boundaries).
    share_range : factors by which each share may shrink or grow from its design value.
    """

    shares: np.ndarray
    local: np.ndarray
    pins: tuple[Pin, ...] = ()
    share_range: tuple[float, float] = SHARE_RANGE

    @classmethod
    def uniform(cls, intervals: int) -> PhaseDesign:
        """One phase of ``intervals`` equal intervals, nothing pinned."""
        return cls(np.ones(1), np.full(intervals, 1.0 / intervals))


class PhaseProblem(CollocationProblem):
    """The collocation NLP on the phases of ``structure.phases`` (intervals per phase).

    The decision vector is :class:`CollocationProblem`'s followed by the phase shares ``S``
    (P,); the rows are its rows followed, with more than one phase, by ``sum(S) - 1``;
    ``nlp["p"]`` is the scenario's parameters followed by the within-phase fractions
    ``local`` (N,). ``structure.fractions`` must be empty: the mesh is given at solve time.

    Raises
    ------
    ValueError
        For phase counts that do not split the intervals, or a structure with fractions.
    """

    def __init__(self, structure: Structure) -> None:
        counts = tuple(int(c) for c in structure.phases)
        if structure.fractions:
            raise ValueError("a phase mesh takes its fractions at solve time, not in the structure")
        if sum(counts) != structure.intervals or min(counts, default=0) < 1:
            raise ValueError(f"phase counts {counts} do not split {structure.intervals} intervals")
        self.counts = counts
        self.phase_of = np.repeat(np.arange(len(counts)), counts)
        super().__init__(structure)

    # --- layout -------------------------------------------------------------------------------
    @property
    def phases(self) -> int:
        """P, the number of phases."""
        return len(self.counts)

    @property
    def base_size(self) -> int:
        """Length of the decision vector without the shares (:class:`CollocationProblem`'s)."""
        return CollocationProblem.size.fget(self)

    @property
    def size(self) -> int:
        """Length of the decision vector: the collocation variables and the phase shares."""
        return self.base_size + self.phases

    @property
    def shared_count(self) -> int:
        """Length of the scenario's part of the parameter vector."""
        return parameter_count(self.structure)

    @property
    def sum_rows(self) -> int:
        """Rows after the intervals' rows: 1 (``sum(S) - 1``) with several phases, else 0."""
        return int(self.phases > 1)

    def _gather_indices(self) -> np.ndarray:
        """Each interval's variables as in :class:`CollocationProblem` and, last, its share."""
        share = self.base_size + self.phase_of[None, :]
        return np.vstack([CollocationProblem._gather_indices(self), share]).astype(int)

    # --- building -----------------------------------------------------------------------------
    def _build(self) -> None:
        N = self.structure.intervals
        self.interval = _phase_interval(self._interval_function())
        self.gather = self._gather_indices()
        self.fractions = self.structure.mesh_fractions  # the design's are parameters
        w = ca.MX.sym("w", self.size)
        p = ca.MX.sym("p", self.shared_count + N)
        shared, local = p[: self.shared_count], p[self.shared_count :]
        rows, _ = self.interval.map(N)(self.local_variables(w), shared, local.T)
        shares = w[self.base_size :]
        g = ca.vec(rows)
        if self.sum_rows:
            g = ca.vertcat(g, ca.sum1(shares) - 1.0)
        fractions = ca.vec(shares[self.phase_of.tolist()]) * local
        self.nlp = {"x": w, "p": p, "f": self._phase_objective(w, shared, fractions), "g": g}

    def _phase_objective(self, w: ca.MX, shared: ca.MX, fractions: ca.MX) -> ca.MX:
        """The intervals' shares summed: ``effort T sum_k f_k U_k^2 + time T sum_k f_k``.

        ``sum f = 1`` at a feasible point; in this form the Hessian assembled from the
        intervals is exactly the objective's.
        """
        T, U = w[0], w[self.gather[4 + 4 * self.structure.degree].tolist()]
        return shared[-2] * T * ca.dot(fractions, U**2) + shared[-1] * T * ca.sum1(fractions)

    # --- solve-time numbers -------------------------------------------------------------------
    def parameters(self, scenario_parameters: np.ndarray, local: np.ndarray) -> np.ndarray:
        """The parameter vector: the scenario's, then ``local`` (N,) normalised per phase."""
        local = np.asarray(local, dtype=float)
        if local.size != self.structure.intervals:
            raise ValueError(
                f"{local.size} local fractions for {self.structure.intervals} intervals"
            )
        sums = np.bincount(self.phase_of, weights=local)
        return np.concatenate([scenario_parameters, local / sums[self.phase_of]])

    def bounds(self, scenario: Scenario, design: PhaseDesign | None = None) -> dict[str, Any]:
        """``lbx, ubx, lbg, ubg``: :class:`CollocationProblem`'s, and those of ``design``.

        The shares within ``design.share_range`` of their design value (one phase: ``S = 1``
        fixed); the sum row equal to 0; each pinned velocity held at 0.
        """
        design = design or PhaseDesign(np.full(self.phases, 1.0 / self.phases), np.ones(0))
        out = CollocationProblem.bounds(self, scenario)
        lo, hi = design.share_range if self.phases > 1 else (1.0, 1.0)
        out["lbx"] = np.concatenate([out["lbx"], lo * design.shares])
        out["ubx"] = np.concatenate([out["ubx"], hi * design.shares])
        for pin in design.pins:
            index = 1 + 4 * pin.node + pin.column
            out["lbx"][index] = out["ubx"][index] = 0.0
        out["lbg"] = np.append(out["lbg"], np.zeros(self.sum_rows))
        out["ubg"] = np.append(out["ubg"], np.zeros(self.sum_rows))
        return out

    def split_all(self, w: np.ndarray) -> tuple[Variables, np.ndarray]:
        """``(variables, shares)`` of a decision vector."""
        w = np.asarray(w, dtype=float).ravel()
        return CollocationProblem.split(self, w[: self.base_size]), w[self.base_size :]

    def on_phases(self, shares: np.ndarray, local: np.ndarray) -> PhaseMesh:
        """The problem on the mesh of ``shares`` (P,) and ``local`` (N,).

        The fractions are normalised to sum to 1: a solution's shares sum to 1 only to
        Ipopt's tolerance, and a duration ``T (1 + 1e-8)`` at ``T``'s upper bound would fail
        the duration check.
        """
        fractions = np.asarray(shares)[self.phase_of] * np.asarray(local)
        return PhaseMesh(self, fractions / fractions.sum())


@dataclass(frozen=True, eq=False)
class PhaseMesh:
    """A :class:`PhaseProblem` on one mesh: what guesses and trajectories read of a problem.

    ``structure``, ``fractions``, ``node_times``, ``collocation_times`` and ``hull_times``, as
    :class:`CollocationProblem` has them; the rest of the problem is :attr:`problem`.

    Attributes
    ----------
    problem : the built NLP.
    fractions : (N,) each interval's share of the horizon, summing to 1.
    """

    problem: PhaseProblem
    fractions: np.ndarray

    @property
    def structure(self) -> Structure:
        """The problem's structure."""
        return self.problem.structure

    # the mesh's times, as CollocationProblem computes them from ``fractions`` and ``structure``
    node_times = CollocationProblem.node_times
    hull_times = CollocationProblem.hull_times
    collocation_times = CollocationProblem.collocation_times
    _interval_times = CollocationProblem._interval_times


def build_problem(structure: Structure) -> CollocationProblem:
    """The NLP of ``structure``: a :class:`PhaseProblem` when it has phases."""
    return PhaseProblem(structure) if structure.phases else CollocationProblem(structure)


def _phase_interval(interval: ca.Function) -> ca.Function:
    """``(z + [S], p, local) -> (rows, objective)``: ``interval`` with ``fraction = S local``."""
    z = ca.SX.sym("z", interval.size1_in(0) + 1)
    p, local = ca.SX.sym("p", interval.size1_in(1)), ca.SX.sym("local")
    rows, objective = interval(z[:-1], p, z[-1] * local)
    return ca.Function("phase_interval", [z, p, local], [rows, objective])
