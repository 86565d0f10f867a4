"""CI: analytic against optimal on every shipped scenario, and a report of what CI saw.

The shipped scenarios (``configs/*.yaml``) are solved through the command line
(``cartpend-ocp batch``, two workers) into ``REPORT_DIR/runs``; ``REPORT_DIR/report.md`` holds
the table and the pictures. The frictionless ones must give what they gave before plans with
friction landed (``frictionless_reference.json``); the friction ones must verify, also by an
independent RK4 re-integration of their ``trajectory.csv``. ``REPORT_DIR`` is
``$CARTPEND_REPORT_DIR`` or ``report/`` at the repository root. The report is written before
anything is asserted, so a failing CI run leaves the evidence behind.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from friction_support import rk4_defects
from pictures_support import ROOT, assert_real_image

from cartpend_ocp.check.reversals import friction_joints
from cartpend_ocp.check.verification import DEFAULT_TOLERANCES as TOL
from cartpend_ocp.cli.main import main
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.runs.report import limit_excess, write_report
from cartpend_ocp.scenario.loading import load_scenario
from cartpend_ocp.scenario.names import safe_name

SHIPPED = sorted((ROOT / "configs").glob("*.yaml"))
WITH_COULOMB = [f for f in SHIPPED if friction_joints(load_scenario(f))]
REFERENCE = json.loads((Path(__file__).parent / "frictionless_reference.json").read_text())
LIMIT_TOLERANCE = {"rail": TOL.rail, "clearance": TOL.clearance, "force": TOL.force}
"""Excess over a limit still counted as within it: the verification's own tolerances."""
COMPLETED = ["wide_limits_rest", "two_posts", "no_obstacles"]
"""Shipped scenarios where the completed five-phase method applies and is feasible."""

pytestmark = pytest.mark.slow


def report_dir() -> Path:
    """Where CI writes ``report.md`` and the run directories."""
    return Path(os.environ.get("CARTPEND_REPORT_DIR", ROOT / "report"))


@pytest.fixture(scope="module")
def runs() -> dict[str, Path]:
    """Run directory of each shipped scenario, by file stem, after solving them all."""
    out = report_dir() / "runs"
    shutil.rmtree(out, ignore_errors=True)
    argv = ["batch", *map(str, SHIPPED), "--out", str(out), "--workers", "2", "--no-progress"]
    main(argv)
    found = {f.stem: out / safe_name(load_scenario(f).name) for f in SHIPPED}
    write_report(
        [d for d in found.values() if (d / "summary.json").exists()], report_dir() / "report.md"
    )
    return found


def summary_of(runs: dict[str, Path], stem: str) -> dict:
    path = runs[stem] / "summary.json"
    assert path.exists(), f"{stem}: no run directory written"
    return json.loads(path.read_text())


@pytest.mark.parametrize("config", SHIPPED, ids=lambda p: p.stem)
def test_optimum_is_verified_and_within_limits(runs, config):
    summary = summary_of(runs, config.stem)
    assert summary["status"] == "solved", summary.get("message")
    assert summary["verification"]["passed"], summary["verification"]["problems"]
    excess = limit_excess(load_scenario(runs[config.stem] / "config.yaml"), summary)
    for limit, amount in excess.items():
        assert amount <= LIMIT_TOLERANCE[limit], f"{limit} exceeded by {amount:.3g}"


@pytest.mark.parametrize("config", SHIPPED, ids=lambda p: p.stem)
def test_optimum_no_worse_than_a_feasible_analytic_trajectory(runs, config):
    summary = summary_of(runs, config.stem)
    analytic = summary["analytic"]
    if not analytic["feasible"]:
        pytest.skip("the analytic trajectory is infeasible here: nothing to beat")
    assert summary["objective"] <= analytic["objective"] * (1 + 1e-9), (
        f"optimal {summary['objective']:.6g} > analytic {analytic['objective']:.6g}"
    )


def test_some_shipped_scenario_has_a_feasible_analytic_trajectory(runs):
    feasible = [s for s in runs if summary_of(runs, s)["analytic"]["feasible"]]
    assert feasible, "no scenario exercises the objective comparison"


