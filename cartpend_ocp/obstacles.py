"""Obstacles in the pendulum's plane and exact distances from the rod to them.

Two shapes: axis-aligned boxes and circles, in the frame of ``CONTRACT.md`` §1 (x along the
rail, y up, the pivot at ``y = 0``). Distances here are numpy and exact; they are used to check
trajectories between collocation points and to initialise the optimiser's separating lines.

Signed distances are positive outside an obstacle and negative inside (minus the depth).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Box:
    """Axis-aligned rectangle ``x in [x_min, x_max]``, ``y in [y_min, y_max]`` [m]."""

    x: tuple[float, float]
    y: tuple[float, float]
    name: str = "box"

    @property
    def vertices(self) -> np.ndarray:
        """Corners (4, 2), counter-clockwise from lower left [m]."""
        (x0, x1), (y0, y1) = self.x, self.y
        return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])

    def describe(self) -> str:
        """Human description, e.g. ``box at x -0.05..0.05, y -1..-0.1``."""
        return f"box at x {self.x[0]:g}..{self.x[1]:g}, y {self.y[0]:g}..{self.y[1]:g}"

    def point_distance(self, px: np.ndarray, py: np.ndarray) -> np.ndarray:
        """Signed distance [m] of points to the box."""
        cx, cy = (self.x[0] + self.x[1]) / 2, (self.y[0] + self.y[1]) / 2
        hx, hy = (self.x[1] - self.x[0]) / 2, (self.y[1] - self.y[0]) / 2
        dx, dy = np.abs(px - cx) - hx, np.abs(py - cy) - hy
        outside = np.hypot(np.maximum(dx, 0.0), np.maximum(dy, 0.0))
        inside = np.minimum(np.maximum(dx, dy), 0.0)
        return outside + inside


@dataclass(frozen=True)
class Circle:
    """Disc of ``radius`` [m] about ``center`` ``(x, y)`` [m]."""

    center: tuple[float, float]
    radius: float
    name: str = "circle"

    def describe(self) -> str:
        """Human description, e.g. ``circle at (0.25, 0.2), r 0.05``."""
        return f"circle at ({self.center[0]:g}, {self.center[1]:g}), r {self.radius:g}"

    def point_distance(self, px: np.ndarray, py: np.ndarray) -> np.ndarray:
        """Signed distance [m] of points to the disc."""
        return np.hypot(px - self.center[0], py - self.center[1]) - self.radius


Obstacle = Box | Circle


def segment_distance(
    obstacle: Obstacle, p0: tuple[np.ndarray, np.ndarray], p1: tuple[np.ndarray, np.ndarray]
) -> np.ndarray:
    """Signed distance [m] from segments ``p0 -> p1`` to an obstacle, vectorised.

    Parameters
    ----------
    obstacle : the box or circle.
    p0, p1 : ``(x, y)`` arrays of shape (K,) for the segments' ends [m].

    Returns
    -------
    (K,) least signed distance over each segment: positive when clear, negative by the
    deepest penetration of the segment into the obstacle.
    """
    x0, y0 = (np.asarray(v, dtype=float) for v in p0)
    x1, y1 = (np.asarray(v, dtype=float) for v in p1)
    if isinstance(obstacle, Circle):
        u = _closest_parameter(x0, y0, x1, y1, *obstacle.center)
        return obstacle.point_distance(x0 + u * (x1 - x0), y0 + u * (y1 - y0))
    return _min_convex_along(obstacle.point_distance, x0, y0, x1, y1)


def rod_distance(obstacle: Obstacle, bob_length: float, states: np.ndarray) -> np.ndarray:
    """Signed distance [m] of the rod (pivot to bob) to an obstacle for states (K, 4)."""
    states = np.atleast_2d(states)
    x, theta = states[:, 0], states[:, 1]
    bob = (x + bob_length * np.sin(theta), bob_length * np.cos(theta))
    return segment_distance(obstacle, (x, np.zeros_like(x)), bob)


def _closest_parameter(x0, y0, x1, y1, cx, cy) -> np.ndarray:
    """Parameter ``u in [0, 1]`` of the segment point closest to ``(cx, cy)``."""
    ex, ey = x1 - x0, y1 - y0
    length2 = ex**2 + ey**2
    safe = np.where(length2 > 0, length2, 1.0)
    u = ((cx - x0) * ex + (cy - y0) * ey) / safe
    return np.clip(np.where(length2 > 0, u, 0.0), 0.0, 1.0)


def _min_convex_along(sdf, x0, y0, x1, y1, iterations: int = 60) -> np.ndarray:
    """Minimum of a convex signed-distance function along segments (ternary search).

    The signed distance to a convex set is convex, so its restriction to a segment is a convex
    function of the parameter, and shrinking the bracket by a third each step converges to the
    true minimum (to ``(2/3)^60 ~ 3e-11`` of the segment).
    """
    lo, hi = np.zeros_like(x0), np.ones_like(x0)

    def at(u: np.ndarray) -> np.ndarray:
        return sdf(x0 + u * (x1 - x0), y0 + u * (y1 - y0))

    for _ in range(iterations):
        a, b = (2 * lo + hi) / 3, (lo + 2 * hi) / 3
        left = at(a) <= at(b)
        hi = np.where(left, b, hi)
        lo = np.where(left, lo, a)
    ends = np.minimum(at(np.zeros_like(x0)), at(np.ones_like(x0)))
    return np.minimum(at((lo + hi) / 2), ends)
