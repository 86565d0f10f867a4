"""Problems with input, one line each: YAML reading and pydantic errors explained.

Every line names the key's path and what was wrong (``model.rod_lenght: unknown key (did you
mean rod_length?)``); :class:`ScenarioError` carries them all at once.
"""

from __future__ import annotations

import difflib
import re
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ValidationError

from cartpend_ocp.physics.files import MEBIBYTE, read_limited

MAX_SCENARIO_BYTES = MEBIBYTE
"""Largest scenario file read: a scenario is a few kilobytes, a sweep rarely 100 KB; parsing
50 MB of YAML took a minute and a gigabyte."""
MAX_DEPTH = 50
"""Deepest nesting of lists and mappings in a scenario file (a scenario needs 6)."""


class ScenarioError(ValueError):
    """Bad scenario input; ``problems`` holds one line per problem."""

    def __init__(self, problems: list[str]) -> None:
        self.problems = problems
        super().__init__("\n".join(problems))


def in_file(path: Path, line: str) -> str:
    """``line`` prefixed with the file it is about, unless it names it already."""
    return line if line.startswith(str(path)) else f"{path}: {line}"


def read_yaml_mapping(path: Path) -> dict[str, Any]:
    """The YAML mapping in ``path``; duplicate keys are refused.

    A file larger than :data:`MAX_SCENARIO_BYTES` is refused before it is parsed, one nested
    deeper than :data:`MAX_DEPTH` while it is parsed.

    Raises
    ------
    ScenarioError
        One line: the file is missing, unreadable, too large, not YAML, or not a mapping.
    """
    try:
        text = read_limited(path, MAX_SCENARIO_BYTES, "scenario file")
    except FileNotFoundError:
        raise ScenarioError([f"{path}: no such file"]) from None
    except IsADirectoryError:
        raise ScenarioError([f"{path}: is a directory, not a scenario file"]) from None
    except (OSError, UnicodeDecodeError) as err:
        reason = getattr(err, "strerror", None) or "not a text file"
        raise ScenarioError([f"{path}: cannot be read ({reason})"]) from None
    except ValueError as err:  # too large
        raise ScenarioError([str(err)]) from None
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as err:
        raise ScenarioError([f"{path}: {_yaml_reason(err)}"]) from None
    if data is None:
        raise ScenarioError([f"{path}: is empty"])
    if not isinstance(data, dict):
        raise ScenarioError([f"{path}: must be a mapping of keys (model, limits, task, ...)"])
    return data


class _UniqueKeyLoader(yaml.SafeLoader):
    """A safe loader that refuses a key given twice in one mapping, or nesting too deep.

    Deeper than :data:`MAX_DEPTH` would, further on, exhaust Python's stack.
    """

    depth = 0

    def compose_node(self, parent: yaml.Node | None, index: Any) -> yaml.Node:
        self.depth += 1
        try:
            if self.depth > MAX_DEPTH:
                mark = self.peek_event().start_mark
                raise _TooDeep(None, None, f"nested more than {MAX_DEPTH} deep", mark)
            return super().compose_node(parent, index)
        finally:
            self.depth -= 1

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r}", key_node.start_mark
                )
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


class _TooDeep(yaml.composer.ComposerError):
    """Lists and mappings nested deeper than :data:`MAX_DEPTH`."""


def _yaml_reason(err: yaml.YAMLError) -> str:
    mark = getattr(err, "problem_mark", None)
    where = f"line {mark.line + 1}: " if mark is not None else ""
    reason = getattr(err, "problem", None) or "not valid YAML"
    return f"{where}{reason}" + ("" if isinstance(err, _TooDeep) else " (not valid YAML)")


def explain(err: ValidationError, root: type[BaseModel]) -> list[str]:
    """One line per problem of ``err``, raised while validating against ``root``."""
    lines = []
    for problem in err.errors(include_url=False):
        loc = list(problem["loc"])
        if not loc:  # a whole-model check: its message names its own keys
            lines.extend(_reason(problem, loc, root).split("; "))
            continue
        reason = _reason(problem, loc, root)
        lines.extend(f"{key_path(loc)}: {part}" for part in reason.split("; "))
    return lines


