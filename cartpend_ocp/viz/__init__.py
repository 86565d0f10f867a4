"""Pictures: one module per figure, every figure a matplotlib ``Figure`` built without pyplot.

:func:`plot_time_series` (states, force, clearance against time), :func:`plot_geometry` (the
rod's sweep past the obstacles), :func:`plot_phase` (the portrait with the trajectories),
:func:`plot_portrait` (the reduced dynamics alone), :func:`plot_friction` (friction forces,
velocity reversals and the mesh against time) and :func:`animate` (a GIF or MP4 of the
motion). The tracking Monte Carlo's pictures are in :mod:`cartpend_ocp.viz.tracking` and its
animation (a closed-loop run beside the plan) in :mod:`cartpend_ocp.viz.tracking_animation`.
Pictures of a run directory are drawn by :mod:`cartpend_ocp.runs.record`.
"""

from cartpend_ocp.viz.animation import Scene, animate
from cartpend_ocp.viz.friction import plot_friction
from cartpend_ocp.viz.geometry import plot_geometry
from cartpend_ocp.viz.phase import plot_phase
from cartpend_ocp.viz.portrait import plot_portrait
from cartpend_ocp.viz.time_series import plot_time_series

__all__ = [
    "Scene",
    "animate",
    "plot_friction",
    "plot_geometry",
    "plot_phase",
    "plot_portrait",
    "plot_time_series",
]
