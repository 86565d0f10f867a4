"""Pictures of an identification and of an excitation design (matplotlib object API only).

- :func:`plot_fit`: measured x and theta against the estimated model's free simulation, on
  the fitted part and on the held-out part (shaded);
- :func:`plot_residuals`: measured minus simulated, against the noise level;
- :func:`plot_correlation`: the estimates' correlation matrix;
- :func:`plot_excitation`: a designed force profile against the plain multisine of the same
  power, the prior's motion under both and the predicted standard deviations.

Each returns the figure and writes it to ``path`` when one is given.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib as mpl
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from cartpend_ocp.identify.discrete import PARAMETERS, parameter_vector, simulate_samples
from cartpend_ocp.identify.excite import Excitation
from cartpend_ocp.identify.result import IdentificationResult
from cartpend_ocp.viz.style import RC, new_figure, save

MEASURED_COLOR, HELD_OUT_COLOR, MODEL_COLOR = "#1f5fbf", "#e07b00", "#202020"
DESIGN_COLOR, MULTISINE_COLOR = "#1f5fbf", "#8c8c8c"


def _shade_held_out(ax: Axes, result: IdentificationResult) -> None:
    """Shade the held-out part of the log (if any)."""
    split = result.validation.split
    if split < result.samples:
        t = result.log.t
        ax.axvspan(t[split], t[-1], color=HELD_OUT_COLOR, alpha=0.1, lw=0, label="held out")


def _short(name: str) -> str:
    """A parameter's name without its section (``cart_coulomb`` for ``friction.cart_coulomb``)."""
    return name.removeprefix("friction.")


def plot_fit(result: IdentificationResult, path: str | Path | None = None) -> Figure:
    """Measured x and theta - pi against the free simulation of the estimates.

    The held-out part (``--validate-fraction``) is shaded: there the simulation continues
    from the fitted part without seeing the readings.
    """
    with mpl.rc_context(RC):
        figure = new_figure(10, 6)
        axes = figure.subplots(2, 1, sharex=True)
        t, measured = result.log.t, result.log.measured
        simulated = result.validation.simulated
        labels, offsets = ("cart position x [m]", "angle θ − π [rad]"), (0.0, np.pi)
        for c, ax in enumerate(axes):
            ax.plot(
                t, measured[:, c] - offsets[c], ".", ms=1.5, color=MEASURED_COLOR, label="measured"
            )
            ax.plot(
                t,
                simulated[:, c] - offsets[c],
                lw=0.9,
                color=MODEL_COLOR,
                label="simulated (estimates)",
            )
            _shade_held_out(ax, result)
            ax.set_ylabel(labels[c])
        axes[0].legend(loc="upper right", fontsize=8)
        axes[-1].set_xlabel("time t [s]")
        figure.suptitle(
            f"{Path(result.log.source).name}: {result.status}; free simulation of the "
            "estimates, held-out part shaded",
            fontsize=10,
        )
        return save(figure, path)


def plot_residuals(result: IdentificationResult, path: str | Path | None = None) -> Figure:
    """Measured minus simulated x [mm] and theta [mrad], with the noise's +-2 std band."""
    with mpl.rc_context(RC):
        figure = new_figure(10, 5)
        axes = figure.subplots(2, 1, sharex=True)
        t = result.log.t
        error = result.log.measured - result.validation.simulated[:, :2]
        for c, (ax, label) in enumerate(zip(axes, ("x [mm]", "θ [mrad]"), strict=True)):
            band = 2e3 * result.noise[c]
            ax.plot(t, 1e3 * error[:, c], lw=0.5, color=MEASURED_COLOR)
            ax.axhspan(-band, band, color="grey", alpha=0.25, lw=0, label="±2 noise std")
            _shade_held_out(ax, result)
            ax.set_ylabel(f"measured − simulated {label}", fontsize=9)
        axes[0].legend(loc="upper right", fontsize=8)
        axes[-1].set_xlabel("time t [s]")
        parts = ", ".join(
            f"{p.name.replace('_', '-')} {1e3 * p.rms_x:.3f} mm / {1e3 * p.rms_theta:.3f} mrad"
            for p in result.validation.parts
        )
        figure.suptitle(f"residuals of the free simulation (rms: {parts})", fontsize=10)
        return save(figure, path)


