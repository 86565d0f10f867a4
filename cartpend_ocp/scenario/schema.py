"""The scenario schema: one typed, documented section per part of a scenario file.

Every section is a frozen pydantic model with a docstring per field and its default; a
:class:`Scenario` is a whole file resolved. Reading files and mappings into it is
:mod:`cartpend_ocp.scenario.loading`; the keys and defaults are listed in ``docs/scenario.md``.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Annotated, Any, Literal

import yaml
from pydantic import (
    Field,
    PlainSerializer,
    PlainValidator,
    SerializerFunctionWrapHandler,
    StrictBool,
    ValidationInfo,
    field_validator,
    model_serializer,
    model_validator,
)

from cartpend_ocp.physics.model import STATE_NAMES, CartPendulum, Friction
from cartpend_ocp.physics.obstacles import Box, Circle, Obstacle, rod_distance
from cartpend_ocp.scenario.errors import show
from cartpend_ocp.scenario.names import reserved
from cartpend_ocp.scenario.options import option_problems
from cartpend_ocp.scenario.tracking import PlantConfig, TrackingConfig, plant_problems
from cartpend_ocp.scenario.types import (
    FiniteFloat,
    Length,
    Mass,
    NonNegativeFloat,
    Pair,
    PositiveFloat,
    Strict,
    sane,
)

YAML_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
"""libyaml's safe dumper where PyYAML was built with it (the same text, faster), else PyYAML's
own."""
GUESS_NAMES = ("analytic", "pumping", "linear")
"""The named warm starts; any other ``ocp.warm_start`` is the path of a ``trajectory.csv``."""
MIN_INTERVALS = 4
"""Fewest mesh intervals: with 3 and a fixed final time (2 and a free one) the boundary
conditions and the collocation equations outnumber the NLP's variables."""
MAX_COLLOCATION_POINTS = 10_000
"""Cap on ``ocp.intervals * ocp.degree``: the NLP's size and solve time grow with it (2000 x 3
without obstacles already takes several seconds; the shipped scenarios use at most 400)."""


# --- model ------------------------------------------------------------------------------------
class FrictionConfig(Strict):
    """Friction coefficients (all default 0) and the Coulomb smoothing ``eps``."""

    cart_viscous: NonNegativeFloat = 0.0
    """b_cv [N s/m]"""
    cart_coulomb: NonNegativeFloat = 0.0
    """b_cc [N]"""
    pendulum_viscous: NonNegativeFloat = 0.0
    """b_pv [N m s]"""
    pendulum_coulomb: NonNegativeFloat = 0.0
    """b_pc [N m]"""
    smoothing: Annotated[PositiveFloat, sane(1e-4, 10.0, "m/s or rad/s")] = 0.01
    """eps [m/s or rad/s] of ``tanh(v / eps)``"""

    @property
    def coulomb(self) -> bool:
        """True when either joint has Coulomb friction."""
        return self.cart_coulomb > 0.0 or self.pendulum_coulomb > 0.0


class ModelConfig(Strict):
    """Physical parameters of the rig."""

    cart_mass: Mass
    """M [kg]"""
    pendulum_mass: Mass
    """m [kg]"""
    rod_length: Length
    """l [m], pivot to the bob's centre"""
    gravity: Annotated[PositiveFloat, sane(1e-3, 1e3, "m/s^2")] = 9.81
    """g [m/s^2]"""
    pulley_radius: Length = 0.028
    """r [m]; motor torque = F r"""
    friction: FrictionConfig = FrictionConfig()

    def to_model(self) -> CartPendulum:
        """The :class:`~cartpend_ocp.physics.model.CartPendulum` these numbers describe."""
        return CartPendulum(
            cart_mass=self.cart_mass,
            pendulum_mass=self.pendulum_mass,
            rod_length=self.rod_length,
            gravity=self.gravity,
            pulley_radius=self.pulley_radius,
            friction=Friction(**self.friction.model_dump()),
        )


