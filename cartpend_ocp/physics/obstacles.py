"""Obstacles in the pendulum's plane and exact distances from the rod to them.

Two shapes: axis-aligned boxes and circles, in the frame of ``docs/model.md`` (x along the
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
    return _box_along(obstacle, x0, y0, x1, y1)


def rod_distance(obstacle: Obstacle, bob_length: float, states: np.ndarray) -> np.ndarray:
    """Signed distance [m] of the rod (pivot to bob) to an obstacle for states (K, 4)."""
    states = np.atleast_2d(states)
    x, theta = states[:, 0], states[:, 1]
    bob = (x + bob_length * np.sin(theta), bob_length * np.cos(theta))
    return segment_distance(obstacle, (x, np.zeros_like(x)), bob)


def _closest_parameter(
    x0: np.ndarray, y0: np.ndarray, x1: np.ndarray, y1: np.ndarray, cx: float, cy: float
) -> np.ndarray:
    """Parameter ``u in [0, 1]`` of the segment point closest to ``(cx, cy)``."""
    ex, ey = x1 - x0, y1 - y0
    length2 = ex**2 + ey**2
    safe = np.where(length2 > 0, length2, 1.0)
    u = ((cx - x0) * ex + (cy - y0) * ey) / safe
    return np.clip(np.where(length2 > 0, u, 0.0), 0.0, 1.0)


def _box_along(
    box: Box, x0: np.ndarray, y0: np.ndarray, x1: np.ndarray, y1: np.ndarray
) -> np.ndarray:
    """Least signed distance to ``box`` along segments, exact.

    The signed distance to a convex set is convex along a segment, and for a box it is, piece
    by piece, linear (beside a face, and inside), or the distance to a corner. Its minimum is
    therefore at an end, where the segment crosses a line on which the distance changes form
    (the four edge lines, the two axes, and inside the four lines where the depth below two
    faces is equal), or at a corner's projection onto the segment: 16 candidates.
    """
    (x_min, x_max), (y_min, y_max) = box.x, box.y
    cx, cy = 0.5 * (x_min + x_max), 0.5 * (y_min + y_max)
    hx, hy = 0.5 * (x_max - x_min), 0.5 * (y_max - y_min)
    ex, ey = x1 - x0, y1 - y0
    candidates = [np.zeros_like(x0), np.ones_like(x0)]
    candidates += [_crossing(x0, ex, c) for c in (x_min, x_max, cx)]
    candidates += [_crossing(y0, ey, c) for c in (y_min, y_max, cy)]
    for sx in (1.0, -1.0):  # sx (x - cx) - sy (y - cy) = hx - hy
        for sy in (1.0, -1.0):
            offset = sx * (x0 - cx) - sy * (y0 - cy)
            candidates.append(_crossing(offset, sx * ex - sy * ey, hx - hy))
    candidates += [_closest_parameter(x0, y0, x1, y1, vx, vy) for vx, vy in box.vertices]
    u = np.stack(candidates)  # (16, K)
    return np.min(box.point_distance(x0 + u * ex, y0 + u * ey), axis=0)


def _crossing(start: np.ndarray, step: np.ndarray, value: float) -> np.ndarray:
    """Parameter ``u in [0, 1]`` where ``start + u step`` equals ``value``.

    0 if it never does on the segment: the ends are candidates anyway.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        u = (value - start) / step
    return np.where(np.isfinite(u) & (u >= 0.0) & (u <= 1.0), u, 0.0)
