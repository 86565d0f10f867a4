"""Reading scenarios: :func:`load_scenario` from a file, :func:`parse_scenario` from a mapping.

Both return a frozen :class:`~cartpend_ocp.scenario.schema.Scenario` with every default filled
in, or raise :class:`~cartpend_ocp.scenario.errors.ScenarioError` listing every problem at
once, one line each, naming the key's path.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pydantic import ValidationError

from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.errors import ScenarioError, explain, read_yaml_mapping
from cartpend_ocp.scenario.schema import (
    GUESS_NAMES,
    LimitsConfig,
    ModelConfig,
    ObstaclesConfig,
    Scenario,
    TaskConfig,
    boundary_problems,
)


# --- loading ----------------------------------------------------------------------------------
def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file; the name defaults to the file's stem.

    A relative ``ocp.warm_start`` path is taken relative to the file and stored absolute.

    Raises
    ------
    ScenarioError
        With one line per problem: missing or unreadable file, bad YAML, bad keys or values.
    """
    path = Path(path)
    data = read_yaml_mapping(path)
    if "sweep" in data:
        raise ScenarioError(
            [f"{path}: sweep: holds several runs; run them with 'cartpend-ocp batch {path}'"]
        )
    return parse_scenario(prepare_file_data(data, path))


def prepare_file_data(data: dict[str, Any], path: Path) -> dict[str, Any]:
    """Fill in what depends on the file: the default name and the warm-start path."""
    data = dict(data)
    data.setdefault("name", path.stem)
    ocp = data.get("ocp")
    if isinstance(ocp, dict) and isinstance(ocp.get("warm_start"), str):
        ocp = dict(ocp)
        ocp["warm_start"] = _resolve_warm_start(ocp["warm_start"], path.parent)
        data["ocp"] = ocp
    return data


def _resolve_warm_start(value: str, base: Path) -> str:
    if value in GUESS_NAMES:
        return value
    return str((base / Path(value).expanduser()).resolve())


def parse_scenario(data: dict[str, Any]) -> Scenario:
    """Validate a mapping against the schema; raises :class:`ScenarioError` with every problem."""
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as err:
        problems = explain(err, Scenario) + _partialboundary_problems(data)
        raise ScenarioError(list(dict.fromkeys(problems))) from None
    _check_warm_start(scenario)
    return scenario


def _check_warm_start(scenario: Scenario) -> None:
    """A warm-start CSV must exist and read as a trajectory (header, numbers, times)."""
    value = scenario.ocp.warm_start
    if value in GUESS_NAMES:
        return
    if not Path(value).is_file():
        raise ScenarioError(
            [f"ocp.warm_start: {value}: no such file (or use {' or '.join(GUESS_NAMES)})"]
        )
    try:
        Trajectory.read_csv(value)
    except ValueError as err:
        raise ScenarioError([f"ocp.warm_start: {err}"]) from None


def validated(scenario: Scenario | dict[str, Any]) -> Scenario:
    """``scenario`` checked again (a copy made with ``model_copy(update=...)`` is not).

    For the Python entry points: a mapping is parsed, a :class:`Scenario` re-validated.

    Raises
    ------
    ScenarioError
        One line per problem, naming the key.
    TypeError
        For anything else.
    """
    if isinstance(scenario, dict):
        return parse_scenario(scenario)
    if not isinstance(scenario, Scenario):
        raise TypeError(f"expected a Scenario or a mapping, got {type(scenario).__name__}")
    return parse_scenario(scenario.model_dump(mode="python"))


def _partialboundary_problems(data: Any) -> list[str]:
    """The boundary checks on whichever sections are valid on their own."""
    if not isinstance(data, dict):
        return []
    sections = {
        "model": ModelConfig,
        "limits": LimitsConfig,
        "task": TaskConfig,
        "obstacles": ObstaclesConfig,
    }
    parts = {}
    for key, schema in sections.items():
        try:
            parts[key] = schema.model_validate(data.get(key, {}))
        except ValidationError:
            parts[key] = None
    return list(boundary_problems(**parts))
