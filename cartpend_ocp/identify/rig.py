"""A synthetic rig for tests and notebooks: a plant with hidden parameters and real sensors.

The plant is the planner's model (:class:`~cartpend_ocp.physics.model.CartPendulum`) with a
near-sign() Coulomb friction (smoothing down to 1e-4, the scenario schema's floor),
integrated by CVODES over each sample with the logged force held. The sensors add gaussian
noise and quantise like the rig's encoders: 4096 counts per turn on the angle, 0.02 mm on the
cart position.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import casadi as ca
import numpy as np

from cartpend_ocp.identify.log import RigLog
from cartpend_ocp.physics.model import CartPendulum, Friction
from cartpend_ocp.physics.simulation import unit_time_ode

ACCURACY_TARGETS = {
    "cart_mass": 0.03,
    "friction.cart_viscous": 0.15,
    "friction.cart_coulomb": 0.15,
    "friction.pendulum_viscous": 0.30,
    "friction.pendulum_coulomb": 0.40,
}
"""Largest relative error per estimated parameter on a 20 s log of a rig (the test's and the
benchmark's bar)."""
PLANT_TOLERANCE = 1e-10
"""Relative tolerance of the plant's CVODES integration (absolute: 1e-2 of it)."""


@dataclass(frozen=True)
class Sensors:
    """Encoders and their noise.

    Attributes
    ----------
    x_noise : std of the gaussian noise on x [m].
    theta_noise : std of the gaussian noise on theta [rad].
    x_resolution : quantisation step of x [m]; 0: none.
    theta_counts : encoder counts per turn on theta; 0: none.
    """

    x_noise: float = 0.15e-3
    theta_noise: float = 0.75e-3
    x_resolution: float = 0.02e-3
    theta_counts: int = 4096

    @property
    def theta_resolution(self) -> float:
        """Quantisation step of theta [rad] (0 without quantisation)."""
        return 2 * np.pi / self.theta_counts if self.theta_counts else 0.0

    def measure(
        self, x: np.ndarray, theta: np.ndarray, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray]:
        """Noisy, quantised ``(x, theta)`` readings of true positions (K,) each."""
        x_read = x + self.x_noise * rng.standard_normal(x.shape)
        theta_read = theta + self.theta_noise * rng.standard_normal(theta.shape)
        return _quantise(x_read, self.x_resolution), _quantise(theta_read, self.theta_resolution)


IDEAL_SENSORS = Sensors(x_resolution=0.0, theta_counts=0)
"""Gaussian noise only, no quantisation (for calibration checks)."""


def _quantise(values: np.ndarray, step: float) -> np.ndarray:
    return np.round(values / step) * step if step > 0 else values


def hidden_model(nominal: CartPendulum, smoothing: float = 1e-4) -> CartPendulum:
    """A plausible rig behind a nominal model: the cart 8 % heavier, the rig's frictions.

    Cart 1.8 N s/m and 0.55 N, pendulum 8e-4 N m s and 2.5e-3 N m; ``smoothing`` the
    Coulomb sharpness [m/s or rad/s].
    """
    return nominal.with_(
        cart_mass=1.08 * nominal.cart_mass,
        friction=Friction(
            cart_viscous=1.8,
            cart_coulomb=0.55,
            pendulum_viscous=8e-4,
            pendulum_coulomb=2.5e-3,
            smoothing=smoothing,
        ),
    )


def random_plant(
    nominal: CartPendulum, rng: np.random.Generator, smoothing: float = 1e-4
) -> CartPendulum:
    """A random rig around :func:`hidden_model`, for calibration runs.

    Its cart mass within 10 %, each friction within 30 % (uniform), the Coulomb ``smoothing``
    [m/s or rad/s].
    """
    plant = hidden_model(nominal, smoothing)
    f = plant.friction
    return plant.with_(
        cart_mass=plant.cart_mass * rng.uniform(0.9, 1.1),
        friction=Friction(
            cart_viscous=f.cart_viscous * rng.uniform(0.7, 1.3),
            cart_coulomb=f.cart_coulomb * rng.uniform(0.7, 1.3),
            pendulum_viscous=f.pendulum_viscous * rng.uniform(0.7, 1.3),
            pendulum_coulomb=f.pendulum_coulomb * rng.uniform(0.7, 1.3),
            smoothing=smoothing,
        ),
    )


@dataclass(frozen=True)
class Rig:
    """A simulated rig.

    Attributes
    ----------
    plant : the hidden model (its friction smoothing is the plant's Coulomb sharpness).
    sensors : noise and quantisation.
    """

    plant: CartPendulum
    sensors: Sensors = field(default_factory=Sensors)


@dataclass(frozen=True, eq=False)
class RigRun:
    """A run of the synthetic rig: the log it writes and the truth behind it.

    Attributes
    ----------
    log : what the rig logs (measured x, theta; the force held).
    states : (K, 4) true states at the samples.
    """

    log: RigLog
    states: np.ndarray


def run_rig(
    rig: Rig,
    t: np.ndarray,
    force: np.ndarray,
    s0: np.ndarray,
    seed: int = 0,
    source: str = "<rig>",
) -> RigRun:
    """Apply ``force`` (K,) [N], held on ``[t[k], t[k+1])``, from the state ``s0`` (4,).

    Returns the log with the sensors' readings at the times ``t`` (K,) [s] and the true
    states. ``seed`` fixes the noise.
    """
    t = np.asarray(t, dtype=float)
    force = np.asarray(force, dtype=float)
    states = plant_states(rig.plant, t, force, s0)
    x, theta = rig.sensors.measure(states[:, 0], states[:, 1], np.random.default_rng(seed))
    return RigRun(RigLog(t, x, theta, force, source=source), states)


def plant_states(
    model: CartPendulum, t: np.ndarray, force: np.ndarray, s0: np.ndarray
) -> np.ndarray:
    """True states (K, 4) at ``t`` (K,) [s] under ``force`` held per sample (CVODES)."""
    steps = _plant_integrator(model).mapaccum(t.size - 1)
    p = np.vstack([force[:-1], np.diff(t)])
    ends = np.asarray(steps(x0=np.asarray(s0, dtype=float), p=p)["xf"]).T
    return np.vstack([np.asarray(s0, dtype=float), ends])


@lru_cache(maxsize=8)
def _plant_integrator(model: CartPendulum) -> ca.Function:
    options = {
        "abstol": 1e-2 * PLANT_TOLERANCE,
        "reltol": PLANT_TOLERANCE,
        "max_num_steps": 200000,
    }
    return ca.integrator("plant", "cvodes", unit_time_ode(model), 0.0, 1.0, options)


def sample_times(duration: float, rate: float = 200.0) -> np.ndarray:
    """Uniform sample times from 0 to ``duration`` [s] at ``rate`` [Hz] (both ends included)."""
    count = int(round(duration * rate))
    return np.arange(count + 1) / rate
