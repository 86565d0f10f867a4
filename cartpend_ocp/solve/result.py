"""What a solve returns: :class:`Solution`.

Its :class:`Attempt` records and the primal-dual :class:`Iterate` that warm-starts a neighbouring
run.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cartpend_ocp.check.verification import Verification
from cartpend_ocp.physics.trajectory import Trajectory


@dataclass(frozen=True, eq=False)
class Solution:
    """The outcome of one solve.

    Attributes
    ----------
    status : ``solved``, ``infeasible``, ``max_iter`` or ``failed``.
    message : one line explaining the status.
    trajectory : the result on the mesh nodes, labelled ``optimal``, its ``sampler`` the
        collocation polynomial; ``None`` when no solve was attempted.
    objective : ``effort * integral F^2 dt + time * T`` [N^2 s, s weighted].
    final_time : T [s].
    iterations : Ipopt iterations.
    solve_seconds : wall time of the Ipopt call [s].
    build_seconds : time to build the NLP and the solver [s].
    stats : Ipopt's statistics (return status, timings per function...).
    verification : the independent check of ``trajectory``.
    warm_start : the guess's name.
    log : Ipopt's printed output.
    iterate : the primal-dual solution, to warm-start a neighbouring run (``iterate=``).
    attempts : every attempt of the continuation, in order.
    diagnosis : without a verified solution, the violated constraints of ``trajectory``
        ranked worst first, in words (:mod:`cartpend_ocp.check.diagnosis`), then hints.
    fractions : the mesh solved on, each interval's share of ``final_time`` (N,).
    friction : how a plan with Coulomb friction was solved (smoothings, reversal phases,
        rounds: :mod:`cartpend_ocp.solve.friction`); None for the others.
    starts : with ``solver.starts`` > 1, one record per start solved (name, status,
        iterations, seconds, objective), in the order they were planned; else empty.
    """

    status: str
    message: str
    trajectory: Trajectory | None = None
    objective: float = float("nan")
    final_time: float = float("nan")
    iterations: int = 0
    solve_seconds: float = 0.0
    build_seconds: float = 0.0
    stats: dict[str, Any] = field(default_factory=dict, repr=False)
    verification: Verification | None = None
    warm_start: str = ""
    log: str = field(default="", repr=False)
    iterate: Iterate | None = field(default=None, repr=False)
    attempts: tuple[Attempt, ...] = ()
    diagnosis: tuple[str, ...] = ()
    fractions: tuple[float, ...] = ()
    friction: FrictionRecord | None = None
    starts: tuple[Attempt, ...] = ()

    @property
    def solved(self) -> bool:
        """True for a verified, converged solve."""
        return self.status == "solved"


@dataclass(frozen=True)
class Attempt:
    """One solve attempt of the continuation.

    Attributes
    ----------
    name : what was tried (``analytic``, ``homotopy (5 steps, obstacles to 100%)``...).
    status : the attempt's status, as :attr:`Solution.status`.
    iterations : Ipopt iterations (summed over a homotopy's steps).
    seconds : wall time of the attempt [s].
    objective : its objective (nan without one).
    message : one line from the solver.
    """

    name: str
    status: str
    iterations: int
    seconds: float
    objective: float
    message: str = ""

    @classmethod
    def of(cls, name: str, solution: Solution, seconds: float) -> Attempt:
        """The record of ``solution``, an attempt called ``name`` that took ``seconds``."""
        return cls(
            name,
            solution.status,
            solution.iterations,
            seconds,
            solution.objective,
            solution.message,
        )

    def as_dict(self) -> dict[str, Any]:
        """Plain mapping of the fields."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


@dataclass(frozen=True, eq=False)
class Iterate:
    """A primal-dual point of the NLP: variables, bound and constraint multipliers.

    ``fractions`` is the mesh the point belongs to (each interval's share of the horizon;
    empty: the uniform mesh of the scenario it is offered to), so that a point solved on a
    refined mesh can warm-start a neighbour on that mesh.
    """

    x: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray
    fractions: tuple[float, ...] = ()

    @classmethod
    def of(cls, result: dict[str, Any], fractions: tuple[float, ...] = ()) -> Iterate:
        """From an ``nlpsol`` result on the mesh ``fractions``."""
        x, lam_x, lam_g = (np.asarray(result[k]).ravel() for k in ("x", "lam_x", "lam_g"))
        return cls(x, lam_x, lam_g, tuple(fractions))

    def arguments(self) -> dict[str, np.ndarray]:
        """The ``nlpsol`` arguments starting from this point."""
        return {"x0": self.x, "lam_x0": self.lam_x, "lam_g0": self.lam_g}


@dataclass(frozen=True)
class Cut:
    """A velocity reversal a mesh was cut at (a node where that joint's velocity is 0).

    Attributes
    ----------
    time : when [s], on the solution the mesh was designed from.
    joint : ``"cart"`` or ``"pendulum"``.
    layer : how long the smoothed Coulomb friction takes to flip there [s].
    """

    time: float
    joint: str
    layer: float


@dataclass(frozen=True)
class Round:
    """One solve of a plan with friction: an eased one, or one on reversal phases.

    Attributes
    ----------
    name : what was solved (``analytic at smoothing 0.1``, ``analytic on reversal phases (1)``).
    smoothing : the Coulomb smoothing it was solved at [m/s or rad/s].
    intervals : N of its mesh.
    phases : its phase count (1 for a solve on the uniform mesh).
    status : its status, as :attr:`Solution.status` (verified at ``smoothing``).
    objective : its objective.
    max_defect : its largest verified interval defect.
    iterations : Ipopt iterations (a ladder's summed over its meshes).
    seconds : wall time [s].
    """

    name: str
    smoothing: float
    intervals: int
    phases: int
    status: str
    objective: float
    max_defect: float
    iterations: int
    seconds: float

    def as_dict(self) -> dict[str, Any]:
        """Plain mapping of the fields."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


@dataclass(frozen=True)
class FrictionRecord:
    """How a plan with Coulomb friction was solved (``summary.json``'s ``friction``).

    Attributes
    ----------
    mesh : ``"reversals"`` (eased solves, then phases cut at the reversals) or ``"uniform"``.
    smoothing_path : the smoothings solved before the scenario's own, largest first.
    phases : intervals per phase of the last phase solve (empty when none ran).
    cuts : the reversals its mesh was cut at.
    rounds : every solve of the plan, in order.
    """

    mesh: str
    smoothing_path: tuple[float, ...] = ()
    phases: tuple[int, ...] = ()
    cuts: tuple[Cut, ...] = ()
    rounds: tuple[Round, ...] = ()

    def as_dict(self) -> dict[str, Any]:
        """Plain, JSON-ready mapping."""
        return {
            "mesh": self.mesh,
            "smoothing_path": list(self.smoothing_path),
            "phases": list(self.phases),
            "cuts": [{"time": c.time, "joint": c.joint, "layer": c.layer} for c in self.cuts],
            "rounds": [r.as_dict() for r in self.rounds],
        }