def plot_correlation(result: IdentificationResult, path: str | Path | None = None) -> Figure:
    """The estimates' correlation matrix, with the numbers."""
    with mpl.rc_context(RC):
        figure = new_figure(6.5, 5.5)
        ax = figure.subplots()
        ax.grid(False)
        matrix = result.correlation
        image = ax.imshow(matrix, vmin=-1, vmax=1, cmap="RdBu_r")
        names = [_short(n) for n in result.names]
        ax.set_xticks(range(len(names)), names, rotation=45, ha="right", fontsize=8)
        ax.set_yticks(range(len(names)), names, fontsize=8)
        for i in range(len(names)):
            for j in range(len(names)):
                colour = "white" if abs(matrix[i, j]) > 0.6 else "black"
                ax.text(
                    j, i, f"{matrix[i, j]:+.2f}", ha="center", va="center", fontsize=8, color=colour
                )
        figure.colorbar(image, ax=ax, shrink=0.8)
        ax.set_title("correlation of the estimates", fontsize=10)
        return save(figure, path)


def plot_excitation(excitation: Excitation, path: str | Path | None = None) -> Figure:
    """The designed force against the multisine of the same power, and what each would tell.

    Panels: both forces; the prior model's cart and pendulum under each; the predicted
    standard deviations relative to the prior values (log scale).
    """
    with mpl.rc_context(RC):
        figure = new_figure(11, 9)
        grid = figure.add_gridspec(4, 1, height_ratios=(1, 1, 1, 1.2))
        axes = [figure.add_subplot(grid[i]) for i in range(3)]
        _draw_profiles(axes, excitation)
        _draw_predicted(figure.add_subplot(grid[3]), excitation)
        ratios = ", ".join(
            f"{_short(n)} {r:.2f}"
            for n, r in zip(excitation.design.names, excitation.std_ratio, strict=True)
        )
        figure.suptitle(
            f"excitation design, {excitation.rms_force:.2f} N rms; predicted std, design over "
            f"multisine: {ratios}",
            fontsize=9,
        )
        return save(figure, path)


def _draw_profiles(axes: list[Axes], excitation: Excitation) -> None:
    """Both forces and the prior's cart and pendulum under them."""
    t, prior = excitation.t, excitation.prior
    params, eps = parameter_vector(prior), float(prior.friction.smoothing)
    start = excitation.design.states[0]
    profiles = (
        (excitation.force, "design", DESIGN_COLOR),
        (excitation.reference_force, "multisine, same power", MULTISINE_COLOR),
    )
    for force, label, colour in profiles:
        states = simulate_samples(params, eps, start, force[:-1], np.diff(t), 4)
        axes[0].step(t, force, where="post", lw=0.7, color=colour, label=label)
        axes[1].plot(t, states[:, 0], lw=0.9, color=colour, label=label)
        axes[2].plot(t, states[:, 1] - np.pi, lw=0.9, color=colour, label=label)
    for ax, label in zip(
        axes, ("force F [N]", "cart x [m] (prior)", "θ − π [rad] (prior)"), strict=True
    ):
        ax.set_ylabel(label)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[2].set_xlabel("time t [s]")


def _draw_predicted(ax: Axes, excitation: Excitation) -> None:
    """Predicted standard deviations over the prior values, design beside multisine."""
    names = excitation.design.names
    x = np.arange(len(names))
    values = parameter_vector(excitation.prior)[[PARAMETERS.index(n) for n in names]]
    scale = np.where(np.abs(values) > 0, np.abs(values), 1.0)
    ax.bar(x - 0.2, excitation.design.std / scale, 0.4, color=DESIGN_COLOR, label="design")
    ax.bar(x + 0.2, excitation.reference.std / scale, 0.4, color=MULTISINE_COLOR, label="multisine")
    ax.set_yscale("log")
    ax.set_xticks(x, [_short(n) for n in names], fontsize=8)
    ax.set_ylabel("predicted std / prior value")
    ax.legend(fontsize=8)
