"""The markdown report: one row per trajectory, violations as numbers, pictures linked."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from pictures_support import course, smooth_move, write_run

from cartpend_ocp.runs import report

SUMMARY = {
    "name": "obstacle-course",
    "status": "solved",
    "objective": 12.5,
    "final_time": 1.6,
    "max_abs_force": 21.0,
    "min_clearance": 0.0201,
    "rail_margin": 0.0004,
    "verification": {
        "passed": True,
        "max_defect": 2e-7,
        "min_clearance": 0.0201,
        "rail_margin": 0.0004,
        "boundary_error": 0.0,
        "interval_defects": [0.0],
    },
    "analytic": {
        "duration": 0.96,
        "objective": 78.2,
        "max_abs_force": 31.0,
        "rail_margin": -2.5714,
        "min_clearance": -0.0119,
        "feasible": False,
    },
}


@pytest.fixture
def run_dir(tmp_path) -> Path:
    scenario = course()
    optimal = smooth_move(scenario, duration=1.6, label="optimal")
    analytic = smooth_move(scenario, duration=2.4, label="analytic", phases=True)
    run = write_run(
        tmp_path / "runs" / "obstacle-course", scenario, optimal, analytic, summary=dict(SUMMARY)
    )
    (run / "plots").mkdir()
    (run / "plots" / "geometry.png").write_bytes(b"png")
    return run


def test_violations_are_the_excess_over_each_limit():
    found = report.limit_excess(course(), SUMMARY["analytic"])
    assert found["rail"] == pytest.approx(2.5714)
    assert found["force"] == pytest.approx(1.0)
    assert found["clearance"] == pytest.approx(0.02 + 0.0119)
    assert report.limit_excess(course(), SUMMARY) == {"rail": 0.0, "force": 0.0, "clearance": 0.0}


def test_describe_violations_in_readable_units():
    text = report.describe_violations({"rail": 2.5714, "force": 1.0, "clearance": 0.0319})
    assert text == "rail +2571.4 mm, force +1.00 N, clearance -31.9 mm"
    assert report.describe_violations({"rail": 1e-6, "force": 0.0}) == "none"


def test_report_table_has_a_row_per_trajectory(run_dir, tmp_path):
    path = report.write_report([run_dir], tmp_path / "report" / "report.md")
    rows = [line for line in path.read_text().splitlines() if line.startswith("| obstacle")]
    assert len(rows) == 2
    optimal, analytic = (row.strip("|").split(" | ") for row in rows)
    assert optimal[1:4] == ["optimal", "solved", "1.600"]
    assert optimal[-1].strip() == "none"
    assert analytic[1:4] == ["analytic", "infeasible", "0.960"]
    assert "rail +2571.4 mm" in analytic[-1] and "force +1.00 N" in analytic[-1]
    header = path.read_text().splitlines()[2]
    assert header.count(" | ") == len(report.COLUMNS) - 1


def test_pictures_linked_relative_to_the_report(run_dir, tmp_path):
    path = report.write_report([run_dir], tmp_path / "report" / "report.md")
    links = re.findall(r"!\[[^]]*\]\(([^)]+)\)", path.read_text())
    assert links == ["../runs/obstacle-course/plots/geometry.png"]
    assert all((path.parent / link).exists() for link in links)
    assert "max_defect = 2e-07" in path.read_text()
