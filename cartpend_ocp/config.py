"""Scenario files: one typed, documented schema for the YAML of ``CONTRACT.md`` §2.

:func:`load_scenario` reads a file, :func:`parse_scenario` a mapping; both return a frozen
:class:`Scenario` with every default filled in, or raise :class:`ScenarioError` listing every
problem at once, one line each, naming the key's path (``model.rod_lenght: unknown key (did you
mean rod_length?)``).
"""

from __future__ import annotations

import difflib
import math
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from cartpend_ocp.model import STATE_NAMES, CartPendulum, Friction
from cartpend_ocp.obstacles import Box, Circle, Obstacle

PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegativeFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]


class ScenarioError(ValueError):
    """Bad scenario input; ``problems`` holds one line per problem."""

    def __init__(self, problems: list[str]):
        self.problems = problems
        super().__init__("\n".join(problems))


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=False)


# --- model ------------------------------------------------------------------------------------
class FrictionConfig(_Strict):
    """Friction coefficients (all default 0) and the Coulomb smoothing ``eps``."""

    cart_viscous: NonNegativeFloat = 0.0
    """b_cv [N s/m]"""
    cart_coulomb: NonNegativeFloat = 0.0
    """b_cc [N]"""
    pendulum_viscous: NonNegativeFloat = 0.0
    """b_pv [N m s]"""
    pendulum_coulomb: NonNegativeFloat = 0.0
    """b_pc [N m]"""
    smoothing: PositiveFloat = 0.01
    """eps [m/s or rad/s] of ``tanh(v / eps)``"""


class ModelConfig(_Strict):
    """Physical parameters of the rig."""

    cart_mass: PositiveFloat
    """M [kg]"""
    pendulum_mass: PositiveFloat
    """m [kg]"""
    rod_length: PositiveFloat
    """l [m], pivot to the bob's centre"""
    gravity: PositiveFloat = 9.81
    """g [m/s^2]"""
    pulley_radius: PositiveFloat = 0.028
    """r [m]; motor torque = F r"""
    friction: FrictionConfig = FrictionConfig()

    def to_model(self) -> CartPendulum:
        """The :class:`~cartpend_ocp.model.CartPendulum` these numbers describe."""
        return CartPendulum(
            cart_mass=self.cart_mass,
            pendulum_mass=self.pendulum_mass,
            rod_length=self.rod_length,
            gravity=self.gravity,
            pulley_radius=self.pulley_radius,
            friction=Friction(**self.friction.model_dump()),
        )


# --- limits and task --------------------------------------------------------------------------
class LimitsConfig(_Strict):
    """Rail bounds on the cart centre [m] and the force limit ``|F| <= force`` [N]."""

    rail: tuple[FiniteFloat, FiniteFloat]
    force: PositiveFloat

    @field_validator("rail")
    @classmethod
    def _ordered(cls, rail: tuple[float, float]) -> tuple[float, float]:
        if rail[0] >= rail[1]:
            raise ValueError(f"min {rail[0]:g} must be below max {rail[1]:g}")
        return rail


class StateConfig(_Strict):
    """A boundary state; a component set to ``null`` is left free."""

    x: FiniteFloat | None = 0.0
    theta: FiniteFloat | None = math.pi
    dx: FiniteFloat | None = 0.0
    dtheta: FiniteFloat | None = 0.0

    def values(self) -> tuple[float | None, ...]:
        """Components in state order (None = free)."""
        return tuple(getattr(self, name) for name in STATE_NAMES)


class DurationConfig(_Strict):
    """Free final time in ``[min, max]`` [s]."""

    min: PositiveFloat = 0.5
    max: PositiveFloat = 6.0

    @model_validator(mode="after")
    def _ordered(self) -> DurationConfig:
        if self.min > self.max:
            raise ValueError(f"min {self.min:g} must not exceed max {self.max:g}")
        return self

    @property
    def fixed(self) -> bool:
        """True when the final time is fixed (``min == max``)."""
        return self.min == self.max


