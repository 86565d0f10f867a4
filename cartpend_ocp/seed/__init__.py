"""The seed room: the report's analytic method, its completion, and its phase portraits.

- :mod:`~cartpend_ocp.seed.analytic`: the seed's three-phase trajectory (raise with a constant
  force, carry with the angle held, lower), :func:`analytic_trajectory`, :func:`raise_force`;
- :mod:`~cartpend_ocp.seed.transfer`: rest-to-rest swings under a constant force (Eq. 2.2, and
  with friction a root find on the force);
- :mod:`~cartpend_ocp.seed.family`: the frictionless five-phase family in closed form and by
  quadrature, for choosing the raise;
- :mod:`~cartpend_ocp.seed.angles`: every raise angle checked against the scenario, the best
  kept, and why none works;
- :mod:`~cartpend_ocp.seed.five`: the five phases built exactly, the carries solved;
- :mod:`~cartpend_ocp.seed.complete`: :func:`complete_trajectory`, at rest at the goal, or
  why not;
- :mod:`~cartpend_ocp.seed.method`: ``analytic.method: seed | complete`` and the facts of the
  ``summary.json`` block;
- :mod:`~cartpend_ocp.seed.portrait`: equilibria and separatrices of the reduced
  theta-dynamics under a constant force.
"""

from cartpend_ocp.seed.analytic import AnalyticSolution, analytic_trajectory, raise_force
from cartpend_ocp.seed.complete import CompleteSolution, complete_trajectory
from cartpend_ocp.seed.method import analytic_solution, describe
from cartpend_ocp.seed.portrait import equilibria, separatrices
from cartpend_ocp.seed.transfer import Transfer, transfer

__all__ = [
    "AnalyticSolution",
    "CompleteSolution",
    "Transfer",
    "analytic_solution",
    "analytic_trajectory",
    "complete_trajectory",
    "describe",
    "equilibria",
    "raise_force",
    "separatrices",
    "transfer",
]