def key_path(loc: list[Any] | tuple[Any, ...]) -> str:
    """``('obstacles', 'items', 0, 'box')`` -> ``obstacles.items[0].box``.

    A key with characters that are not printable (terminal escapes) is shown quoted, escaped.
    """
    text = ""
    for part in loc:
        if isinstance(part, int):
            text += f"[{part}]"
        else:
            shown = str(part) if str(part).isprintable() else repr(str(part))
            text += f".{shown}" if text else shown
    return text


_TYPE_NAMES = {
    "float_type": "a number",
    "float_parsing": "a number",
    "int_type": "a whole number",
    "int_parsing": "a whole number",
    "int_from_float": "a whole number",
    "string_type": "text",
    "dict_type": "a mapping of keys",
    "model_type": "a mapping of keys",
    "model_attributes_type": "a mapping of keys",
    "bool_type": "true or false",
    "tuple_type": "a list",
    "list_type": "a list",
}

_BOUNDS = {
    "greater_than": ">",
    "greater_than_equal": ">=",
    "less_than": "<",
    "less_than_equal": "<=",
}


def _reason(problem: dict[str, Any], loc: list[Any], root: type[BaseModel]) -> str:
    kind, ctx, value = problem["type"], problem.get("ctx") or {}, problem.get("input")
    if kind == "extra_forbidden":
        return "unknown key" + _suggest(loc, root)
    if kind == "missing":
        return "required key is missing"
    if kind in _TYPE_NAMES:
        return f"expected {_TYPE_NAMES[kind]}, got {show(value)}" + number_hint(value)
    if kind in _BOUNDS:
        bound = next(iter(ctx.values()))
        return f"must be {_BOUNDS[kind]} {bound:g}, got {show(value)}"
    if kind == "finite_number":
        return f"must be a finite number, got {show(value)}"
    if kind == "literal_error":
        return f"must be {ctx.get('expected')}, got {show(value)}"
    if kind == "string_too_short":
        return "must not be empty"
    message = problem["msg"]
    return message.removeprefix("Value error, ").removeprefix("Assertion failed, ")


_TEXT_NUMBER = re.compile(r"([-+]?)(\d*)(?:\.(\d*))?[eE]([-+]?)(\d+)")


def number_hint(value: Any) -> str:
    """`` (YAML reads 1e-6 as text: write 1.0e-6)`` for a number YAML 1.1 took for text.

    YAML 1.1 (PyYAML) reads a number in exponent form only with a dot and a signed exponent.
    """
    match = _TEXT_NUMBER.fullmatch(value.strip()) if isinstance(value, str) else None
    if match is None or not (match[2] or match[3]):
        return ""
    sign, whole, fraction, exponent_sign, exponent = match.groups()
    written = f"{sign}{whole or '0'}.{fraction or '0'}e{exponent_sign or '+'}{exponent}"
    return f" (YAML reads {value.strip()} as text: write {written})"


def show(value: Any) -> str:
    """A value as the user wrote it in YAML, shortened."""
    text = yaml.safe_dump(value, default_flow_style=True, width=10_000).strip()
    text = text.removesuffix("...").strip()
    if isinstance(value, str):
        text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _suggest(loc: list[Any], root: type[BaseModel]) -> str:
    """`` (did you mean KEY?)`` for a misspelt key, from the schema's field names."""
    model: type[BaseModel] | None = root
    for part in loc[:-1]:
        if model is None or isinstance(part, int):
            continue
        field = model.model_fields.get(part)
        model = _submodel(field.annotation) if field is not None else None
    if model is None:
        return ""
    close = difflib.get_close_matches(str(loc[-1]), list(model.model_fields), n=1, cutoff=0.6)
    return f" (did you mean {close[0]}?)" if close else ""


def _submodel(annotation: Any) -> type[BaseModel] | None:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in getattr(annotation, "__args__", ()):
        found = _submodel(arg)
        if found is not None:
            return found
    return None
