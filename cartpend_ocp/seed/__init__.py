"""The seed room: the report's analytic method and its phase portraits.

- :mod:`~cartpend_ocp.seed.analytic`: the three-phase trajectory (raise with a constant force,
  carry with the angle held, lower), :func:`analytic_trajectory`, :func:`raise_force`;
- :mod:`~cartpend_ocp.seed.portrait`: equilibria and separatrices of the reduced
  theta-dynamics under a constant force.
"""

from cartpend_ocp.seed.analytic import AnalyticSolution, analytic_trajectory, raise_force
from cartpend_ocp.seed.portrait import equilibria, separatrices

__all__ = ["AnalyticSolution", "analytic_trajectory", "equilibria", "raise_force", "separatrices"]
