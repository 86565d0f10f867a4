"""Closed-loop (and open-loop) simulation of many plants under the gains table, at once.

Each controller period ``[t_i, t_i + h)``:

1. the sensor reads the positions ``(x, theta)`` at ``t_i``: Gaussian noise, then quantisation
   to the encoder's resolution (:class:`Sensor`);
2. the controller sees the reading of ``delay`` samples before (``t_{i - delay}``), and
   velocities estimated from readings (:class:`Sensor`'s ``velocity``): ``difference``, the
   backward difference of successive readings through a first-order low-pass of time
   constant ``filter_time`` (what a rig that measures positions only can do); or ``exact``, the
   true rates of that instant (an idealised rig, for comparison);
3. it applies ``F = clip(F_i - K_i (s_hat - s_i), -limit, limit)``
   (:mod:`cartpend_ocp.control.gains`), held over the period; open loop, ``F = F_i``, also
   clipped;
4. every plant is carried over the period by RK4 in ``substeps`` steps (one compiled CasADi
   call for all runs, :mod:`.stepper`); the rod's exact distance to each obstacle (the
   plant's own rod length) and the cart's rail margin are taken at every substep.

Before ``t = 0`` the rig rests at its start: earlier readings are the start state, exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from cartpend_ocp.control.gains import GainTable
from cartpend_ocp.control.plant import PlantParameters
from cartpend_ocp.control.stepper import Geometry, parameter_matrix, period_function
from cartpend_ocp.physics.obstacles import rod_distance


@dataclass(frozen=True)
class Sensor:
    """What the controller knows of the state.

    Attributes
    ----------
    noise : standard deviations of the position readings ``(x [m], theta [rad])``.
    quantisation : resolution of the readings ``(x [m], theta [rad])``; 0: none.
    delay : samples between a reading and the force computed from it (0: same sample).
    velocity : ``difference`` (filtered backward difference of readings) or ``exact``.
    filter_time : time constant [s] of the difference's first-order low-pass; 0: none.
    """

    noise: tuple[float, float] = (0.0, 0.0)
    quantisation: tuple[float, float] = (0.0, 0.0)
    delay: int = 0
    velocity: Literal["difference", "exact"] = "difference"
    filter_time: float = 0.0

    def read(self, positions: np.ndarray, unit_noise: np.ndarray) -> np.ndarray:
        """Readings (R, 2) of true positions (R, 2) with standard normal numbers (R, 2)."""
        reading = positions + unit_noise * np.asarray(self.noise)
        q = np.asarray(self.quantisation, dtype=float)
        return np.where(q > 0, np.round(reading / np.where(q > 0, q, 1.0)) * q, reading)


@dataclass(frozen=True, eq=False)
class Runs:
    """Outcomes of R simulated runs.

    Attributes
    ----------
    final : (R, 4) states at the end.
    clearance : (R,) least signed rod-obstacle distance over each run [m] (inf: none).
    rail_margins : (R, 2) least distance of the cart inside the rail from its lower and its
        upper end [m]; negative: beyond it.
    peak_force : (R,) largest ``|F|`` applied [N].
    saturated : (R,) fraction of samples at the force limit.
    states : (R, n + 1, 4) states at the samples and the end, or None when not kept.
    forces : (R, n) forces applied, or None.
    lengths : (R,) each plant's rod length [m], or None.
    """

    final: np.ndarray
    clearance: np.ndarray
    rail_margins: np.ndarray
    peak_force: np.ndarray
    saturated: np.ndarray
    states: np.ndarray | None = field(default=None, repr=False)
    forces: np.ndarray | None = field(default=None, repr=False)
    lengths: np.ndarray | None = field(default=None, repr=False)

    @property
    def rail_margin(self) -> np.ndarray:
        """(R,) least distance of the cart inside the rail [m]."""
        return np.min(self.rail_margins, axis=1)

    def take(self, index: slice | np.ndarray) -> Runs:
        """The runs at ``index``."""
        fields = self.__dataclass_fields__
        return Runs(
            **{n: None if getattr(self, n) is None else getattr(self, n)[index] for n in fields}
        )

    @classmethod
    def joined(cls, parts: list[Runs]) -> Runs:
        """The runs of ``parts`` in order."""

        def cat(name: str) -> np.ndarray | None:
            values = [getattr(p, name) for p in parts]
            return None if any(v is None for v in values) else np.concatenate(values)

        return cls(**{name: cat(name) for name in cls.__dataclass_fields__})


def simulate_runs(
    table: GainTable,
    plants: PlantParameters,
    start: np.ndarray,
    sensor: Sensor,
    unit_noise: np.ndarray,
    geometry: Geometry,
    *,
    substeps: int,
    feedback: bool | np.ndarray = True,
    force_limit: float | None = None,
    keep: bool = False,
    compiled: bool = True,
) -> Runs:
    """Simulate R plants under the table's law (or its feedforward alone), vectorised.

    Parameters
    ----------
    table : the controller.
    plants : R plants.
    start : (R, 4) or (4,) initial states.
    sensor : the measurement model.
    unit_noise : (R, n, 2) standard normal numbers of the readings, n = ``table.rows``.
    geometry : obstacles and rail.
    substeps : RK4 steps per period (:func:`~.plant.substeps_needed`).
    feedback : False: open loop, the feedforward alone; or per run (R,).
    force_limit : the actuator's saturation [N]; None: the table's.
    keep : keep the states at the samples and the forces (for pictures).
    compiled : compile the plant's substep to C
        (:func:`~cartpend_ocp.control.stepper.compiled_substep`).
    """
    runs, steps, h = plants.runs, table.rows, table.period
    limit = table.force_limit if force_limit is None else force_limit
    state = np.broadcast_to(np.asarray(start, dtype=float), (runs, 4)).copy()
    estimator = _Estimator(sensor, state, h)
    closed = np.broadcast_to(np.asarray(feedback, dtype=bool), (runs,))
    step = period_function(geometry.kinds, substeps, runs, compiled)
    parameters, shape = parameter_matrix(plants), geometry.vector()
    clearance = _initial_clearance(geometry, plants, state)
    margins = np.column_stack([state[:, 0] - geometry.rail[0], geometry.rail[1] - state[:, 0]])
    states = np.empty((runs, steps + 1, 4)) if keep else None
    forces = np.empty((runs, steps))
    for i in range(steps):
        if keep:
            states[:, i] = state
        estimate = estimator.update(state, unit_noise[:, i])
        force = np.full(runs, table.feedforward[i])
        if np.any(closed):
            # elementwise, not a matrix product: each run's sum is the same in any batch
            correction = np.sum((estimate - table.reference[i]) * table.gains[i], axis=1)
            force = np.where(closed, force - correction, force)
        force = np.clip(force, -limit, limit)
        forces[:, i] = force
        end, least, inside = step(state.T, force[None, :], parameters, h, shape)
        state = np.asarray(end).T
        clearance = np.minimum(clearance, np.asarray(least).ravel())
        margins = np.minimum(margins, np.asarray(inside).T)
    if keep:
        states[:, steps] = state
    saturated = np.mean(np.abs(forces) >= limit * (1 - 1e-12), axis=1)
    return Runs(
        final=state,
        clearance=clearance,
        rail_margins=margins,
        peak_force=np.max(np.abs(forces), axis=1),
        saturated=saturated,
        states=states,
        forces=forces if keep else None,
        lengths=plants.rod_length.copy(),
    )


class _Estimator:
    """The controller's view: delayed readings and estimated rates (see the module)."""

    def __init__(self, sensor: Sensor, start: np.ndarray, period: float) -> None:
        self.sensor, self.period = sensor, period
        rest = np.concatenate([start[:, :2], np.zeros_like(start[:, :2]), start[:, 2:]], axis=1)
        self.queue = [rest] * (sensor.delay + 1)  # (reading, rate estimate, true rates) rows
        tau = sensor.filter_time
        self.keep = float(np.exp(-period / tau)) if tau > 0 else 0.0

    def update(self, state: np.ndarray, unit_noise: np.ndarray) -> np.ndarray:
        """Take the reading of ``state`` (R, 4); return the estimate (R, 4) the law uses."""
        reading = self.sensor.read(state[:, :2], unit_noise)
        last = self.queue[-1]
        difference = (reading - last[:, :2]) / self.period
        rate = self.keep * last[:, 2:4] + (1.0 - self.keep) * difference
        self.queue = [*self.queue[1:], np.concatenate([reading, rate, state[:, 2:]], axis=1)]
        seen = self.queue[0]
        rates = seen[:, 4:] if self.sensor.velocity == "exact" else seen[:, 2:4]
        return np.concatenate([seen[:, :2], rates], axis=1)


def _initial_clearance(
    geometry: Geometry, plants: PlantParameters, state: np.ndarray
) -> np.ndarray:
    """Least rod-obstacle distance (R,) [m] at the start (inf without obstacles)."""
    least = np.full(plants.runs, np.inf)
    for obstacle in geometry.obstacles:
        distance = rod_distance(obstacle, plants.rod_length, state)
        least = np.minimum(least, distance)
    return least
