"""The gains table: the rig's controller, one row per sample, and the law it applies.

Row ``i``, at ``t_i = i h`` (``h`` the controller period), holds the reference state ``s_i``,
the feedforward force ``F_i`` and the gain row ``K_i``; on ``[t_i, t_i+1)`` the rig applies

    F = clip(F_i - K_i . (s(t_i) - s_i), -force_limit, force_limit)

with ``s(t_i)`` its measured state, and after the last row that row holds. ``gains.csv`` is the
table as text, header :data:`GAINS_HEADER` (``docs/tracking.md``).
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cartpend_ocp.physics.model import FORCE_NAME, STATE_NAMES

GAINS_HEADER = ",".join(("t", *STATE_NAMES, FORCE_NAME, *(f"k_{n}" for n in STATE_NAMES)))
"""``t,x,theta,dx,dtheta,F,k_x,k_theta,k_dx,k_dtheta``."""
ROW_TOLERANCE = 1e-9
"""A time within this many periods below a row's time counts as that row (rounding)."""


@dataclass(frozen=True, eq=False)
class GainTable:
    """The rig's controller: one row per sample, and its law.

    Attributes
    ----------
    t : (n,) sample times ``i * period`` [s].
    reference : (n, 4) reference states ``s_i`` [m, rad, m/s, rad/s].
    feedforward : (n,) feedforward forces ``F_i`` [N].
    gains : (n, 4) gain rows ``K_i`` [N/m, N/rad, N s/m, N s/rad].
    period : the controller period [s].
    force_limit : the clip of the law [N].
    final_time : the plan's final time T [s] (rows after it hold the goal).
    """

    t: np.ndarray
    reference: np.ndarray
    feedforward: np.ndarray
    gains: np.ndarray
    period: float
    force_limit: float
    final_time: float

    @property
    def rows(self) -> int:
        """Number of rows n."""
        return self.t.size

    def index(self, t: np.ndarray | float) -> np.ndarray:
        """Row in force at times ``t`` [s]: ``floor(t / period)`` within ``[0, n - 1]``."""
        i = np.floor(np.asarray(t, dtype=float) / self.period + ROW_TOLERANCE).astype(int)
        return np.clip(i, 0, self.rows - 1)

    def law(self, t: np.ndarray | float, s: np.ndarray) -> np.ndarray:
        """``F = clip(F_i - K_i . (s - s_i), -limit, limit)`` [N] at times (K,), states (K, 4)."""
        i = self.index(t)
        deviation = np.asarray(s, dtype=float) - self.reference[i]
        force = self.feedforward[i] - np.sum(self.gains[i] * deviation, axis=-1)
        return np.clip(force, -self.force_limit, self.force_limit)

    def to_csv(self) -> str:
        """The ``gains.csv`` text: header :data:`GAINS_HEADER`, one row per sample.

        Every number has 17 significant digits: it reads back bit for bit.
        """
        buf = io.StringIO()
        data = np.column_stack([self.t, self.reference, self.feedforward, self.gains])
        np.savetxt(buf, data, delimiter=",", header=GAINS_HEADER, comments="", fmt="%.17g")
        return buf.getvalue()

    @classmethod
    def from_csv_text(
        cls, text: str, force_limit: float, final_time: float, source: str = "<csv>"
    ) -> GainTable:
        """Read ``gains.csv`` text (the limit and the plan's final time are not in it).

        Raises
        ------
        ValueError
            For another header, fewer than two rows, or times that are not uniform.
        """
        lines = text.strip().splitlines()
        if not lines or lines[0].replace(" ", "") != GAINS_HEADER:
            raise ValueError(f"{source}: line 1: the header must be '{GAINS_HEADER}'")
        data = np.loadtxt(lines[1:], delimiter=",", ndmin=2)
        if data.shape[0] < 2 or data.shape[1] != 10:
            raise ValueError(f"{source}: needs at least two rows of 10 numbers")
        period = float(data[1, 0] - data[0, 0])
        if not np.allclose(np.diff(data[:, 0]), period, rtol=1e-9, atol=1e-12):
            raise ValueError(f"{source}: the rows' times are not uniformly spaced")
        t, ref, ff, k = data[:, 0], data[:, 1:5], data[:, 5], data[:, 6:10]
        return cls(t, ref, ff, k, period, force_limit, final_time)

    @classmethod
    def read_csv(cls, path: str | Path, force_limit: float, final_time: float) -> GainTable:
        """Read a ``gains.csv`` file (see :meth:`from_csv_text`)."""
        return cls.from_csv_text(Path(path).read_text(), force_limit, final_time, str(path))
