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
    """A primal-dual point of the NLP: variables, bound and constraint multipliers."""

    x: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray

    @classmethod
    def of(cls, result: dict[str, Any]) -> Iterate:
        """From an ``nlpsol`` result."""
        return cls(*(np.asarray(result[k]).ravel() for k in ("x", "lam_x", "lam_g")))

    def arguments(self) -> dict[str, np.ndarray]:
        """The ``nlpsol`` arguments starting from this point."""
        return {"x0": self.x, "lam_x0": self.lam_x, "lam_g0": self.lam_g}
