"""One type for every trajectory: guesses, analytic solutions, optimal solutions, dense samples.

A :class:`Trajectory` holds node times, states and the force, how to interpolate between the
nodes, and (for the analytic solution) its phase boundaries. It reads and writes the
``t,x,theta,dx,dtheta,F`` CSV of ``docs/run-directory.md``, where ``F`` in row k is held constant on
``[t_k, t_k+1)`` and the last row repeats it.
"""

from __future__ import annotations

import io
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from cartpend_ocp.physics.files import MEBIBYTE, read_limited
from cartpend_ocp.physics.model import FORCE_NAME, STATE_NAMES
from cartpend_ocp.physics.obstacles import rod_distance

CSV_HEADER = ",".join(("t", *STATE_NAMES, FORCE_NAME))
MAX_CSV_BYTES = 8 * MEBIBYTE
"""Largest trajectory CSV read (a warm start): some 70,000 rows at 17 digits, where a run
writes at most 5001; a larger file would take many seconds and much memory to parse."""

REFINE = 1000
"""Samples per grid step around the least one in :meth:`Trajectory.least_over`."""
StateSampler = Callable[[np.ndarray], np.ndarray]
"""Maps times (K,) [s] to states (K, 4)."""


@dataclass(frozen=True)
class Phase:
    """A named time span ``[start, end]`` [s] of a trajectory (e.g. the analytic 'raise')."""

    name: str
    start: float
    end: float


@dataclass(frozen=True, eq=False)
class Trajectory:
    """States and force on a time grid.

    Attributes
    ----------
    t : (K,) node times [s], strictly increasing.
    states : (K, 4) states ``(x, theta, dx, dtheta)`` at the nodes [m, rad, m/s, rad/s].
    force : (K,) force [N]; ``force[k]`` acts on ``[t[k], t[k+1])``, the last entry repeats.
    phases : named time spans, empty where none apply.
    label : a short name for legends (``"optimal"``, ``"analytic"``...).
    sampler : optional exact interpolant (the collocation polynomial, or the analytic
        solution's own dense output); without it states are interpolated by cubic Hermite
        splines on the node derivatives where those are known, else linearly.
    """

    t: np.ndarray
    states: np.ndarray
    force: np.ndarray
    phases: tuple[Phase, ...] = ()
    label: str = ""
    sampler: StateSampler | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float).ravel()
        states = np.asarray(self.states, dtype=float)
        force = np.asarray(self.force, dtype=float).ravel()
        if states.shape != (t.size, 4) or force.shape != t.shape:
            raise ValueError(
                f"trajectory: t {t.shape}, states {states.shape} and force {force.shape} "
                "do not match (expected (K,), (K, 4), (K,))"
            )
        _check_values(t, states, force)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "states", states)
        object.__setattr__(self, "force", force)

    # --- views ------------------------------------------------------------------------------
    @property
    def duration(self) -> float:
        """Final minus initial time [s]."""
        return float(self.t[-1] - self.t[0])

    @property
    def initial(self) -> np.ndarray:
        """First state (4,)."""
        return self.states[0]

    @property
    def final(self) -> np.ndarray:
        """Last state (4,)."""
        return self.states[-1]

    def column(self, name: str) -> np.ndarray:
        """A state column by name (``"x"``, ``"theta"``...) or ``"F"`` or ``"t"``."""
        if name == "t":
            return self.t
        if name == FORCE_NAME:
            return self.force
        return self.states[:, STATE_NAMES.index(name)]

    def with_label(self, label: str) -> Trajectory:
        """A copy under another label."""
        return replace(self, label=label)

    # --- sampling ---------------------------------------------------------------------------
    def force_at(self, t: np.ndarray | float) -> np.ndarray:
        """Piecewise-constant force at times ``t`` [N] (zero-order hold)."""
        idx = np.searchsorted(self.t, np.asarray(t, dtype=float), side="right") - 1
        return self.force[np.clip(idx, 0, self.t.size - 1)]

    def state_at(self, t: np.ndarray | float) -> np.ndarray:
        """States at times ``t`` (K,) -> (K, 4), clipped to the trajectory's span."""
        times = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), self.t[0], self.t[-1])
        if self.sampler is not None:
            return np.asarray(self.sampler(times), dtype=float).reshape(times.size, 4)
        return _hermite(self.t, self.states, times)

    def least_over(self, function: Callable[[np.ndarray], np.ndarray], times: np.ndarray) -> float:
        """Least of ``function(states (K, 4)) -> (K,)`` along the trajectory.

        On ``times`` (increasing), then every 1/:data:`REFINE` of the steps on either side of the
        least sample. A rod's distance to a box has kinks in time, so a grid alone misses a little
        of the least clearance, in proportion to its spacing.
        """
        times = np.asarray(times, dtype=float)
        values = function(self.state_at(times))
        k = int(np.argmin(values))
        around = np.linspace(times[max(k - 1, 0)], times[min(k + 1, times.size - 1)], REFINE + 1)
        return float(min(values[k], np.min(function(self.state_at(around)))))

    def least_clearance(self, obstacles: tuple, rod_length: float, times: np.ndarray) -> float:
        """Least signed distance [m] of the rod to any of ``obstacles``, inf without any.

        The rod runs from the pivot to the bob (``rod_length`` [m]); the least is found by
        :meth:`least_over`.
        """
        return min(
            (
                self.least_over(lambda s, o=o: rod_distance(o, rod_length, s), times)
                for o in obstacles
            ),
            default=float("inf"),
        )

    def least_rail_margin(self, rail: tuple[float, float], times: np.ndarray) -> float:
        """Least distance [m] of the cart inside ``rail`` by :meth:`least_over`.

        Negative by the largest excursion.
        """
        lo, hi = rail
        return self.least_over(lambda s: np.minimum(s[:, 0] - lo, hi - s[:, 0]), times)

    def resample(self, t: np.ndarray) -> Trajectory:
        """The trajectory on a new grid (force by zero-order hold, states interpolated)."""
        t = np.asarray(t, dtype=float)
        return replace(self, t=t, states=self.state_at(t), force=self.force_at(t))

    def time_scaled(self, duration: float) -> Trajectory:
        """The same path traversed in ``duration`` [s]: times scaled, rates rescaled.

        Only a guess: forces are scaled by ``k^2`` as for the inertial terms, which is exact
        without gravity and approximate with it.
        """
        k = self.duration / duration
        states = self.states * np.array([1.0, 1.0, k, k])
        return Trajectory(
            t=self.t[0] + (self.t - self.t[0]) / k,
            states=states,
            force=self.force * k**2,
            phases=tuple(
                Phase(
                    p.name,
                    self.t[0] + (p.start - self.t[0]) / k,
                    self.t[0] + (p.end - self.t[0]) / k,
                )
                for p in self.phases
            ),
            label=self.label,
        )

    # --- CSV ---------------------------------------------------------------------------------
    def to_csv(self) -> str:
        """The ``t,x,theta,dx,dtheta,F`` text (``docs/run-directory.md``)."""
        buf = io.StringIO()
        data = np.column_stack([self.t, self.states, self.force])
        np.savetxt(buf, data, delimiter=",", header=CSV_HEADER, comments="", fmt="%.17g")
        return buf.getvalue()

    def write_csv(self, path: str | Path) -> None:
        """Write :meth:`to_csv` to ``path``."""
        Path(path).write_text(self.to_csv())

    @classmethod
    def read_csv(cls, path: str | Path, label: str = "") -> Trajectory:
        """Read a trajectory CSV; raises ``ValueError`` naming the file and the problem.

        A file larger than :data:`MAX_CSV_BYTES` is refused before it is parsed.
        """
        try:
            text = read_limited(path, MAX_CSV_BYTES, "trajectory CSV")
        except (OSError, UnicodeDecodeError) as err:
            reason = getattr(err, "strerror", None) or "not a text file"
            raise ValueError(f"{path}: cannot be read ({reason})") from None
        return cls.from_csv_text(text, label=label, source=str(path))

    @classmethod
    def from_csv_text(cls, text: str, label: str = "", source: str = "<csv>") -> Trajectory:
        """Parse CSV text with the ``t,x,theta,dx,dtheta,F`` header."""
        lines = text.strip().splitlines()
        if not lines or lines[0].replace(" ", "") != CSV_HEADER:
            raise ValueError(f"{source}: line 1: header must be '{CSV_HEADER}'")
        rows = []
        for number, line in enumerate(lines[1:], start=2):
            try:
                values = [float(v) for v in line.split(",")]
            except ValueError:
                shown = line if len(line) <= 60 else line[:57] + "..."
                raise ValueError(f"{source}: line {number}: not a number in '{shown}'") from None
            if len(values) != 6:
                raise ValueError(f"{source}: line {number}: expected 6 values, got {len(values)}")
            if not np.all(np.isfinite(values)):
                raise ValueError(f"{source}: line {number}: NaN or infinite value")
            rows.append(values)
        if len(rows) < 2:
            raise ValueError(f"{source}: needs at least 2 rows of data, got {len(rows)}")
        data = np.array(rows)
        if np.any(np.diff(data[:, 0]) <= 0):
            bad = int(np.argmax(np.diff(data[:, 0]) <= 0)) + 3
            raise ValueError(f"{source}: line {bad}: times must increase strictly")
        return cls(t=data[:, 0], states=data[:, 1:5], force=data[:, 5], label=label)


