"""The ``tracking:`` and ``plant:`` sections: the rig's controller and the plant it is tried on.

``tracking:`` says how the time-varying LQR along a verified plan is designed (rate, weights,
hold, what its table's rows hold) and what a successful run is; ``plant:`` says how the cart a
Monte Carlo simulates differs from the plan's model (parameter errors, sensor, saturation).
The control room (:mod:`cartpend_ocp.control.settings`) turns both into its settings; the keys
and defaults are listed in ``docs/scenario.md`` and explained in ``docs/tracking.md``.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, field_validator, model_validator

from cartpend_ocp.physics.model import PARAMETER_KEYS
from cartpend_ocp.scenario.types import FiniteFloat, NonNegativeFloat, PositiveFloat, Strict, sane

PLANT_PARAMETERS = PARAMETER_KEYS
"""The model keys (dotted below ``model``) whose plant value may differ from the plan's."""
POSITIVE_PARAMETERS = PLANT_PARAMETERS[:4]
"""The parameters that must stay positive in every plant (the frictions are held at >= 0)."""
REACH = {"uniform": 1.0, "normal": 3.0, "fixed": 1.0}
"""How many errors a draw reaches at most: uniform on +-1, normal truncated at 3 sigma."""
Samples = Annotated[int, Field(ge=0, le=100, strict=True)]


class WeightsConfig(Strict):
    """LQR weights per second of the stage cost ``ds' Q ds + R dF^2``."""

    state: tuple[NonNegativeFloat, NonNegativeFloat, NonNegativeFloat, NonNegativeFloat] = (
        200.0,
        50.0,
        5.0,
        1.0,
    )
    """diagonal of Q for ``(x, theta, dx, dtheta)`` [1/m^2, 1/rad^2, s^2/m^2, s^2/rad^2 per s]"""
    force: PositiveFloat = 0.05
    """R [1/N^2 per s]"""


class SuccessConfig(Strict):
    """What a successful run of the Monte Carlo is.

    At the end of the gains table every state component is within its tolerance of the goal,
    and the rod was never nearer an obstacle than ``contact``.
    """

    x: PositiveFloat = 0.01
    """largest final ``|x - x_goal|`` [m]"""
    theta: PositiveFloat = 0.05
    """largest final ``|theta - theta_goal|`` [rad]"""
    dx: PositiveFloat = 0.05
    """largest final ``|dx|`` [m/s]"""
    dtheta: PositiveFloat = 0.25
    """largest final ``|dtheta|`` [rad/s]"""
    contact: FiniteFloat = 0.0
    """rod-obstacle distance [m] at or below which the rod touches"""


class TrackingConfig(Strict):
    """How the tracking controller is designed and judged (``docs/tracking.md``)."""

    rate: Annotated[PositiveFloat, sane(1.0, 1e5, "Hz")] = 200.0
    """controller rate [Hz]; the rows of ``gains.csv`` are ``1 / rate`` apart"""
    weights: WeightsConfig = WeightsConfig()
    """the LQR's weights"""
    hold: Annotated[NonNegativeFloat, sane(0.0, 1e3, "s")] = 1.0
    """time [s] the table runs past the plan's final time, on the goal's LQR"""
    rates: Literal["state", "difference"] = "state"
    """what the table's ``dx, dtheta`` columns hold: ``state``, the plan's rates;
    ``difference``, the backward difference of its positions over one period (what a rig that
    differences its encoders reads when on the plan)"""
    delay: Samples = 0
    """samples between the rig's reading and its use: row ``i`` holds the plan at
    ``t_i - delay / rate`` (what the rig then reads)"""
    success: SuccessConfig = SuccessConfig()
    """what a successful Monte Carlo run is"""