@pytest.mark.parametrize("stem", COMPLETED)
def test_the_completed_method_is_feasible_with_its_cost_beside_the_optimum(runs, stem):
    summary = summary_of(runs, stem)
    analytic = summary["analytic"]
    assert analytic["method"] == "complete" and analytic["status"] == "feasible"
    assert analytic["feasible"], analytic["problems"]
    assert [p["name"] for p in analytic["phases"]] == ["raise", "carry", "swing", "brake", "lower"]
    assert analytic["violations"]["boundary"] < 1e-6  # at rest at the goal
    assert (runs[stem] / "analytic.csv").exists()
    text = (report_dir() / "report.md").read_text()
    assert (
        f"Analytic trajectory (complete method): feasible, objective "
        f"{analytic['objective']:.4g} against the optimum's {summary['objective']:.4g}"
    ) in text


def test_on_the_default_course_the_report_says_why_the_method_does_not_apply(runs):
    summary = summary_of(runs, "obstacle_course")
    analytic = summary["analytic"]
    assert analytic["method"] == "complete" and analytic["status"] == "no_angle"
    assert "leave the rail" in analytic["reason"] and "need more force" in analytic["reason"]
    assert not (runs["obstacle_course"] / "analytic.csv").exists()
    assert summary["status"] == "solved"  # the optimal solve is unaffected
    text = (report_dir() / "report.md").read_text()
    assert f"Analytic trajectory (complete method): none, no_angle: {analytic['reason']}." in text


@pytest.mark.parametrize("config", SHIPPED, ids=lambda p: p.stem)
def test_analytic_violations_reported_as_numbers(runs, config):
    analytic = summary_of(runs, config.stem)["analytic"]
    if not analytic["phases"]:
        assert analytic["status"] in ("no_angle", "not_applicable") and analytic["reason"]
        assert analytic["violations"] is None and not analytic["feasible"]
        return
    amounts = analytic["violations"]
    assert set(amounts) >= {"rail", "force", "clearance"}
    for name, amount in amounts.items():
        assert isinstance(amount, int | float) and math.isfinite(amount) and amount >= 0, name
    over = [k for k in LIMIT_TOLERANCE if amounts[k] > LIMIT_TOLERANCE[k]]
    if over:
        assert not analytic["feasible"], f"feasible although {over} exceeded"


@pytest.mark.parametrize("stem", sorted(k for k in REFERENCE if not k.startswith("_")))
def test_frictionless_results_are_what_they_were(runs, stem):
    """Status, objective (1e-6 relative) and Ipopt iterations as before friction plans landed."""
    summary, before = summary_of(runs, stem), REFERENCE[stem]
    assert summary["friction"] is None
    assert summary["status"] == before["status"]
    assert summary["objective"] == pytest.approx(before["objective"], rel=1e-6)
    assert summary["iterations"] == before["iterations"]


def test_the_friction_scenarios_are_shipped():
    assert {f.stem for f in WITH_COULOMB} >= {
        "friction_swingup",
        "friction_course",
        "friction_window_stiff",
    }


@pytest.mark.parametrize("config", WITH_COULOMB, ids=lambda p: p.stem)
def test_friction_plans_reach_the_tolerance_on_reversal_phases(runs, config):
    """Verified; an independent RK4 agrees; the mesh was cut at reversals, pinned there."""
    summary = summary_of(runs, config.stem)
    scenario = load_scenario(runs[config.stem] / "config.yaml")
    trajectory = Trajectory.read_csv(runs[config.stem] / "trajectory.csv")
    assert summary["status"] == "solved", summary.get("message")
    assert np.max(rk4_defects(scenario, trajectory)) <= 1.2 * TOL.defect
    assert trajectory.t.size - 1 <= 4 * scenario.ocp.intervals
    block = summary["friction"]
    assert block["mesh"] == "reversals" and sum(block["phases"]) == trajectory.t.size - 1
    nodes = np.cumsum(block["phases"])[:-1]
    for node, cut in zip(nodes, block["cuts"], strict=True):
        assert trajectory.states[node, 2 if cut["joint"] == "cart" else 3] == 0.0
    assert (runs[config.stem] / "plots" / "friction.png").exists()


def test_report_has_two_rows_per_scenario_and_real_pictures(runs):
    text = (report_dir() / "report.md").read_text()
    for stem in runs:
        name = summary_of(runs, stem)["name"]
        rows = [line for line in text.splitlines() if line.startswith(f"| {name} |")]
        method = summary_of(runs, stem)["analytic"]["method"]
        assert [row.split(" | ")[1] for row in rows] == ["optimal", f"analytic ({method})"], name
    links = re.findall(r"!\[[^]]*\]\(([^)]+\.png)\)", text)
    assert len(links) == 3 * len(runs) + len(WITH_COULOMB)  # friction.png for those
    for link in links:
        assert_real_image(report_dir() / link)
