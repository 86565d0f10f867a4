"""cartpend_ocp in the peers' protocol: ``configs/kelly_swingup.yaml``, one solve per call.

:class:`Peer` solves with ``solve_scenario(..., continuation=False)`` and its own solver cache
(built at the first call, as the peers build theirs); its build and Ipopt times are the
solution's ``build_seconds`` and ``solve_seconds`` (the call's wall time also holds the guess
and the independent verification, which no peer does: reported beside them). ``VARIANTS``
are the settings compared: the default, ``ocp.jit`` (the library compiled by an earlier
process, loaded from disk), ``solver.backend: fatrop`` with ``ocp.jit``.
"""

from __future__ import annotations

import time
from pathlib import Path

from cartpend_ocp.nlp.solvers import SolverCache
from cartpend_ocp.scenario.loading import load_scenario
from cartpend_ocp.solve.api import solve_scenario

CONFIG = Path(__file__).resolve().parents[2] / "configs" / "kelly_swingup.yaml"
VARIANTS = {
    "default": ({}, {}),
    "jit": ({"jit": True}, {}),
    "fatrop-jit": ({"jit": True}, {"backend": "fatrop"}),
}
"""``ocp`` and ``solver`` keys of each variant measured."""


class Peer:
    """The package on Kelly's swing-up with ``intervals`` intervals and a ``variant``."""

    def __init__(self, intervals: int, variant: str = "default") -> None:
        ocp, solver = VARIANTS[variant]
        base = load_scenario(CONFIG)
        self.scenario = base.with_changes(ocp={"intervals": intervals, **ocp}, solver=solver)
        self.cache = SolverCache()
        self.seconds = {}

    def use(self, warm: bool) -> None:
        """Nothing to do: the warm solver is built at the first warm solve (untimed there)."""

    def solve(self, mass: float, previous=None):
        """Solve for the pole ``mass`` from the straight line or ``previous`` (its iterate)."""
        scenario = self.scenario.with_changes(model={"pendulum_mass": mass})
        begin = time.perf_counter()
        solution = solve_scenario(
            scenario, neighbour=previous, continuation=False, cache=self.cache
        )
        self.seconds = {
            "wall": time.perf_counter() - begin,
            "build": solution.build_seconds,
            "solve": solution.solve_seconds,
        }
        return solution, solution.iterations, solution.objective, solution.solved
