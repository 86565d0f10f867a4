"""Rig logs (``docs/identification.md``): the CSV ``t,x,theta,F`` read, checked and held.

:func:`read_log` and :func:`parse_log` return a :class:`RigLog` or raise :class:`LogError`
with one line per problem, each naming the file and the line (``run.csv: line 17: 'theta' is
not a number: 'abc'``). :func:`check_log` then judges a log against what is asked of it: enough
samples for the parameters, a continuous angle, the cart on the scenario's rail.
"""

from __future__ import annotations

import io
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from cartpend_ocp.physics.files import read_limited

LOG_COLUMNS: tuple[str, ...] = ("t", "x", "theta", "F")
"""The columns a log must have (further columns may follow and are ignored)."""
SAMPLES_PER_UNKNOWN = 10
"""A fit needs at least this many samples per unknown (the estimated parameters and the four
initial states)."""
MAX_PROBLEMS = 10
"""Problems listed one by one; beyond them a count."""
MAX_LOG_BYTES = 16 * 2**20
"""The largest log file read [bytes]: 16 MiB, about 400,000 samples of four columns (over half
an hour at 200 Hz); a larger file is refused before it is parsed."""


class LogError(ValueError):
    """A log that cannot be used; ``problems`` holds one line per problem."""

    def __init__(self, problems: list[str]) -> None:
        self.problems = problems
        super().__init__("\n".join(problems))


@dataclass(frozen=True, eq=False)
class RigLog:
    """A logged run: measured positions and the force held on each sample.

    Attributes
    ----------
    t : (K,) sample times [s], strictly increasing.
    x : (K,) measured cart position [m].
    theta : (K,) measured angle [rad], continuous (``docs/model.md`` convention).
    force : (K,) force [N] applied on ``[t[k], t[k+1])``; the last entry is not used.
    source : where it came from (a file name), for messages.
    first_line : file line number of sample 0 (2 for a file; 0 when not from a file).
    """

    t: np.ndarray
    x: np.ndarray
    theta: np.ndarray
    force: np.ndarray
    source: str = "<log>"
    first_line: int = 0

    def __post_init__(self) -> None:
        arrays = [np.asarray(getattr(self, n), dtype=float).ravel() for n in ("t", "x", "theta")]
        force = np.asarray(self.force, dtype=float).ravel()
        if any(a.shape != arrays[0].shape for a in [*arrays, force]):
            raise ValueError(f"{self.source}: t, x, theta and F must have the same length")
        for name, values in zip(("t", "x", "theta"), arrays, strict=True):
            object.__setattr__(self, name, values)
        object.__setattr__(self, "force", force)

    @property
    def samples(self) -> int:
        """Number of samples K."""
        return int(self.t.size)

    @property
    def duration(self) -> float:
        """Last minus first sample time [s]."""
        return float(self.t[-1] - self.t[0])

    @property
    def intervals(self) -> np.ndarray:
        """Sample intervals (K-1,) [s]."""
        return np.diff(self.t)

    @property
    def measured(self) -> np.ndarray:
        """Measurements (K, 2): columns x [m] and theta [rad]."""
        return np.column_stack([self.x, self.theta])

    def line(self, k: int) -> int:
        """File line number of sample ``k`` (or ``k`` itself when not from a file)."""
        return self.first_line + k if self.first_line else k

    def where(self, k: int) -> str:
        """``source: line N`` (or ``source: sample N``) of sample ``k``, for messages."""
        return f"{self.source}: {'line' if self.first_line else 'sample'} {self.line(k)}"

    def part(self, start: int, stop: int) -> RigLog:
        """Samples ``start`` to ``stop - 1`` as a log of their own (same file lines)."""
        first = self.first_line + start if self.first_line else 0
        return replace(
            self,
            t=self.t[start:stop],
            x=self.x[start:stop],
            theta=self.theta[start:stop],
            force=self.force[start:stop],
            first_line=first,
        )

    def to_csv(self) -> str:
        """The ``t,x,theta,F`` text."""
        buf = io.StringIO()
        data = np.column_stack([self.t, self.x, self.theta, self.force])
        np.savetxt(buf, data, delimiter=",", header=",".join(LOG_COLUMNS), comments="", fmt="%.10g")
        return buf.getvalue()


def read_log(path: str | Path, max_bytes: int | None = None) -> RigLog:
    """Read a log file; raises :class:`LogError` naming the file and the line of each problem.

    A file larger than ``max_bytes`` (default :data:`MAX_LOG_BYTES`) is refused before
    anything is parsed (at most that many bytes and one more are read, so a device or a pipe
    without end is refused too).
    """
    path = Path(path)
    max_bytes = MAX_LOG_BYTES if max_bytes is None else max_bytes
    try:
        text = read_limited(path, max_bytes, "rig log")
    except FileNotFoundError:
        raise LogError([f"{path}: no such file"]) from None
    except IsADirectoryError:
        raise LogError([f"{path}: is a folder, not a log file"]) from None
    except OSError as err:
        raise LogError([f"{path}: cannot be read ({err.strerror or err})"]) from None
    except UnicodeDecodeError:
        raise LogError([f"{path}: cannot be read (not a UTF-8 text file)"]) from None
    except ValueError as err:  # larger than max_bytes
        raise LogError([f"{err} (split it)"]) from None
    return parse_log(text, source=str(path))


