"""The physics room: the cart-pendulum, its obstacles, trajectories and their simulation.

- :mod:`~cartpend_ocp.physics.model`: :class:`CartPendulum` (Lagrangian equations of motion
  derived by CasADi), :class:`Friction`, the state names and units;
- :mod:`~cartpend_ocp.physics.obstacles`: :class:`Box`, :class:`Circle`, exact rod distances;
- :mod:`~cartpend_ocp.physics.trajectory`: :class:`Trajectory`, the one type of every
  trajectory, and its CSV;
- :mod:`~cartpend_ocp.physics.simulation`: CVODES integration, events;
- :mod:`~cartpend_ocp.physics.dense`: dense samples between a trajectory's nodes.
"""

from cartpend_ocp.physics.model import STATE_NAMES, STATE_UNITS, CartPendulum, Friction
from cartpend_ocp.physics.obstacles import Box, Circle, rod_distance
from cartpend_ocp.physics.simulation import simulate
from cartpend_ocp.physics.trajectory import Phase, Trajectory

__all__ = [
    "STATE_NAMES",
    "STATE_UNITS",
    "Box",
    "CartPendulum",
    "Circle",
    "Friction",
    "Phase",
    "Trajectory",
    "rod_distance",
    "simulate",
]
