"""The numbers a rig's owner varies, by name: read them from a scenario, change them in one.

A knob is one number of a scenario under a short dotted key: the model's masses, rod length
and friction values (``model.pendulum_mass``, ``model.friction.cart_coulomb``), the force
limit and each end of the rail (``limits.force``, ``limits.rail.left``), the clearance
(``obstacles.clearance``) and each obstacle's position and size, numbered from 1 as the
diagnosis names them (``obstacles.2.x``, ``obstacles.2.y`` the centre; ``obstacles.1.width``
and ``.height`` of a box, ``obstacles.2.radius`` of a circle). :func:`knobs_of` lists the
knobs of a scenario with a range around its values for a slider; :func:`changed` makes the
scenario with some knobs set, validated like a file (bad numbers are refused with one line
per problem, naming the key).

Only numbers change: the obstacles' number and kinds, the mesh and the solver options stay,
so every scenario made here has the structure of the one it came from and re-plans on the
solvers already built for it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from cartpend_ocp.scenario.errors import ScenarioError
from cartpend_ocp.scenario.loading import parse_scenario
from cartpend_ocp.scenario.schema import Scenario

FRICTION_SPANS = {
    "cart_viscous": ("cart viscous friction", "N s/m", 5.0),
    "cart_coulomb": ("cart Coulomb friction", "N", 2.0),
    "pendulum_viscous": ("pendulum viscous friction", "N m s", 0.01),
    "pendulum_coulomb": ("pendulum Coulomb friction", "N m", 0.01),
}
"""Each friction value's label, unit and the top of its slider when the scenario has none."""
RAIL_REACH = 0.5
"""How far [m] a rail end's slider reaches beyond the scenario's end."""
OBSTACLE_REACH = 0.3
"""How far [m] an obstacle's centre slider reaches from the scenario's centre."""
STEPS = 200
"""Slider steps across a knob's range."""


@dataclass(frozen=True)
class Knob:
    """One number of a scenario that a slider sets.

    Attributes
    ----------
    key : the dotted key (module docstring).
    label : what it is, in words.
    unit : its SI unit.
    value : its value in the scenario it was read from.
    low, high : the slider's range (values of ``changed`` outside it are still accepted).
    step : the slider's step.
    """

    key: str
    label: str
    unit: str
    value: float
    low: float
    high: float
    step: float


def knobs_of(scenario: Scenario) -> tuple[Knob, ...]:
    """Every knob of ``scenario``, with a slider range around its value."""
    model, limits = scenario.model, scenario.limits
    found = [
        _knob("model.cart_mass", "cart mass", "kg", model.cart_mass, 0.2, 3.0),
        _knob("model.pendulum_mass", "pendulum mass", "kg", model.pendulum_mass, 0.2, 3.0),
        _knob("model.rod_length", "rod length", "m", model.rod_length, 0.5, 1.5),
    ]
    for name, (label, unit, top) in FRICTION_SPANS.items():
        value = getattr(model.friction, name)
        found.append(_span(f"model.friction.{name}", label, unit, value, 0.0, max(top, 2 * value)))
    found.append(_knob("limits.force", "force limit", "N", limits.force, 0.2, 2.0))
    found += _rail_knobs(scenario)
    clearance = scenario.obstacles.clearance
    if scenario.obstacles.items:
        found.append(_span("obstacles.clearance", "clearance", "m", clearance, 0.0, 0.1))
    for number, item in enumerate(scenario.obstacles.items, start=1):
        found += _obstacle_knobs(number, item.box, item.circle)
    return tuple(found)


def value_of(scenario: Scenario, key: str) -> float:
    """The value of the knob ``key`` in ``scenario``.

    Raises
    ------
    KeyError
        For a key that names no knob of ``scenario``.
    """
    for knob in knobs_of(scenario):
        if knob.key == key:
            return knob.value
    raise KeyError(f"{key}: not a knob of {scenario.name} ({', '.join(keys_of(scenario))})")


def keys_of(scenario: Scenario) -> tuple[str, ...]:
    """The keys of :func:`knobs_of`, in order."""
    return tuple(knob.key for knob in knobs_of(scenario))


def changed(scenario: Scenario, changes: Mapping[str, float]) -> Scenario:
    """``scenario`` with the knobs of ``changes`` set, validated as a scenario file is.

    Raises
    ------
    ScenarioError
        One line per problem: a key that is no knob, a value that is not a finite number, or
        a scenario the schema refuses (a mass of 0, the start outside the rail, an obstacle
        over the goal...), naming the key.
    """
    known = set(keys_of(scenario))
    problems = [f"{key}: not a knob of this scenario" for key in changes if key not in known]
    problems += [f"{key}: {value!r} is not a number" for key, value in changes.items()
                 if not _is_number(value)]  # fmt: skip
    if problems:
        raise ScenarioError(problems)
    data = scenario.to_dict()
    for key, value in changes.items():
        _set(data, key, float(value))
    return parse_scenario(data)


