"""The NLP room: the direct-collocation problem, its derivatives and its Ipopt solvers.

- :mod:`~cartpend_ocp.nlp.transcription`: :class:`Structure` (what fixes the NLP's shape) and
  :class:`CollocationProblem` (the parametric NLP: collocation, continuity, separating lines);
- :mod:`~cartpend_ocp.nlp.phases`: :class:`PhaseProblem`, the NLP on phases of variable length
  (a mesh cut at velocity reversals, pinned velocities);
- :mod:`~cartpend_ocp.nlp.derivatives`: exact Jacobian and Hessian assembled per interval;
- :mod:`~cartpend_ocp.nlp.solvers`: :class:`SolverCache`, built solvers with a deadline;
- :mod:`~cartpend_ocp.nlp.jit`: the NLP compiled to C once per structure.
"""

from cartpend_ocp.nlp.solvers import SolverCache, shared_cache
from cartpend_ocp.nlp.transcription import CollocationProblem, Structure

__all__ = ["CollocationProblem", "SolverCache", "Structure", "shared_cache"]
