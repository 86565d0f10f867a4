"""Sweeps: a scenario file's ``sweep:`` section expanded as a grid into named runs.

A sweep maps dotted key paths to lists of values::

    sweep:
      model.pendulum_mass: [0.1, 0.2, 0.3]
      obstacles.clearance: [0.01, 0.02]

gives six runs, in file order of the keys, named deterministically
``<name>__pendulum_mass=0.1__clearance=0.01`` (filesystem-safe). A list entry is addressed by
its index: ``obstacles.items[1].circle.radius`` (or ``obstacles.items.1.circle.radius``).
:func:`collect_runs` gathers the runs of many files and folders for a batch.
"""

from __future__ import annotations

import copy
import itertools
import re
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cartpend_ocp.scenario.errors import ScenarioError, in_file, key_path, read_yaml_mapping, show
from cartpend_ocp.scenario.loading import parse_scenario, prepare_file_data
from cartpend_ocp.scenario.names import safe_name
from cartpend_ocp.scenario.schema import Scenario

SCENARIO_SUFFIXES = (".yaml", ".yml")
_KEY = re.compile(r"^[A-Za-z_]\w*(?:\.\w+|\[\d+\])*$")
_PART = re.compile(r"(\w+)|\[(\d+)\]")


@dataclass(frozen=True)
class BatchRun:
    """One run of a batch: its directory name, resolved scenario and swept values."""

    name: str
    scenario: Scenario = field(repr=False)
    swept: dict[str, Any] = field(default_factory=dict)
    """dotted key -> value, in the sweep's key order (empty for an unswept file)"""
    source: Path | None = None


def collect_runs(paths: Iterable[str | Path]) -> list[BatchRun]:
    """The runs of scenario files and folders (each folder's ``*.yaml``/``*.yml``, sorted).

    Raises
    ------
    ScenarioError
        Every problem of every file at once, each line naming its file; also for two runs of
        the same name and for a folder without scenario files.
    """
    runs: list[BatchRun] = []
    problems: list[str] = []
    for file in _scenario_files(paths, problems):
        try:
            runs.extend(load_runs(file))
        except ScenarioError as err:
            problems.extend(in_file(file, line) for line in err.problems)
    problems.extend(_duplicate_names(runs))
    if problems:
        raise ScenarioError(problems)
    return runs


def load_runs(path: str | Path) -> list[BatchRun]:
    """The runs of one scenario file: one, or the grid of its ``sweep:`` section."""
    path = Path(path)
    data = read_yaml_mapping(path)
    sweep = data.pop("sweep", None)
    data = prepare_file_data(data, path)
    if sweep is None:
        return [BatchRun(safe_name(str(data["name"])), parse_scenario(data), {}, path)]
    return expand(data, sweep, source=path)


def expand(data: dict[str, Any], sweep: Any, source: Path | None = None) -> list[BatchRun]:
    """The grid of runs of a scenario mapping ``data`` and its ``sweep`` section."""
    keys = _sweep_keys(sweep)
    base_name = str(data.get("name", "scenario"))
    labels = _labels(keys)
    points = [dict(zip(keys, values, strict=True)) for values in itertools.product(*sweep.values())]
    runs, problems = [], []
    for point in points:
        name = run_name(base_name, {labels[k]: v for k, v in point.items()})
        applied = _apply(data, point, name)
        if source is not None:  # a swept warm-start path is relative to the file too
            applied = prepare_file_data(applied, source)
        try:
            runs.append(BatchRun(name, parse_scenario(applied), point, source))
        except ScenarioError as err:
            problems.append((name, point, err.problems))
    if problems:
        raise ScenarioError(_sweep_problems(problems, len(points), keys))
    return runs


def run_name(base: str, values: dict[str, Any]) -> str:
    """``<base>__<label>=<value>__...``, filesystem-safe."""
    parts = [safe_name(base)] + [f"{label}={_label_value(v)}" for label, v in values.items()]
    return safe_name("__".join(parts))


