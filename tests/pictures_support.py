"""Synthetic trajectories and run directories for the picture tests (no solver needed)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from cartpend_ocp.physics.trajectory import Phase, Trajectory
from cartpend_ocp.scenario.loading import load_scenario
from cartpend_ocp.scenario.schema import Scenario

ROOT = Path(__file__).resolve().parents[1]
COURSE = ROOT / "configs" / "obstacle_course.yaml"


def course() -> Scenario:
    """The shipped obstacle course."""
    return load_scenario(COURSE)


def smooth_move(
    scenario: Scenario,
    duration: float = 2.0,
    lift: float = 1.45,
    nodes: int = 81,
    label: str = "optimal",
    phases: bool = False,
) -> Trajectory:
    """Start to goal in ``duration`` [s], the rod swung up by ``lift`` [rad] on the way.

    Cart: a quintic rest-to-rest move; angle: ``pi - lift sin^2(pi t / T)``; the force is
    ``(M + m) xdd`` (not the true dynamics: only the pictures are under test here).
    """
    x0, x1 = scenario.task.start.x, scenario.task.goal.x
    t = np.linspace(0.0, duration, nodes)
    u = t / duration
    x = x0 + (x1 - x0) * (10 * u**3 - 15 * u**4 + 6 * u**5)
    dx = (x1 - x0) / duration * (30 * u**2 - 60 * u**3 + 30 * u**4)
    ddx = (x1 - x0) / duration**2 * (60 * u - 180 * u**2 + 120 * u**3)
    theta = math.pi - lift * np.sin(math.pi * u) ** 2
    dtheta = -lift * math.pi / duration * np.sin(2 * math.pi * u)
    mass = scenario.model.cart_mass + scenario.model.pendulum_mass
    spans = ()
    if phases:
        third = duration / 3
        spans = tuple(
            Phase(name, k * third, (k + 1) * third)
            for k, name in enumerate(("raise", "carry", "lower"))
        )
    return Trajectory(t, np.column_stack([x, theta, dx, dtheta]), mass * ddx, spans, label)


def write_run(
    run_dir: Path,
    scenario: Scenario,
    optimal: Trajectory,
    analytic: Trajectory,
    summary: dict | None = None,
) -> Path:
    """A run directory in the layout of docs/run-directory.md from given trajectories."""
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "config.yaml").write_text(scenario.to_yaml())
    optimal.write_csv(run_dir / "trajectory.csv")
    analytic.write_csv(run_dir / "analytic.csv")
    summary = summary or {"name": scenario.name, "status": "solved"}
    summary.setdefault("analytic", {})["phases"] = [
        {"name": p.name, "start": p.start, "end": p.end} for p in analytic.phases
    ]
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    return run_dir


def synthetic_run(run_dir: Path) -> Path:
    """A run directory of the obstacle course with two made-up trajectories."""
    scenario = course()
    optimal = smooth_move(scenario, duration=1.6, lift=1.5, label="optimal")
    analytic = smooth_move(scenario, duration=2.4, lift=1.35, label="analytic", phases=True)
    return write_run(run_dir, scenario, optimal, analytic)


def image_array(path: Path, frame: int = 0) -> np.ndarray:
    """The RGB pixels (H, W, 3) of an image file's frame."""
    from PIL import Image

    with Image.open(path) as image:
        image.seek(frame)
        return np.asarray(image.convert("RGB"))


def assert_real_image(path: Path, size: tuple[int, int] | None = None, frame: int = 0) -> None:
    """``path`` opens as an image of ``size`` (width, height) with non-trivial content."""
    pixels = image_array(path, frame)
    height, width, _ = pixels.shape
    if size is not None:
        assert (width, height) == size
    inked = np.any(pixels < 200, axis=2).mean()
    colours = np.unique(pixels.reshape(-1, 3)[::7], axis=0).shape[0]
    assert 0.01 < inked < 0.6, f"{path}: {inked:.1%} of the pixels are inked"
    assert colours > 20, f"{path}: only {colours} distinct colours"


def colour_fraction(pixels: np.ndarray, colour: str, tolerance: int = 30) -> float:
    """Fraction of pixels within ``tolerance`` (per channel) of a ``#rrggbb`` colour."""
    return float(colour_mask(pixels, colour, tolerance).mean())


def colour_mask(pixels: np.ndarray, colour: str, tolerance: int = 30) -> np.ndarray:
    """Boolean (H, W) mask of the pixels near a ``#rrggbb`` colour."""
    rgb = np.array([int(colour[i : i + 2], 16) for i in (1, 3, 5)])
    return np.all(np.abs(pixels.astype(int) - rgb) <= tolerance, axis=2)
