"""The phase picture of a run.

The (theta, dtheta) portrait with its trajectories overlaid (seed Fig. 2.3).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib as mpl
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.seed.portrait import DEFAULT_THETA_RANGE
from cartpend_ocp.viz.portrait import plot_portrait
from cartpend_ocp.viz.style import RC, save, trajectory_style


# --- phase portrait ---------------------------------------------------------------------------
def plot_phase(
    scenario: Scenario,
    trajectories: Sequence[Trajectory],
    path: str | Path | None = None,
    *,
    force: float | None = None,
) -> Figure:
    """The (theta, dtheta) phase portrait with the trajectories overlaid (seed Fig. 2.3).

    Parameters
    ----------
    scenario : the scenario (its model).
    trajectories : overlaid on the portrait.
    path : PNG to write, or None.
    force : the constant force [N] of the portrait's vector field; by default the force of
        the first 'raise' phase found among the trajectories (seed Fig. 2.3), else 0.
    """
    if force is None:
        force = raise_force_of(trajectories)
    model = scenario.model.to_model()
    window = portrait_window(trajectories, DEFAULT_THETA_RANGE)
    with mpl.rc_context(RC):
        figure = plot_portrait(model, force, trajectories=tuple(trajectories), theta_range=window)
        _restyle_portrait(figure, trajectories, scenario)
        return save(figure, path)


def portrait_window(
    trajectories: Sequence[Trajectory], default: tuple[float, float], margin: float = 0.3
) -> tuple[float, float]:
    """Angle window [rad]: the portrait's default one, widened to hold every trajectory."""
    lows = [default[0], *(t.column("theta").min() - margin for t in trajectories)]
    highs = [default[1], *(t.column("theta").max() + margin for t in trajectories)]
    return float(min(lows)), float(max(highs))


def _restyle_portrait(
    figure: Figure, trajectories: Sequence[Trajectory], scenario: Scenario
) -> None:
    """Give the trajectories' lines the styles of the other plots."""
    ax = figure.axes[0]
    by_label = {t.label: trajectory_style(t, k) for k, t in enumerate(trajectories)}
    for line in ax.get_lines():
        if line.get_label() in by_label:
            line.set(**{**by_label[line.get_label()], "linewidth": 2.4}, zorder=4)
    ax.legend(loc="upper right", framealpha=0.9)
    figure.suptitle(f"{scenario.name}: (θ, θ̇) phase portrait with the trajectories")
    FigureCanvasAgg(figure)


def raise_force_of(trajectories: Sequence[Trajectory]) -> float:
    """The force [N] held during the first trajectory's 'raise' phase, else 0."""
    for trajectory in trajectories:
        for phase in trajectory.phases:
            if phase.name == "raise":
                return float(trajectory.force_at(0.5 * (phase.start + phase.end)))
    return 0.0
