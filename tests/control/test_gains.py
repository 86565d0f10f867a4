"""The gains table's law and ``gains.csv``."""

from __future__ import annotations

import numpy as np
import pytest

from cartpend_ocp.control.gains import GAINS_HEADER, GainTable
from cartpend_ocp.control.tvlqr import design


def test_the_header_is_the_documented_one():
    assert GAINS_HEADER == "t,x,theta,dx,dtheta,F,k_x,k_theta,k_dx,k_dtheta"


def test_law_clips_and_holds_after_the_last_row():
    table = GainTable(
        t=np.array([0.0, 0.1]),
        reference=np.zeros((2, 4)),
        feedforward=np.array([1.0, 2.0]),
        gains=np.array([[10.0, 0, 0, 0], [1.0, 0, 0, 0]]),
        period=0.1,
        force_limit=5.0,
        final_time=0.1,
    )
    s = np.array([[0.2, 0, 0, 0], [-1.0, 0, 0, 0], [0.5, 0, 0, 0], [0.5, 0, 0, 0]])
    forces = table.law(np.array([0.05, 0.05, 0.1, 7.0]), s)
    np.testing.assert_allclose(forces, [-1.0, 5.0, 1.5, 1.5])
    assert table.law(np.array([-3.0]), s[:1])[0] == pytest.approx(-1.0)  # before: row 0


def test_gains_csv_round_trips_bit_for_bit(tmp_path, kelly):
    scenario, solution = kelly
    table = design(solution.trajectory, scenario.model.to_model(), scenario.limits.force)
    path = tmp_path / "gains.csv"
    path.write_text(table.to_csv())
    lines = path.read_text().splitlines()
    assert lines[0] == GAINS_HEADER and len(lines) == table.rows + 1
    assert all(len(line.split(",")) == 10 for line in lines[1:])
    back = GainTable.read_csv(path, table.force_limit, table.final_time)
    for name in ("t", "reference", "feedforward", "gains"):
        np.testing.assert_array_equal(getattr(back, name), getattr(table, name))
    assert back.period == pytest.approx(table.period, rel=1e-12)
    assert back.t[-1] >= solution.final_time  # from 0 to at least the final time


def test_a_table_with_another_header_or_uneven_rows_is_refused():
    good = "t,x,theta,dx,dtheta,F,k_x,k_theta,k_dx,k_dtheta\n"
    row = ",".join(["0"] * 9)
    with pytest.raises(ValueError, match="line 1: the header"):
        GainTable.from_csv_text("t,x,theta,F\n0,0,0,0\n", 30.0, 1.0)
    with pytest.raises(ValueError, match="not uniformly spaced"):
        GainTable.from_csv_text(good + f"0,{row}\n0.1,{row}\n0.3,{row}\n", 30.0, 1.0)