# --- helpers -----------------------------------------------------------------------------------
def _knob(key: str, label: str, unit: str, value: float, low: float, high: float) -> Knob:
    """A knob from ``low`` to ``high`` times its value."""
    return _span(key, label, unit, value, low * value, high * value)


def _span(key: str, label: str, unit: str, value: float, low: float, high: float) -> Knob:
    """A knob from ``low`` to ``high`` (widened to hold ``value``), on a round step."""
    step = _round_step((max(high, value) - min(low, value)) / STEPS)
    low = math.floor(min(low, value) / step + 1e-9) * step
    high = math.ceil(max(high, value) / step - 1e-9) * step
    return Knob(key, label, unit, float(value), round(low, 12), round(high, 12), step)


def _round_step(step: float) -> float:
    """The largest of 1, 2, 5 times a power of ten not above ``step`` (1e-6 for nothing)."""
    if step <= 0:
        return 1e-6
    power = 10.0 ** math.floor(math.log10(step))
    return next(m * power for m in (5, 2, 1) if m * power <= step * (1 + 1e-9))


def _rail_knobs(scenario: Scenario) -> list[Knob]:
    """The rail's ends, each up to the nearer of start and goal (the rail must hold both)."""
    left, right = scenario.limits.rail
    xs = (scenario.task.start.x, scenario.task.goal.x)
    inner_left = min(x for x in xs if x is not None)
    inner_right = max(x for x in xs if x is not None)
    return [
        _span("limits.rail.left", "rail's left end", "m", left, left - RAIL_REACH, inner_left),
        _span("limits.rail.right", "rail's right end", "m", right, inner_right, right + RAIL_REACH),
    ]


def _obstacle_knobs(number: int, box: Any, circle: Any) -> list[Knob]:
    """Centre and size of obstacle ``number``: width and height of a box, radius of a circle."""
    key = f"obstacles.{number}"
    if box is not None:
        (x0, x1), (y0, y1) = box.x, box.y
        cx, cy, width, height = (x0 + x1) / 2, (y0 + y1) / 2, x1 - x0, y1 - y0
        sizes = [
            _span(f"{key}.width", f"obstacle {number}'s width", "m", width, 0.01, 2 * width),
            _span(f"{key}.height", f"obstacle {number}'s height", "m", height, 0.01, 2 * height),
        ]
    else:
        (cx, cy), radius = circle.center, circle.radius
        sizes = [_span(f"{key}.radius", f"obstacle {number}'s radius", "m", radius, 0.01,
                       max(2 * radius, 0.1))]  # fmt: skip
    reach = OBSTACLE_REACH
    return [
        _span(f"{key}.x", f"obstacle {number}'s centre x", "m", cx, cx - reach, cx + reach),
        _span(f"{key}.y", f"obstacle {number}'s centre y", "m", cy, cy - reach, cy + reach),
        *sizes,
    ]


def _is_number(value: Any) -> bool:
    """A finite int or float (not a bool)."""
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _set(data: dict[str, Any], key: str, value: float) -> None:
    """Set the knob ``key`` in the plain mapping ``data`` of a scenario."""
    if key.startswith("limits.rail."):
        rail = list(data["limits"]["rail"])
        rail[0 if key.endswith("left") else 1] = value
        data["limits"]["rail"] = rail
    elif key.startswith("obstacles.") and key != "obstacles.clearance":
        _, number, what = key.split(".")
        _set_obstacle(data["obstacles"]["items"][int(number) - 1], what, value)
    else:
        *path, last = key.split(".")
        section = data
        for part in path:
            section = section[part]
        section[last] = value


def _set_obstacle(item: dict[str, Any], what: str, value: float) -> None:
    """Move (``x``, ``y``: the centre) or resize (``width``, ``height``, ``radius``) an item."""
    if item.get("circle") is not None:
        circle = item["circle"]
        if what == "radius":
            circle["radius"] = value
        else:
            centre = list(circle["center"])
            centre["xy".index(what)] = value
            circle["center"] = centre
        return
    box = item["box"]
    axis = {"x": "x", "width": "x", "y": "y", "height": "y"}[what]
    low, high = box[axis]
    middle, half = (low + high) / 2, (high - low) / 2
    if what in ("x", "y"):
        middle = value
    else:
        half = value / 2
    box[axis] = [middle - half, middle + half]