class TaskConfig(_Strict):
    """Start and goal states and the duration bounds."""

    start: StateConfig
    goal: StateConfig
    duration: DurationConfig = DurationConfig()

    @field_validator("duration", mode="before")
    @classmethod
    def _number_fixes_it(cls, value: Any) -> Any:
        if isinstance(value, int | float) and not isinstance(value, bool):
            return {"min": value, "max": value}
        return value

    @field_validator("start")
    @classmethod
    def _start_fixed(cls, start: StateConfig) -> StateConfig:
        if any(v is None for v in start.values()):
            raise ValueError("every component of the start state must be given")
        return start


# --- obstacles --------------------------------------------------------------------------------
class BoxShape(_Strict):
    """``x: [min, max]``, ``y: [min, max]`` [m]."""

    x: tuple[FiniteFloat, FiniteFloat]
    y: tuple[FiniteFloat, FiniteFloat]

    @field_validator("x", "y")
    @classmethod
    def _ordered(cls, span: tuple[float, float]) -> tuple[float, float]:
        if span[0] >= span[1]:
            raise ValueError(f"min {span[0]:g} must be below max {span[1]:g}")
        return span


class CircleShape(_Strict):
    """``center: [x, y]`` [m] and ``radius`` [m]."""

    center: tuple[FiniteFloat, FiniteFloat]
    radius: PositiveFloat


class ObstacleItem(_Strict):
    """One obstacle: exactly one of ``box`` or ``circle``, and an optional ``name``."""

    box: BoxShape | None = None
    circle: CircleShape | None = None
    name: str | None = None

    @model_validator(mode="after")
    def _one_shape(self) -> ObstacleItem:
        if (self.box is None) == (self.circle is None):
            raise ValueError("needs exactly one shape: 'box' or 'circle'")
        return self

    def to_obstacle(self, index: int) -> Obstacle:
        """The geometric obstacle, named ``obstacle <index+1>`` unless named."""
        name = self.name or f"obstacle {index + 1}"
        if self.box is not None:
            return Box(x=self.box.x, y=self.box.y, name=name)
        return Circle(center=self.circle.center, radius=self.circle.radius, name=name)


class ObstaclesConfig(_Strict):
    """The obstacles and the least rod clearance [m]."""

    clearance: NonNegativeFloat = 0.02
    items: tuple[ObstacleItem, ...] = ()

    def shapes(self) -> tuple[Obstacle, ...]:
        """The geometric obstacles in file order."""
        return tuple(item.to_obstacle(i) for i, item in enumerate(self.items))


# --- analytic, ocp, solver --------------------------------------------------------------------
class AnalyticConfig(_Strict):
    """The seed's three-phase trajectory; ``target_angle`` null: chosen from the obstacles."""

    target_angle: FiniteFloat | None = None


class ObjectiveConfig(_Strict):
    """Weights of ``integral F^2 dt`` [1/(N^2 s)] and of the final time ``T`` [1/s]."""

    effort: NonNegativeFloat = 1.0
    time: NonNegativeFloat = 1.0


class OcpConfig(_Strict):
    """Transcription settings."""

    intervals: Annotated[int, Field(ge=2, le=5000)] = 100
    degree: Annotated[int, Field(ge=1, le=9)] = 3
    collocation: Literal["radau", "legendre"] = "radau"
    objective: ObjectiveConfig = ObjectiveConfig()
    warm_start: str = "analytic"
    """``analytic``, ``linear``, or the path of a ``trajectory.csv``"""


class SolverConfig(_Strict):
    """Ipopt settings; ``ipopt`` holds further options passed through."""

    max_iter: Annotated[int, Field(ge=1)] = 3000
    tol: PositiveFloat = 1.0e-8
    ipopt: dict[str, Any] = Field(default_factory=dict)