class VariationConfig(Strict):
    """How one parameter of the plant differs from its nominal value."""

    relative: FiniteFloat = 0.0
    """the error as a fraction of the nominal value (0.1: 10 %)"""
    absolute: FiniteFloat = 0.0
    """the error in the parameter's SI unit (with ``relative`` 0)"""
    distribution: Literal["uniform", "normal", "fixed"] = "uniform"
    """``uniform`` on ``[-error, +error]``, ``normal`` with standard deviation ``error``
    (truncated at 3), ``fixed``: exactly ``+error`` (a negative error lowers it)"""
    nominal: NonNegativeFloat | None = None
    """the value the error is taken from; null: the plan's model's (give it for a friction
    the plan does not have)"""

    @model_validator(mode="after")
    def _one_kind(self) -> VariationConfig:
        if self.relative and self.absolute:
            raise ValueError("give relative or absolute, not both")
        return self


class PairConfig(Strict):
    """A number for each measured position."""

    x: NonNegativeFloat = 0.0
    """for the cart position [m]"""
    theta: NonNegativeFloat = 0.0
    """for the angle [rad]"""


class SensorConfig(Strict):
    """What the rig's controller reads of the state."""

    noise: PairConfig = PairConfig()
    """standard deviations of the position readings [m, rad]"""
    quantisation: PairConfig = PairConfig()
    """resolution of the readings [m, rad]; 0: none"""
    delay: Samples = 0
    """samples between a reading and the force computed from it"""
    velocity: Literal["difference", "exact"] = "difference"
    """``difference``: rates from the backward difference of readings; ``exact``: the true
    rates (an idealised rig, for comparison)"""
    filter_time: Annotated[NonNegativeFloat, sane(0.0, 10.0, "s")] = 0.0
    """time constant [s] of a first-order low-pass on the differenced rates; 0: none"""


class PlantConfig(Strict):
    """The plant of the Monte Carlo; the default is the plan's model itself, read exactly."""

    parameters: dict[str, VariationConfig] = Field(default_factory=dict)
    """model keys (``cart_mass``, ``friction.cart_coulomb``...) -> how the plant's value
    differs from the model's"""
    smoothing: Annotated[PositiveFloat, sane(1e-6, 10.0, "m/s or rad/s")] = 1e-4
    """the plant's Coulomb smoothing ``eps`` of ``tanh(v / eps)`` [m/s, rad/s] (a near-sign
    friction, whatever the plan used)"""
    sensor: SensorConfig = SensorConfig()
    """what the controller reads"""
    force_limit: PositiveFloat | None = None
    """the actuator's saturation [N]; null: ``limits.force``"""
    substeps: Annotated[int, Field(ge=1, le=1000, strict=True)] | None = None
    """Runge-Kutta steps per controller period; null: enough for the friction's stiffness"""

    @field_validator("parameters")
    @classmethod
    def _known(cls, parameters: dict[str, VariationConfig]) -> dict[str, VariationConfig]:
        for name, variation in parameters.items():
            if name not in PLANT_PARAMETERS:
                known = ", ".join(PLANT_PARAMETERS)
                raise ValueError(f"unknown parameter {name!r} (one of {known})")
            reach = REACH[variation.distribution] * abs(variation.relative)
            if name in POSITIVE_PARAMETERS and reach >= 1.0:
                raise ValueError(
                    f"{name}: a relative error of {variation.relative:g} "
                    f"({variation.distribution}) can make it zero or negative"
                )
        return parameters


def model_value(model: object, name: str) -> float:
    """The value of a dotted plant parameter (``friction.cart_coulomb``) in a model section."""
    value = model
    for part in name.split("."):
        value = getattr(value, part)
    return float(value)


def plant_problems(model: object, plant: PlantConfig) -> list[str]:
    """One line per variation that can make a mass, the rod or gravity zero or negative."""
    problems = []
    for name, variation in plant.parameters.items():
        if name not in POSITIVE_PARAMETERS or not variation.absolute:
            continue
        base = model_value(model, name) if variation.nominal is None else variation.nominal
        least = base - REACH[variation.distribution] * abs(variation.absolute)
        if variation.distribution == "fixed":
            least = base + variation.absolute
        if least <= 0:
            problems.append(
                f"plant.parameters.{name}: an absolute error of {variation.absolute:g} about "
                f"{base:g} can make it zero or negative"
            )
    return problems