# --- limits and task --------------------------------------------------------------------------
class LimitsConfig(Strict):
    """Rail bounds on the cart centre [m] and the force limit ``|F| <= force`` [N]."""

    rail: Pair
    force: PositiveFloat

    @field_validator("rail")
    @classmethod
    def _ordered(cls, rail: tuple[float, float]) -> tuple[float, float]:
        if rail[0] >= rail[1]:
            raise ValueError(f"min {rail[0]:g} must be below max {rail[1]:g}")
        return rail


class StateConfig(Strict):
    """A boundary state; a component set to ``null`` is left free."""

    x: FiniteFloat | None = 0.0
    theta: FiniteFloat | None = math.pi
    dx: FiniteFloat | None = 0.0
    dtheta: FiniteFloat | None = 0.0

    def values(self) -> tuple[float | None, ...]:
        """Components in state order (None = free)."""
        return tuple(getattr(self, name) for name in STATE_NAMES)


class DurationConfig(Strict):
    """Free final time in ``[min, max]`` [s]."""

    min: Annotated[PositiveFloat, sane(1e-3, 1e4, "s")] = 0.5
    max: Annotated[PositiveFloat, sane(1e-3, 1e4, "s")] = 6.0

    @model_validator(mode="after")
    def _ordered(self) -> DurationConfig:
        if self.min > self.max:
            raise ValueError(f"min {self.min:g} must not exceed max {self.max:g}")
        return self

    @property
    def fixed(self) -> bool:
        """True when the final time is fixed (``min == max``)."""
        return self.min == self.max


class TaskConfig(Strict):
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
class BoxShape(Strict):
    """``x: [min, max]``, ``y: [min, max]`` [m]."""

    x: Pair
    y: Pair

    @field_validator("x", "y")
    @classmethod
    def _ordered(cls, span: tuple[float, float]) -> tuple[float, float]:
        if span[0] >= span[1]:
            raise ValueError(f"min {span[0]:g} must be below max {span[1]:g}")
        return span


class CircleShape(Strict):
    """``center: [x, y]`` [m] and ``radius`` [m]."""

    center: Pair
    radius: PositiveFloat