# --- the scenario -----------------------------------------------------------------------------
class Scenario(_Strict):
    """A whole scenario file, resolved: every default filled in."""

    name: str = "scenario"
    model: ModelConfig
    limits: LimitsConfig
    task: TaskConfig
    obstacles: ObstaclesConfig = ObstaclesConfig()
    analytic: AnalyticConfig = AnalyticConfig()
    ocp: OcpConfig = OcpConfig()
    solver: SolverConfig = SolverConfig()

    @model_validator(mode="after")
    def _physical(self) -> Scenario:
        problems = list(_boundary_problems(self))
        if problems:
            raise ValueError("; ".join(problems))
        return self

    def to_dict(self) -> dict[str, Any]:
        """Plain mapping for ``config.yaml`` (re-parsing it gives the same scenario)."""
        return self.model_dump(mode="json", exclude_none=False)

    def to_yaml(self) -> str:
        """The resolved scenario as YAML text."""
        return yaml.safe_dump(self.to_dict(), sort_keys=False)


def _boundary_problems(scenario: Scenario):
    """Start and goal inside the rail and outside the obstacles."""
    rail = scenario.limits.rail
    model = scenario.model.to_model()
    for which in ("start", "goal"):
        state = getattr(scenario.task, which)
        if state.x is not None and not rail[0] <= state.x <= rail[1]:
            yield f"task.{which}.x: {state.x:g} lies outside the rail [{rail[0]:g}, {rail[1]:g}]"
        if state.x is None or state.theta is None:
            continue
        from cartpend_ocp.obstacles import rod_distance

        for obstacle in scenario.obstacles.shapes():
            d = float(rod_distance(obstacle, model.rod_length, [[state.x, state.theta, 0, 0]])[0])
            if d < scenario.obstacles.clearance:
                yield (
                    f"task.{which}: the rod is {d * 1000:.1f} mm from {obstacle.name} "
                    f"({obstacle.describe()}), less than the clearance "
                    f"{scenario.obstacles.clearance * 1000:g} mm"
                )


# --- loading ----------------------------------------------------------------------------------
def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file; the name defaults to the file's stem.

    Raises
    ------
    ScenarioError
        With one line per problem: missing or unreadable file, bad YAML, bad keys or values.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ScenarioError([f"{path}: no such file"]) from None
    except OSError as err:
        raise ScenarioError([f"{path}: cannot be read ({err.strerror})"]) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f"line {mark.line + 1}: " if mark is not None else ""
        reason = getattr(err, "problem", None) or "not valid YAML"
        raise ScenarioError([f"{path}: {where}{reason}"]) from None
    if not isinstance(data, dict):
        raise ScenarioError([f"{path}: must be a mapping of keys (model, limits, task, ...)"])
    data.setdefault("name", path.stem)
    return parse_scenario(data)


def parse_scenario(data: dict[str, Any]) -> Scenario:
    """Validate a mapping against the schema; raises :class:`ScenarioError`."""
    try:
        return Scenario.model_validate(data)
    except ValidationError as err:
        raise ScenarioError(_explain(err)) from None


def _explain(err: ValidationError) -> list[str]:
    lines = []
    for problem in err.errors(include_url=False):
        loc = [str(p) for p in problem["loc"]]
        if not loc:  # a whole-scenario check: its message names its own keys
            lines.extend(_reason(problem, loc).split("; "))
            continue
        lines.append(f"{'.'.join(loc)}: {_reason(problem, loc)}")
    return list(dict.fromkeys(lines))


def _reason(problem: dict[str, Any], loc: list[str]) -> str:
    kind = problem["type"]
    if kind == "extra_forbidden":
        return "unknown key" + _suggest(loc)
    if kind == "missing":
        return "required key is missing"
    message = problem["msg"]
    return message.removeprefix("Value error, ").removeprefix("Assertion failed, ")


def _suggest(loc: list[str]) -> str:
    """`` (did you mean KEY?)`` for a misspelt key, from the schema's field names."""
    model: type[BaseModel] | None = Scenario
    for part in loc[:-1]:
        if model is None or part.isdigit():
            continue
        field = model.model_fields.get(part)
        model = _submodel(field.annotation) if field is not None else None
    if model is None:
        return ""
    close = difflib.get_close_matches(loc[-1], list(model.model_fields), n=1, cutoff=0.6)
    return f" (did you mean {close[0]}?)" if close else ""


def _submodel(annotation: Any) -> type[BaseModel] | None:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in getattr(annotation, "__args__", ()):
        found = _submodel(arg)
        if found is not None:
            return found
    return None
