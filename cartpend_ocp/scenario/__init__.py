"""The scenario room: scenario files read, checked and resolved, and sweeps expanded.

- :mod:`~cartpend_ocp.scenario.schema`: :class:`Scenario` and its sections (one typed,
  documented field per key, every default filled in);
- :mod:`~cartpend_ocp.scenario.loading`: :func:`load_scenario`, :func:`parse_scenario`;
- :mod:`~cartpend_ocp.scenario.errors`: :class:`ScenarioError` (one line per problem, naming
  the key) and the YAML reader;
- :mod:`~cartpend_ocp.scenario.options`: Ipopt options checked by Ipopt at load;
- :mod:`~cartpend_ocp.scenario.types`: the number types (finite, SI, sane magnitudes);
- :mod:`~cartpend_ocp.scenario.sweep`: ``sweep:`` sections expanded into named runs;
- :mod:`~cartpend_ocp.scenario.names`: run names safe as directory names.
"""

from cartpend_ocp.scenario.errors import ScenarioError
from cartpend_ocp.scenario.loading import load_scenario, parse_scenario
from cartpend_ocp.scenario.schema import GUESS_NAMES, Scenario

__all__ = ["GUESS_NAMES", "Scenario", "ScenarioError", "load_scenario", "parse_scenario"]