class ObstacleItem(Strict):
    """One obstacle: exactly one of ``box`` or ``circle``, and an optional ``name``."""

    box: BoxShape | None = None
    circle: CircleShape | None = None
    name: str | None = None

    @field_validator("name")
    @classmethod
    def _printable(cls, name: str | None) -> str | None:
        if name is not None and not name.isprintable():
            raise ValueError(f"must be printable text (no control characters), got {show(name)}")
        return name

    @model_serializer(mode="wrap")
    def _given_keys(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        """Only the keys given: no ``box: null`` for a circle, no ``name: null``."""
        return {key: value for key, value in handler(self).items() if value is not None}

    @model_validator(mode="after")
    def _one_shape(self) -> ObstacleItem:
        if self.box is not None and self.circle is not None:
            raise ValueError("has both 'box' and 'circle' (one shape per item)")
        if self.box is None and self.circle is None:
            raise ValueError("needs exactly one shape: 'box' or 'circle'")
        return self

    def to_obstacle(self, index: int) -> Obstacle:
        """The geometric obstacle, named ``obstacle <index+1>`` unless named."""
        name = self.name or f"obstacle {index + 1}"
        if self.box is not None:
            return Box(x=self.box.x, y=self.box.y, name=name)
        return Circle(center=self.circle.center, radius=self.circle.radius, name=name)


class ObstaclesConfig(Strict):
    """The obstacles and the least rod clearance [m]."""

    clearance: NonNegativeFloat = 0.02
    items: tuple[ObstacleItem, ...] = ()

    def shapes(self) -> tuple[Obstacle, ...]:
        """The geometric obstacles in file order."""
        return tuple(item.to_obstacle(i) for i, item in enumerate(self.items))


# --- analytic, ocp, solver --------------------------------------------------------------------
class AnalyticConfig(Strict):
    """The analytic trajectory beside the optimum (``docs/model.md``)."""

    method: Literal["seed", "complete"] = "complete"
    """``complete``: five phases (raise, carry, swing over, brake, lower) from rest at the
    start to rest at the goal, or a status saying why there are none; ``seed``: the seed
    report's three phases (raise, carry, lower) as they are, ending wherever they land"""
    target_angle: FiniteFloat | None = None
    """theta_t [rad]; null: chosen, from the obstacles (``seed``) or as the feasible raise of
    least objective (``complete``)"""


class ObjectiveConfig(Strict):
    """Weights of ``integral F^2 dt`` [1/(N^2 s)] and of the final time ``T`` [1/s]."""

    effort: NonNegativeFloat = 1.0
    time: NonNegativeFloat = 1.0


def _coarse_meshes(value: Any) -> str | tuple[int, ...]:
    """``auto``, or a YAML list of increasing interval counts (>= 4) as a tuple."""
    expected = (
        "expected 'auto' or a list of increasing interval counts "
        f"(whole numbers >= {MIN_INTERVALS})"
    )
    if value == "auto":
        return value
    if not isinstance(value, list | tuple):
        raise ValueError(f"{expected}, got {show(value)}")
    valid = (isinstance(n, int) and not isinstance(n, bool) and n >= MIN_INTERVALS for n in value)
    if not all(valid):
        raise ValueError(f"{expected}, got {show(list(value))}")
    if any(b <= a for a, b in zip(value[:-1], value[1:], strict=True)):
        raise ValueError(f"{list(value)} must increase, coarsest first")
    return tuple(value)


def _smoothing_path(value: Any) -> tuple[float, ...]:
    """A YAML list of smoothings [m/s or rad/s] as a tuple (each within the smoothing's range)."""
    expected = "expected a list of smoothings (numbers in [0.0001, 10] m/s or rad/s)"
    if not isinstance(value, list | tuple):
        raise ValueError(f"{expected}, got {show(value)}")
    numbers = [v for v in value if isinstance(v, int | float) and not isinstance(v, bool)]
    if len(numbers) != len(value) or not all(1e-4 <= v <= 10.0 for v in numbers):
        raise ValueError(f"{expected}, got {show(list(value))}")
    return tuple(float(v) for v in value)


class FrictionSolveConfig(Strict):
    """How plans with Coulomb friction are solved (``docs/method.md``, "Friction")."""

    mesh: Literal["reversals", "uniform"] = "reversals"
    """``reversals``: solves at larger smoothings on the uniform mesh first, then a mesh cut
    into phases at the velocity reversals, each phase's length a variable and the reversing
    joint's velocity held at 0 at each cut; ``uniform``: the uniform mesh at the scenario's
    smoothing and the bisection refinement, as without friction"""
    smoothing_path: Annotated[
        tuple[float, ...],
        PlainValidator(_smoothing_path),
        PlainSerializer(list),
    ] = (0.1, 0.03)
    """smoothings [m/s or rad/s] solved on the uniform mesh before the phases, each from the
    last (those not above ``model.friction.smoothing`` are skipped); ``[]``: none, the first
    solve at the scenario's own smoothing"""
    rounds: Annotated[int, Field(ge=1, le=10, strict=True)] = 4
    """most solves on reversal phases, each designed again from the last one's reversals with
    its failing intervals halved"""


class OcpConfig(Strict):
    """Transcription settings."""

    intervals: Annotated[int, Field(ge=MIN_INTERVALS, le=5000, strict=True)] = 100
    """mesh intervals N (at least 4: with fewer the start and goal leave Ipopt no freedom)"""
    degree: Annotated[int, Field(ge=1, le=9, strict=True)] = 3
    collocation: Literal["radau", "legendre"] = "radau"
    objective: ObjectiveConfig = ObjectiveConfig()
    warm_start: Annotated[str, Field(strict=True, min_length=1)] = "analytic"
    """``analytic``, ``pumping``, ``linear``, or the path of a ``trajectory.csv``"""
    separation: Literal["line", "dual"] = "line"
    """how a box's clearance enters the NLP: ``line``, a separating line per interval (normal,
    offset, the box's corners beyond it); ``dual``, four face multipliers >= 0 per interval
    (fewer iterations on fine meshes, possibly another local optimum); circles always use a
    line"""
    jit: StrictBool = False
    """compile the NLP functions to C (once per structure, cached on disk); off without a
    C compiler"""
    coarse_meshes: Annotated[
        str | tuple[int, ...],
        PlainValidator(_coarse_meshes),
        PlainSerializer(lambda v: v if v == "auto" else list(v)),
    ] = "auto"
    """interval counts solved first, coarsest first, each from the last and the scenario's
    mesh from the finest (:mod:`~cartpend_ocp.solve.ladder`): ``auto`` (with obstacles N / 2,
    N / 4... while at least 50), a list, or ``[]`` for a single solve"""
    friction: FrictionSolveConfig = FrictionSolveConfig()
    """how a scenario with Coulomb friction is solved (no effect without it)"""

    @field_validator("coarse_meshes")
    @classmethod
    def _below_intervals(
        cls, meshes: str | tuple[int, ...], info: ValidationInfo
    ) -> str | tuple[int, ...]:
        intervals = info.data.get("intervals")
        if meshes != "auto" and intervals is not None and any(n >= intervals for n in meshes):
            raise ValueError(f"{list(meshes)} must all be below ocp.intervals ({intervals})")
        return meshes

    @model_validator(mode="after")
    def _size(self) -> OcpConfig:
        points = self.intervals * self.degree
        if points > MAX_COLLOCATION_POINTS:
            raise ValueError(
                f"intervals x degree = {self.intervals} x {self.degree} = {points} collocation "
                f"points exceeds the cap of {MAX_COLLOCATION_POINTS} "
                "(memory and solve time grow with it, 100 x 3 is typical)"
            )
        return self


class SolverConfig(Strict):
    """Ipopt settings; ``ipopt`` holds further options passed through."""

    max_iter: Annotated[int, Field(ge=1, le=1_000_000, strict=True)] = 3000
    tol: Annotated[PositiveFloat, sane(1e-14, 1.0, "")] = 1.0e-8
    ipopt: dict[str, Any] = Field(default_factory=dict)
    time_budget: Annotated[PositiveFloat, sane(0.1, 1e5, "s")] = 120.0
    """wall time [s] for all attempts together (warm starts, homotopy, coarse mesh,
    refinement); each attempt is also capped by Ipopt's ``max_wall_time``"""
    backend: Literal["ipopt", "fatrop"] = "ipopt"
    """the NLP solver: ``ipopt`` (MUMPS on the whole KKT system), or ``fatrop``
    (experimental: a Riccati recursion over the mesh intervals, the NLP laid out as stages;
    ``tol``, ``max_iter`` and the options it shares with Ipopt are passed, its solves are not
    stopped by the time budget, and it writes no log)"""
    starts: Annotated[int, Field(ge=1, le=64, strict=True)] = 1
    """how many different starts to solve (warm starts, time-scaled and mirrored variants,
    the obstacle homotopy), the best verified one kept; 1: the requested warm start and the
    fallbacks after it, one at a time"""

    @field_validator("ipopt")
    @classmethod
    def _plain_options(cls, options: dict[str, Any]) -> dict[str, Any]:
        problems = [line for key, value in options.items() for line in option_problems(key, value)]
        if problems:
            raise ValueError("; ".join(problems))
        return options


# --- the scenario -----------------------------------------------------------------------------
class Scenario(Strict):
    """A whole scenario file, resolved: every default filled in."""

    name: Annotated[str, Field(strict=True)] = "scenario"
    """the run's name, used as its directory name"""
    model: ModelConfig
    limits: LimitsConfig
    task: TaskConfig
    obstacles: ObstaclesConfig = ObstaclesConfig()
    analytic: AnalyticConfig = AnalyticConfig()
    ocp: OcpConfig = OcpConfig()
    solver: SolverConfig = SolverConfig()
    tracking: TrackingConfig = TrackingConfig()
    """the rig's tracking controller along the plan (``cartpend-ocp track``)"""
    plant: PlantConfig = PlantConfig()
    """the plant the controller's Monte Carlo is run on (``cartpend-ocp track``)"""

    @field_validator("name")
    @classmethod
    def _directory_name(cls, name: str) -> str:
        if not name.strip() or name in (".", "..") or any(c in name for c in "/\\\0"):
            raise ValueError(f"must be usable as a directory name, got {show(name)}")
        if not name.isprintable():
            raise ValueError(f"must be printable text (no control characters), got {show(name)}")
        if reserved(name):
            raise ValueError(
                f"{show(name)} is reserved: a batch writes its summary table (summary.csv) there"
            )
        return name

    @model_validator(mode="after")
    def _physical(self) -> Scenario:
        problems = list(boundary_problems(self.model, self.limits, self.task, self.obstacles))
        problems += plant_problems(self.model, self.plant)
        if problems:
            raise ValueError("; ".join(problems))
        return self

    def with_changes(self, **sections: dict[str, Any]) -> Scenario:
        """A copy with some settings of some sections changed.

        E.g. ``scenario.with_changes(ocp={"intervals": 50}, solver={"max_iter": 100})``.

        For the package's own derived scenarios (coarser meshes, other solver settings): the
        values are taken as given, not validated again.
        """
        update = {name: getattr(self, name).model_copy(update=c) for name, c in sections.items()}
        return self.model_copy(update=update)

    def to_dict(self) -> dict[str, Any]:
        """Plain mapping for ``config.yaml`` (re-parsing it gives the same scenario)."""
        return self.model_dump(mode="json", exclude_none=False)

    def to_yaml(self) -> str:
        """The resolved scenario as YAML text."""
        return yaml.dump(self.to_dict(), Dumper=YAML_DUMPER, sort_keys=False)


def boundary_problems(
    model: ModelConfig | None,
    limits: LimitsConfig | None,
    task: TaskConfig | None,
    obstacles: ObstaclesConfig | None,
) -> Iterator[str]:
    """Start and goal inside the rail and clear of the obstacles; a part that is None is skipped."""
    if task is None:
        return
    for which in ("start", "goal"):
        state = getattr(task, which)
        if limits is not None and state.x is not None:
            low, high = limits.rail
            if not low <= state.x <= high:
                yield f"task.{which}.x: {state.x:g} lies outside the rail [{low:g}, {high:g}]"
        if model is not None and obstacles is not None:
            yield from _obstacle_problems(f"task.{which}", state, model, obstacles)


def _obstacle_problems(
    where: str, state: StateConfig, model: ModelConfig, obstacles: ObstaclesConfig
) -> Iterator[str]:
    if state.x is None or state.theta is None:
        return
    for obstacle in obstacles.shapes():
        s = [[state.x, state.theta, 0.0, 0.0]]
        d = float(rod_distance(obstacle, model.rod_length, s)[0])
        if d <= 0:
            yield f"{where}: the rod passes through {obstacle.name} ({obstacle.describe()})"
        elif d < obstacles.clearance:
            yield (
                f"{where}: the rod is {d * 1000:.1f} mm from {obstacle.name} "
                f"({obstacle.describe()}), less than the clearance "
                f"{obstacles.clearance * 1000:g} mm"
            )
