"""Identification of the rig: cart mass and frictions from a logged run.

The log format, the outputs and their uncertainty are described in ``docs/identification.md``.

:func:`identify` fits a :class:`RigLog` by output error (multiple shooting, Ipopt) and returns
an :class:`IdentificationResult` (estimates with std, 95 % intervals, correlation, validation,
warnings; ``to_json`` is the ``identification.json`` body); :func:`identified_scenario` puts
the estimates into a scenario. :func:`design_excitation` designs the force profile that makes
the parameters identifiable. :mod:`~cartpend_ocp.identify.rig` is a synthetic rig for tests
and notebooks; :mod:`cartpend_ocp.viz.identification` draws the results.
"""

from cartpend_ocp.identify.api import IdentifySettings, identify
from cartpend_ocp.identify.excite import Excitation, ExcitationSettings, design_excitation
from cartpend_ocp.identify.log import LogError, RigLog, check_log, parse_log, read_log
from cartpend_ocp.identify.result import (
    IdentificationResult,
    ParameterEstimate,
    identified_scenario,
    identified_yaml,
)

__all__ = [
    "Excitation",
    "ExcitationSettings",
    "IdentificationResult",
    "IdentifySettings",
    "LogError",
    "ParameterEstimate",
    "RigLog",
    "check_log",
    "design_excitation",
    "identified_scenario",
    "identified_yaml",
    "identify",
    "parse_log",
    "read_log",
]