def _check_values(t: np.ndarray, states: np.ndarray, force: np.ndarray) -> None:
    """Refuse non-finite entries and times that do not increase, naming the first."""
    for name, values in (("t", t), ("states", states), ("force", force)):
        bad = np.argwhere(~np.isfinite(values))
        if bad.size:
            index = ", ".join(str(int(i)) for i in bad[0])
            value = float(values[tuple(bad[0])])
            raise ValueError(f"trajectory: {name}[{index}] is {value!r}, not finite")
    if t.size < 2:
        raise ValueError(f"trajectory: needs at least 2 times, got {t.size}")
    steps = np.diff(t)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0)) + 1
        raise ValueError(
            f"trajectory: times must increase strictly, but t[{k}] = {float(t[k])!r} "
            f"follows t[{k - 1}] = {float(t[k - 1])!r}"
        )


def _hermite(t: np.ndarray, states: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Cubic Hermite interpolation of positions on the node rates; rates linearly."""
    idx = np.clip(np.searchsorted(t, times, side="right") - 1, 0, t.size - 2)
    h = t[idx + 1] - t[idx]
    u = ((times - t[idx]) / h)[:, None]
    lo, hi = states[idx], states[idx + 1]
    out = lo + u * (hi - lo)
    pos_lo, pos_hi = lo[:, :2], hi[:, :2]
    vel_lo, vel_hi = lo[:, 2:], hi[:, 2:]
    h00 = 2 * u**3 - 3 * u**2 + 1
    h10 = u**3 - 2 * u**2 + u
    h01 = -2 * u**3 + 3 * u**2
    h11 = u**3 - u**2
    hh = h[:, None]
    out[:, :2] = h00 * pos_lo + h10 * hh * vel_lo + h01 * pos_hi + h11 * hh * vel_hi
    return out
