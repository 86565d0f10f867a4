"""The plant a controller meets: parameters that differ from the plan's, drawn run by run.

:class:`PlantParameters` holds one number per run for every physical parameter (arrays of
shape (R,)), which :mod:`.stepper` carries through a controller period at once.

:class:`Variation` says how one parameter differs from its nominal value; :func:`draw`
turns a mapping of variations into the parameters of run ``k`` of seed ``seed``, the same
whichever other runs are drawn with it (each run has its own ``SeedSequence`` child).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Literal

import numpy as np

from cartpend_ocp.physics.model import CartPendulum, Friction
from cartpend_ocp.scenario.tracking import PLANT_PARAMETERS, REACH

PARAMETERS = PLANT_PARAMETERS
"""Dotted names of the parameters a plant may vary (as the scenario's ``model`` keys)."""
STABLE_STEP = 2.5
"""Largest ``|lambda| h`` of the friction's stiffness per Runge-Kutta step (RK4 is stable on
the negative real axis to 2.78)."""


@dataclass(frozen=True, eq=False)
class PlantParameters:
    """Physical parameters of R plants, each field an array (R,) in SI units.

    ``smoothing`` is the Coulomb smoothing ``eps`` of ``tanh(v / eps)`` [m/s or rad/s]: a real
    rig's friction is close to a sign function, ``1e-4`` is a realistic stand-in (stiff: see
    :func:`substeps_needed`).
    """

    cart_mass: np.ndarray
    pendulum_mass: np.ndarray
    rod_length: np.ndarray
    gravity: np.ndarray
    cart_viscous: np.ndarray
    cart_coulomb: np.ndarray
    pendulum_viscous: np.ndarray
    pendulum_coulomb: np.ndarray
    smoothing: np.ndarray

    def __post_init__(self) -> None:
        arrays = [np.atleast_1d(np.asarray(getattr(self, f.name), float)) for f in fields(self)]
        size = max(a.size for a in arrays)
        for f, a in zip(fields(self), arrays, strict=True):
            object.__setattr__(self, f.name, np.broadcast_to(a, (size,)).copy())

    @property
    def runs(self) -> int:
        """The number of plants R."""
        return self.cart_mass.size

    @classmethod
    def of(
        cls, model: CartPendulum, runs: int = 1, smoothing: float | None = None
    ) -> PlantParameters:
        """``runs`` copies of ``model``'s numbers (``smoothing`` overriding its own)."""
        f = model.friction
        eps = f.smoothing if smoothing is None else smoothing
        values = (model.cart_mass, model.pendulum_mass, model.rod_length, model.gravity)
        frictions = (f.cart_viscous, f.cart_coulomb, f.pendulum_viscous, f.pendulum_coulomb)
        return cls(*(np.full(runs, float(v)) for v in (*values, *frictions, eps)))

    def take(self, index: np.ndarray | slice) -> PlantParameters:
        """The plants at ``index``."""
        return replace(self, **{f.name: getattr(self, f.name)[index] for f in fields(self)})

    def model(self, k: int) -> CartPendulum:
        """Plant ``k`` as a :class:`~cartpend_ocp.model.CartPendulum` (for CVODES checks)."""
        friction = Friction(
            float(self.cart_viscous[k]),
            float(self.cart_coulomb[k]),
            float(self.pendulum_viscous[k]),
            float(self.pendulum_coulomb[k]),
            float(self.smoothing[k]),
        )
        return CartPendulum(
            float(self.cart_mass[k]),
            float(self.pendulum_mass[k]),
            float(self.rod_length[k]),
            float(self.gravity[k]),
            friction=friction,
        )

    def value(self, name: str) -> np.ndarray:
        """A parameter by its dotted name (``friction.cart_coulomb``)."""
        return getattr(self, name.removeprefix("friction."))


def stiffness(p: PlantParameters) -> float:
    """An upper bound [1/s] on the friction's rate constants ``|d accel / d velocity|``.

    Over the plants: the Coulomb slope ``b / eps`` plus the viscous coefficient, over the
    least effective inertia.
    """
    M, m, l = p.cart_mass, p.pendulum_mass, p.rod_length
    cart = (p.cart_coulomb / p.smoothing + p.cart_viscous) / M
    inertia = m * l**2 * M / (M + m)  # the least of m l^2 (M + m sin^2) / (M + m)
    pendulum = (p.pendulum_coulomb / p.smoothing + p.pendulum_viscous) / inertia
    return float(np.max(np.maximum(cart, pendulum)))


def substeps_needed(p: PlantParameters, period: float, least: int = 4) -> int:
    """RK4 steps per period keeping ``stiffness * h`` within :data:`STABLE_STEP` (>= ``least``)."""
    return max(least, math.ceil(stiffness(p) * period / STABLE_STEP))


# --- variations ---------------------------------------------------------------------------
Distribution = Literal["uniform", "normal", "fixed"]


@dataclass(frozen=True)
class Variation:
    """How the plant's value of one parameter differs from its nominal value.

    Attributes
    ----------
    relative : the error as a fraction of the nominal value (0.1: 10 %).
    absolute : the error in the parameter's SI unit (used with ``relative`` 0).
    distribution : ``uniform`` on ``[-error, +error]``, ``normal`` with standard deviation
        ``error`` (truncated at 3), or ``fixed`` (exactly ``+error``; a negative error lowers).
    nominal : the value the error is taken from; None: the plan's model's value. A
        friction the plan does not have is given this way.
    """

    relative: float = 0.0
    absolute: float = 0.0
    distribution: Distribution = "uniform"
    nominal: float | None = None

    def __post_init__(self) -> None:
        if self.relative and self.absolute:
            raise ValueError("a variation is relative or absolute, not both")
        if self.distribution not in ("uniform", "normal", "fixed"):
            raise ValueError(
                f"distribution: expected uniform, normal or fixed, got {self.distribution!r}"
            )

    def sample(self, nominal: float, unit: float) -> float:
        """The plant's value for one standard draw ``unit``.

        ``unit`` is in ``[-1, 1]`` (uniform), a standard normal number (normal) or 1 (fixed).
        """
        base = nominal if self.nominal is None else self.nominal
        return base * (1.0 + self.relative * unit) + self.absolute * unit


def draw(
    nominal: PlantParameters,
    variations: dict[str, Variation],
    seed: int,
    runs: np.ndarray,
    smoothing: float,
) -> PlantParameters:
    """The plants of the run numbers ``runs`` (K,): run ``k``'s depend on ``seed`` and ``k`` alone.

    ``variations`` (by dotted name, see :data:`PARAMETERS`) apply to the ``nominal`` plant
    (its first entry); ``smoothing`` is the plants' Coulomb smoothing. Frictions are held at
    zero or above; masses and lengths must stay positive.

    Raises
    ------
    ValueError
        For an unknown parameter name or a draw that is not physical.
    """
    unknown = sorted(set(variations) - set(PARAMETERS))
    if unknown:
        raise ValueError(f"plant.parameters.{unknown[0]}: unknown (one of {', '.join(PARAMETERS)})")
    columns = {name: np.full(len(runs), nominal.value(name)[0]) for name in PARAMETERS}
    for j, k in enumerate(np.asarray(runs, dtype=int)):
        units = run_generator(seed, int(k), "parameters").uniform(-1.0, 1.0, len(PARAMETERS))
        normals = run_generator(seed, int(k), "normal").standard_normal(len(PARAMETERS))
        for i, name in enumerate(PARAMETERS):
            v = variations.get(name)
            if v is None:
                continue
            unit = {"uniform": units[i], "normal": np.clip(normals[i], -3, 3), "fixed": 1.0}
            columns[name][j] = v.sample(columns[name][j], unit[v.distribution])
    return _physical(columns, smoothing)


def _physical(columns: dict[str, np.ndarray], smoothing: float) -> PlantParameters:
    for name in PARAMETERS[:4]:
        if np.any(columns[name] <= 0):
            raise ValueError(f"plant.parameters.{name}: a draw is not positive; reduce its error")
    frictions = [np.maximum(columns[name], 0.0) for name in PARAMETERS[4:]]
    return PlantParameters(*(columns[n] for n in PARAMETERS[:4]), *frictions, smoothing)


def stiffest(
    nominal: PlantParameters, variations: dict[str, Variation], smoothing: float
) -> PlantParameters:
    """The stiffest plant the variations allow: what the substeps are chosen for.

    Frictions at their largest, masses and the rod at their least: the same for every run,
    so that a run is the same alone or in any batch.
    """
    columns = {name: nominal.value(name)[:1].copy() for name in PARAMETERS}
    for name, v in variations.items():
        reach = REACH[v.distribution]
        ends = [v.sample(float(columns[name][0]), u) for u in (-reach, reach)]
        if v.distribution == "fixed":
            ends = ends[1:]
        columns[name][0] = max(ends) if name.startswith("friction.") else min(ends)
    return _physical(columns, smoothing)


def run_generator(seed: int, run: int, purpose: str) -> np.random.Generator:
    """The random numbers of run ``run`` for one ``purpose`` (``parameters``, ``noise``...).

    Independent of every other run and purpose, and of how runs are split among workers.
    """
    salt = int.from_bytes(purpose.encode()[:8].ljust(8, b"\0"), "little")
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(run, salt)))
