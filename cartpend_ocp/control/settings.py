"""The room's settings from a scenario's ``tracking:`` and ``plant:`` sections.

The sections (:mod:`cartpend_ocp.scenario.tracking`) are what a file says; the dataclasses of
this room (:class:`~cartpend_ocp.control.tvlqr.TrackingSettings`,
:class:`~cartpend_ocp.control.montecarlo.PlantSpec`,
:class:`~cartpend_ocp.control.montecarlo.Success`) are what the design and the Monte Carlo
take.
"""

from __future__ import annotations

from cartpend_ocp.control.closed_loop import Sensor
from cartpend_ocp.control.montecarlo import PlantSpec, Success
from cartpend_ocp.control.plant import Variation
from cartpend_ocp.control.stepper import Geometry
from cartpend_ocp.control.tvlqr import TrackingSettings
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.scenario.tracking import PlantConfig, TrackingConfig


def tracking_settings(section: TrackingConfig) -> TrackingSettings:
    """The design settings of a ``tracking:`` section."""
    return TrackingSettings(
        rate=section.rate,
        state_weights=tuple(section.weights.state),
        force_weight=section.weights.force,
        hold=section.hold,
        rates=section.rates,
        delay=section.delay,
    )


def success_of(section: TrackingConfig) -> Success:
    """What a successful run is, from a ``tracking:`` section."""
    return Success(**section.success.model_dump())


def plant_spec(section: PlantConfig) -> PlantSpec:
    """The Monte Carlo's plant of a ``plant:`` section."""
    sensor = section.sensor
    return PlantSpec(
        parameters={name: Variation(**v.model_dump()) for name, v in section.parameters.items()},
        smoothing=section.smoothing,
        sensor=Sensor(
            noise=(sensor.noise.x, sensor.noise.theta),
            quantisation=(sensor.quantisation.x, sensor.quantisation.theta),
            delay=sensor.delay,
            velocity=sensor.velocity,
            filter_time=sensor.filter_time,
        ),
        force_limit=section.force_limit,
        substeps=section.substeps,
    )


def geometry_of(scenario: Scenario) -> Geometry:
    """The obstacles and the rail a run of ``scenario`` must respect."""
    return Geometry(scenario.obstacles.shapes(), tuple(scenario.limits.rail))