def parse_log(text: str, source: str = "<log>") -> RigLog:
    """Parse log text: a header naming at least ``t,x,theta,F``, then one sample per line.

    Raises
    ------
    LogError
        A missing column (line 1), a row with the wrong number of fields, text, NaN or
        infinity in a used column, times that do not increase strictly, no data.
    """
    lines = text.removeprefix("\ufeff").splitlines()
    columns = _header_columns(lines[0] if lines else "", source)
    problems: list[str] = []
    rows, numbers = [], []
    for number, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        values = _row_values(line, number, columns, source, problems)
        if values is not None:
            rows.append(values)
            numbers.append(number)
    if not rows and not problems:
        problems.append(f"{source}: has a header but no samples")
    if problems:
        raise LogError(_capped(problems))
    data = np.array(rows)
    _check_times(data[:, 0], numbers, source)
    if numbers[-1] - numbers[0] != len(numbers) - 1:
        raise LogError([f"{source}: line {_first_gap(numbers)}: blank line inside the samples"])
    return RigLog(data[:, 0], data[:, 1], data[:, 2], data[:, 3], source, numbers[0])


def _header_columns(header: str, source: str) -> dict[str, int]:
    """Positions of the four used columns in the header; refuses a missing one."""
    names = [name.strip() for name in header.split(",")]
    missing = [name for name in LOG_COLUMNS if name not in names]
    if missing:
        shown = ", ".join(repr(m) for m in missing)
        raise LogError(
            [f"{source}: line 1: missing column {shown} (the header must name t,x,theta,F)"]
        )
    return {name: names.index(name) for name in LOG_COLUMNS} | {"": len(names)}


def _row_values(
    line: str, number: int, columns: dict[str, int], source: str, problems: list[str]
) -> list[float] | None:
    """The four used values of one row, or None after appending its problems."""
    fields = line.split(",")
    if len(fields) != columns[""]:
        problems.append(
            f"{source}: line {number}: expected {columns['']} fields, got {len(fields)}"
        )
        return None
    values, bad = [], False
    for name in LOG_COLUMNS:
        raw = fields[columns[name]].strip()
        try:
            value = float(raw)
        except ValueError:
            problems.append(f"{source}: line {number}: {name!r} is not a number: {raw[:30]!r}")
            bad = True
            continue
        if not np.isfinite(value):
            problems.append(f"{source}: line {number}: {name!r} is {raw}, not a finite number")
            bad = True
        values.append(value)
    return None if bad else values


def _check_times(t: np.ndarray, numbers: list[int], source: str) -> None:
    steps = np.diff(t)
    bad = np.flatnonzero(steps <= 0)
    if bad.size:
        problems = [
            f"{source}: line {numbers[k + 1]}: t = {t[k + 1]:g} s does not increase "
            f"(line {numbers[k]} has t = {t[k]:g} s)"
            for k in bad
        ]
        raise LogError(_capped(problems))


def _first_gap(numbers: list[int]) -> int:
    gaps = np.flatnonzero(np.diff(numbers) != 1)
    return numbers[int(gaps[0])] + 1


def _capped(problems: list[str]) -> list[str]:
    if len(problems) <= MAX_PROBLEMS:
        return problems
    return [*problems[:MAX_PROBLEMS], f"... and {len(problems) - MAX_PROBLEMS} more problems"]


# --- fitness for a fit ----------------------------------------------------------------------
def minimum_samples(n_estimated: int) -> int:
    """Samples a fit needs for ``n_estimated`` parameters (plus the four initial states)."""
    return SAMPLES_PER_UNKNOWN * (n_estimated + 4)


def check_log(
    log: RigLog,
    *,
    n_estimated: int,
    rail: tuple[float, float] | None = None,
    fit_fraction: float = 1.0,
    allow_off_rail: bool = False,
) -> None:
    """Refuse a log that cannot give the fit asked of it.

    Parameters
    ----------
    log : the log.
    n_estimated : number of parameters to estimate.
    rail : the scenario's rail bounds on x [m]; None skips the check.
    fit_fraction : share of the samples fitted (the rest validates).
    allow_off_rail : fit a log whose cart leaves the rail (the caller reports it).

    Raises
    ------
    LogError
        Too few samples, a jump of more than pi in theta between samples (a wrapped angle),
        or the cart outside the rail: one line each, with the line number.
    """
    problems = []
    fitted, needed = int(np.floor(fit_fraction * log.samples)), minimum_samples(n_estimated)
    if fitted < needed:
        problems.append(
            f"{log.source}: {fitted} samples to fit, too few for {n_estimated} parameters and "
            f"4 initial states (needs at least {needed})"
        )
    jumps = np.flatnonzero(np.abs(np.diff(log.theta)) > np.pi)
    if jumps.size:
        k = int(jumps[0]) + 1
        problems.append(
            f"{log.where(k)}: theta jumps by {log.theta[k] - log.theta[k - 1]:+.3g} rad: the "
            "angle must be continuous (unwrapped)"
        )
    if rail is not None and not allow_off_rail:
        problems.extend(rail_problems(log, rail))
    if problems:
        raise LogError(problems)


def rail_problems(log: RigLog, rail: tuple[float, float]) -> list[str]:
    """One line if the logged cart leaves ``rail`` [m]: the first sample off it and how far."""
    low, high = rail
    off = np.flatnonzero((log.x < low) | (log.x > high))
    if not off.size:
        return []
    k = int(off[0])
    worst = float(max(low - log.x.min(), log.x.max() - high))
    return [
        f"{log.where(k)}: x = {log.x[k]:.4g} m is off the rail [{low:g}, {high:g}] "
        f"({off.size} samples off, up to {worst * 1000:.1f} mm): not fitted"
    ]
