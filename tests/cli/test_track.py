"""``cartpend-ocp track`` as a user runs it: the tracking directory, exit codes, bad input."""

from __future__ import annotations

import json
import logging
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from run_support import course as small_course
from run_support import write_yaml

from cartpend_ocp.cli.main import main
from cartpend_ocp.control.gains import GAINS_HEADER

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
FILES = {"gains.csv", "gains.c", "summary.json", "config.yaml", "trajectory.csv", "plots"}
PICTURES = {"funnel.png", "tracking_errors.png", "force.png", "distributions.png", "animation.gif"}
NOISY = {
    "tracking": {"rates": "difference", "delay": 1},
    "plant": {
        "parameters": {"cart_mass": {"relative": 0.1}, "rod_length": {"relative": 0.01}},
        "sensor": {"noise": {"x": 2e-4, "theta": 1.5e-3}, "delay": 1},
    },
}
"""A plant without friction: cart mass +-10 %, rod +-1 %, noise, one sample late."""


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Solved run directories: Kelly's swing-up, and a small course with obstacles."""
    out = tmp_path_factory.mktemp("runs")
    assert (
        main(["solve", str(CONFIGS / "kelly_swingup.yaml"), "--out", str(out), "--no-plots"]) == 0
    )
    course = write_yaml(out / "course.yaml", {**small_course(), "name": "course"})
    assert main(["solve", str(course), "--out", str(out), "--no-plots"]) == 0
    plant = write_yaml(out / "noisy.yaml", NOISY)
    return out / "kelly-swingup", out / "course", plant


def track(*args: str) -> subprocess.CompletedProcess:
    command = [sys.executable, "-m", "cartpend_ocp", "track", *args]
    return subprocess.run(command, capture_output=True, text=True, timeout=300)


def test_track_writes_the_tracking_directory_and_exits_0(runs):
    kelly, _, plant = runs
    done = track(str(kelly), "--runs", "6", "--plant", str(plant))
    assert done.returncode == 0, done.stderr
    folder = kelly / "tracking"
    assert str(folder.resolve()) in done.stdout
    assert {p.name for p in folder.iterdir()} == FILES
    assert {p.name for p in (folder / "plots").iterdir()} == PICTURES
    assert not [p for p in kelly.iterdir() if p.name.startswith(".")]  # no staging left
    lines = (folder / "gains.csv").read_text().splitlines()
    assert lines[0] == GAINS_HEADER and len(lines) == 2 + round(3.0 * 200)  # T 2 s + hold 1 s
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["status"] == "done" and summary["target"] is None
    assert summary["runs"] == 6 and summary["seed"] == 0
    assert {"closed_loop", "open_loop", "plant", "settings", "success_tolerances"} <= set(summary)
    for loop in ("closed_loop", "open_loop"):
        assert {"success_rate", "least_clearance", "final_error"} <= set(summary[loop])
    assert summary["settings"]["rates"] == "difference" and summary["settings"]["delay"] == 1
    assert summary["plant"]["parameters"]["cart_mass"]["relative"] == 0.1
    assert summary["open_loop"]["success_rate"] == 0.0  # upright, the open loop falls
    assert "tracking_law" in (folder / "gains.c").read_text()


def test_a_target_the_runs_do_not_reach_exits_1_and_still_writes(runs, tmp_path, capsys):
    kelly, _, _ = runs
    shaky = write_yaml(tmp_path / "shaky.yaml", {"plant": {"sensor": {"noise": {"theta": 0.05}}}})
    code = main(["track", str(kelly), "--runs", "4", "--plant", str(shaky), "--target", "1",
                 "--no-plots"])  # fmt: skip
    assert code == 1
    out = json.loads((kelly / "tracking" / "summary.json").read_text())
    assert out["status"] == "not met" and out["success_rate"] < 1
    assert "NOT reached" in capsys.readouterr().out


def test_tighten_pulls_the_margins_in_round_by_round_until_the_target(runs, capsys):
    _, course, plant = runs
    code = main(["track", str(course), "--runs", "40", "--plant", str(plant), "--tighten",
                 "--no-plots", "--json"])  # fmt: skip
    body = json.loads(capsys.readouterr().out)
    rounds = body["tighten"]["rounds"]
    assert code == 0 and body["status"] == "met" and body["target"] == 0.95
    assert rounds[0]["success_rate"] < 0.95 <= rounds[-1]["success_rate"] == body["success_rate"]
    assert len(rounds) >= 2 and all(r["status"] == "solved" for r in rounds)
    tight = yaml.safe_load((course / "tracking" / "config.yaml").read_text())
    low, high = tight["limits"]["rail"]
    assert (low, high) == tuple(rounds[-1]["rail"]) and (low > -0.5 or high < 0.5)
    assert body["plan"]["tightened"] and body["plan"]["rail"] == [low, high]
    assert not (course / "tracking" / "plots").exists()


def test_the_same_seed_gives_the_same_runs_on_two_workers_and_on_dask(runs, tmp_path, capsys):
    distributed = pytest.importorskip("dask.distributed")
    kelly, _, plant = runs
    common = ["--runs", "6", "--seed", "3", "--plant", str(plant), "--no-plots", "--json"]
    bodies = []
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=":0", silence_logs=logging.ERROR,
    ) as cluster:  # fmt: skip
        for extra in ([], ["--workers", "2"], ["--scheduler", cluster.scheduler_address]):
            assert main(["track", str(kelly), *common, *extra]) == 0
            bodies.append(json.loads(capsys.readouterr().out))
    for body in bodies[1:]:
        for key in ("closed_loop", "open_loop", "plant", "seed", "runs"):
            assert body[key] == bodies[0][key], key


def failed_run(folder: Path) -> Path:
    folder.mkdir()
    (folder / "config.yaml").write_text((CONFIGS / "kelly_swingup.yaml").read_text())
    (folder / "summary.json").write_text(json.dumps({"status": "infeasible"}))
    return folder


@pytest.mark.parametrize(
    ("case", "expected"),
    [
        ("not-a-run", "not a run directory (no config.yaml)"),
        ("failed-run", "no verified trajectory to track (status: infeasible)"),
        ("--runs 0", "--runs: must be at least 1, got 0"),
        ("--target 1.5", "--target: must lie in (0, 1], got 1.5"),
        ("plant-key", "plant.sensor.nois: unknown key (did you mean noise?)"),
        ("plant-section", "model: unknown section (a plant file holds plant: and tracking:)"),
        ("missing-plant", "no such file"),
    ],
)
def test_bad_input_exits_2_with_one_line_and_writes_nothing(runs, tmp_path, capsys, case, expected):
    kelly, _, _ = runs
    target, extra = kelly, []
    if case == "not-a-run":
        target = tmp_path
    elif case == "failed-run":
        target = failed_run(tmp_path / "failed")
    elif case.startswith("--"):
        extra = case.split()
    elif case == "missing-plant":
        extra = ["--plant", str(tmp_path / "none.yaml")]
    else:
        bad = {"plant": {"sensor": {"nois": 1}}} if case == "plant-key" else {"model": {}}
        extra = ["--plant", str(write_yaml(tmp_path / "bad.yaml", bad))]
    before = sorted(p.name for p in target.iterdir())
    assert main(["track", str(target), "--no-plots", *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("cartpend-ocp: error: ") and expected in err[0]
    assert sorted(p.name for p in target.iterdir()) == before
