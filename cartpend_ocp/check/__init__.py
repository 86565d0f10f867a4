"""The check room: trajectories judged by a code path separate from the transcription.

- :mod:`~cartpend_ocp.check.verification`: :func:`verify` (interval defects by CVODES, limits and
  clearance on a dense grid), :class:`Tolerances`, :class:`Verification`;
- :mod:`~cartpend_ocp.check.diagnosis`: what stays violated, ranked, in words;
- :mod:`~cartpend_ocp.check.figures`: a trajectory's figures and objective, side by side;
- :mod:`~cartpend_ocp.check.reversals`: velocity reversals, where Coulomb friction flips.
"""

from cartpend_ocp.check.diagnosis import diagnose
from cartpend_ocp.check.figures import compare, objective_of
from cartpend_ocp.check.verification import DEFAULT_TOLERANCES, Tolerances, Verification, verify

__all__ = [
    "DEFAULT_TOLERANCES",
    "Tolerances",
    "Verification",
    "compare",
    "diagnose",
    "objective_of",
    "verify",
]