# --- the sweep section ---------------------------------------------------------------------------
def _sweep_keys(sweep: Any) -> list[str]:
    if not isinstance(sweep, dict) or not sweep:
        raise ScenarioError([f"sweep: expected a mapping of keys to lists, got {show(sweep)}"])
    problems = []
    for key, values in sweep.items():
        if not isinstance(key, str) or not _split(key):
            problems.append(f"sweep: {show(key)} is not a key path like model.pendulum_mass")
        elif _split(key)[0] == "name":
            problems.append("sweep.name: the name cannot be swept")
        elif not isinstance(values, list) or not values:
            problems.append(f"sweep.{key}: expected a non-empty list of values, got {show(values)}")
    if problems:
        raise ScenarioError(problems)
    return list(sweep)


def _split(key: str) -> list[str | int]:
    """``'obstacles.items[1].radius'`` -> ``['obstacles', 'items', 1, 'radius']``; [] if bad."""
    if not _KEY.match(key):
        return []
    return [int(i) if i else int(n) if n.isdigit() else n for n, i in _PART.findall(key)]


def _labels(keys: Sequence[str]) -> dict[str, str]:
    """Each key's short label: its last named part, or the whole path where those clash."""
    last = {k: next(str(p) for p in reversed(_split(k)) if isinstance(p, str)) for k in keys}
    counts = Counter(last.values())
    return {k: last[k] if counts[last[k]] == 1 else key_path(_split(k)) for k in keys}


def _label_value(value: Any) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return format(value, "g")
    if isinstance(value, int | str):
        return str(value)
    return show(value).replace(" ", "")


def _apply(data: dict[str, Any], point: dict[str, Any], name: str) -> dict[str, Any]:
    """A copy of ``data`` with the swept values set and the run's name."""
    out = copy.deepcopy(data)
    out["name"] = name
    for key, value in point.items():
        _set(out, _split(key), copy.deepcopy(value), key)
    return out


def _set(data: dict[str, Any], parts: list[str | int], value: Any, key: str) -> None:
    node: Any = data
    for depth, part in enumerate(parts[:-1]):
        child = _child(node, part, key_path(parts[: depth + 1]))
        if child is None:
            child = node[part] = {}
        node = child
    _child(node, parts[-1], key)  # refuses a missing list entry or a non-mapping
    node[parts[-1]] = value


def _child(node: Any, part: str | int, where: str) -> Any:
    if isinstance(part, int):
        if not isinstance(node, list) or not -len(node) <= part < len(node):
            count = len(node) if isinstance(node, list) else 0
            raise ScenarioError([f"sweep.{where}: no such list entry (there are {count})"])
        return node[part]
    if not isinstance(node, dict):
        raise ScenarioError([f"sweep.{where}: cannot set a key inside {show(node)}"])
    return node.get(part)


# --- reporting -----------------------------------------------------------------------------------
def _sweep_problems(
    failures: list[tuple[str, dict[str, Any], list[str]]], total: int, keys: list[str]
) -> list[str]:
    """Problems common to every grid point once; the others with the point's values."""
    counts = Counter(line for _, _, lines in failures for line in dict.fromkeys(lines))
    common = [line for line, n in counts.items() if n == total]
    out = [_swept_key_line(line, keys) for line in common]
    for _, point, lines in failures:
        where = ", ".join(f"{k}={_label_value(v)}" for k, v in point.items())
        out.extend(f"sweep ({where}): {line}" for line in lines if line not in common)
    return out


def _swept_key_line(line: str, keys: list[str]) -> str:
    for key in keys:
        if line.startswith(f"{key_path(_split(key))}: unknown key"):
            return f"sweep.{line}"
    return line


def _scenario_files(paths: Iterable[str | Path], problems: list[str]) -> list[Path]:
    files = []
    for path in map(Path, paths):
        if path.is_dir():
            try:
                found = sorted(p for p in path.iterdir() if p.suffix in SCENARIO_SUFFIXES)
            except OSError as err:
                problems.append(f"{path}: cannot be read ({err.strerror or err})")
                continue
            if not found:
                problems.append(f"{path}: no scenario files (*.yaml, *.yml) in this folder")
            files.extend(found)
        else:
            files.append(path)
    return files


def _duplicate_names(runs: list[BatchRun]) -> list[str]:
    sources: dict[str, list[str]] = {}
    for run in runs:
        sources.setdefault(run.name, []).append(str(run.source))
    return [
        f"{' and '.join(dict.fromkeys(files))}: two runs named {name!r} (give each file a name:)"
        for name, files in sources.items()
        if len(files) > 1
    ]
