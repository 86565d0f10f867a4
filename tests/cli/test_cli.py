"""The command line as a user runs it: exit codes, one line per bad input, run directories."""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from run_support import course as small_course
from run_support import small, sweep_file, write_yaml

from cartpend_ocp.cli.main import main
from cartpend_ocp.physics.trajectory import Trajectory

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
COURSE = small_course()
RUN_FILES = {"config.yaml", "trajectory.csv", "analytic.csv", "summary.json", "solve.log", "plots"}


def cli(*args: str) -> subprocess.CompletedProcess:
    """``python -m cartpend_ocp ARGS`` as a user would run it."""
    command = [sys.executable, "-m", "cartpend_ocp", *args]
    return subprocess.run(command, capture_output=True, text=True, timeout=300)


def course(key: str, value) -> dict:
    """The obstacle course with one dotted key set."""
    data = copy.deepcopy(COURSE)
    *parents, last = key.split(".")
    node = data
    for part in parents:
        node = node[part]
    node[last] = value
    return data


BAD_SCENARIOS = {
    "unknown key": (course("model.colour", "red"), "model.colour: unknown key"),
    "misspelt key": (
        course("model.rod_lenght", 0.3),
        "model.rod_lenght: unknown key (did you mean rod_length?)",
    ),
    "wrong type": (course("limits.force", "strong"), "limits.force: expected a number"),
    "negative mass": (course("model.cart_mass", -1.0), "model.cart_mass: must be > 0, got -1"),
    "inverted rail": (course("limits.rail", [0.5, -0.5]), "limits.rail: min 0.5 must be below"),
    "goal outside the rail": (course("task.goal", {"x": 0.7}), "task.goal.x: 0.7 lies outside"),
    "start inside an obstacle": (
        course("task.start", {"x": 0.0}),
        "task.start: the rod passes through post under the rail",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_SCENARIOS))
def test_bad_input_is_one_line_naming_the_key_and_writes_nothing(case, tmp_path, capsys):
    data, expected = BAD_SCENARIOS[case]
    path = write_yaml(tmp_path / "bad.yaml", data)
    out = tmp_path / "runs"
    assert main(["solve", str(path), "--out", str(out)]) == 2
    captured = capsys.readouterr()
    (line,) = captured.err.splitlines()
    assert line.startswith(f"cartpend-ocp: error: {path}: {expected}")
    assert captured.out == "" and not out.exists()


@pytest.mark.parametrize(
    ("name", "content", "expected"),
    [
        ("unreadable.yaml", "model: {cart_mass: 1\n", "not valid YAML"),
        ("missing.yaml", None, "no such file"),
    ],
)
def test_unreadable_and_missing_files(name, content, expected, tmp_path, capsys):
    path = tmp_path / name
    if content is not None:
        path.write_text(content)
    assert main(["solve", str(path), "--out", str(tmp_path / "runs")]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith(f"cartpend-ocp: error: {path}: ") and expected in line
    assert not (tmp_path / "runs").exists()


def test_a_real_process_shows_every_problem_and_no_traceback(tmp_path: Path):
    data = course("model.cart_mass", -1.0)
    data["model"]["rod_lenght"] = data["model"].pop("rod_length")
    path = write_yaml(tmp_path / "bad.yaml", data)
    result = cli("solve", str(path), "--out", str(tmp_path / "runs"))
    assert result.returncode == 2
    assert "Traceback" not in result.stderr and result.stdout == ""
    assert result.stderr.splitlines() == [
        f"cartpend-ocp: error: {path}: model.cart_mass: must be > 0, got -1.0",
        f"cartpend-ocp: error: {path}: model.rod_length: required key is missing",
        f"cartpend-ocp: error: {path}: model.rod_lenght: unknown key (did you mean rod_length?)",
    ]
    assert not (tmp_path / "runs").exists()


def test_a_bad_sweep_in_a_batch_writes_nothing(tmp_path: Path, capsys):
    path = sweep_file(tmp_path, "s", {"model.pendulum_mass": [0.1, -0.1]})
    assert main(["batch", str(path), "--out", str(tmp_path / "runs")]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert "sweep (model.pendulum_mass=-0.1): model.pendulum_mass: must be > 0" in line
    assert not (tmp_path / "runs").exists()


@pytest.mark.parametrize(
    "args",
    [
        ["--workers", "0"],
        ["--timeout", "-1"],
        ["--chain-length", "0"],
    ],
)
def test_bad_batch_options(args, tmp_path: Path, capsys):
    path = sweep_file(tmp_path)
    assert main(["batch", str(path), "--out", str(tmp_path / "runs"), *args]) == 2
    assert args[0] in capsys.readouterr().err
    assert not (tmp_path / "runs").exists()


def test_an_unreachable_scheduler_is_bad_input(tmp_path: Path, capsys, monkeypatch):
    monkeypatch.setattr("cartpend_ocp.runs.dask.CONNECT_TIMEOUT", "1s")
    path = sweep_file(tmp_path)
    command = ["batch", str(path), "--out", str(tmp_path / "runs"), "--scheduler"]
    assert main([*command, "tcp://127.0.0.1:9"]) == 2
    assert "--scheduler tcp://127.0.0.1:9: cannot connect" in capsys.readouterr().err
    assert not (tmp_path / "runs").exists()


@pytest.mark.parametrize("command", ["plot", "animate"])
def test_pictures_need_a_run_directory(command, tmp_path: Path, capsys):
    assert main([command, str(tmp_path)]) == 2
    assert "not a run directory (no config.yaml)" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["solve", "analytic", "batch", "plot", "animate", "portrait"])
def test_every_command_has_help_with_examples(command, capsys):
    with pytest.raises(SystemExit) as done:
        main([command, "--help"])
    assert done.value.code == 0
    text = capsys.readouterr().out
    assert f"usage: cartpend-ocp {command}" in text and "examples:" in text


# --- solving -------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    """``solve configs/kelly_swingup.yaml`` as a user runs it."""
    out = tmp_path_factory.mktemp("runs")
    return out, cli("solve", str(CONFIGS / "kelly_swingup.yaml"), "--out", str(out))


def test_solve_writes_a_complete_run_directory(solved):
    out, result = solved
    assert result.returncode == 0, result.stderr
    run = out / "kelly-swingup"
    assert {p.name for p in out.iterdir()} == {"kelly-swingup"}
    assert {p.name for p in run.iterdir()} == RUN_FILES
    assert {p.name for p in (run / "plots").iterdir()} >= {"time_series.png", "geometry.png"}
    summary = json.loads((run / "summary.json").read_text())
    assert summary["status"] == "solved" and summary["name"] == "kelly-swingup"
    assert "kelly-swingup: solved" in result.stdout
    assert str(run.resolve()) in result.stdout.splitlines()[-1]
    assert result.stderr == ""


def test_re_solving_the_resolved_config_gives_the_same_trajectory(solved, tmp_path: Path):
    out, _ = solved
    run = out / "kelly-swingup"
    again = cli("solve", str(run / "config.yaml"), "--out", str(tmp_path), "--json", "--no-plots")
    assert again.returncode == 0, again.stderr
    body = json.loads(again.stdout)
    assert body["run_dir"] == str((tmp_path / "kelly-swingup").resolve())
    first = Trajectory.read_csv(run / "trajectory.csv")
    second = Trajectory.read_csv(tmp_path / "kelly-swingup" / "trajectory.csv")
    np.testing.assert_allclose(second.t, first.t, atol=1e-8)
    np.testing.assert_allclose(second.states, first.states, atol=1e-6)
    np.testing.assert_allclose(second.force, first.force, atol=1e-5)
    assert (tmp_path / "kelly-swingup" / "config.yaml").read_text() == (
        run / "config.yaml"
    ).read_text()


def test_an_unverified_solve_exits_1_and_records_why(tmp_path: Path, capsys):
    data = small(solver={"max_iter": 1})
    path = write_yaml(tmp_path / "short.yaml", data)
    assert main(["solve", str(path), "--out", str(tmp_path), "--no-plots", "--json"]) == 1
    body = json.loads(capsys.readouterr().out)
    assert body["status"] == "max_iter"
    assert json.loads((tmp_path / "small" / "summary.json").read_text())["status"] == "max_iter"


def test_analytic_prints_the_three_phases(tmp_path: Path, capsys):
    csv = tmp_path / "analytic.csv"
    assert main(["analytic", str(CONFIGS / "obstacle_course.yaml"), "--csv", str(csv)]) == 0
    text = capsys.readouterr().out
    for phase in ("raise", "carry", "lower"):
        assert phase in text
    assert Trajectory.read_csv(csv).phases == ()  # phases are not stored in the CSV
    assert main(["analytic", str(CONFIGS / "obstacle_course.yaml"), "--json"]) == 0
    body = json.loads(capsys.readouterr().out)
    assert [p["name"] for p in body["phases"]] == ["raise", "carry", "lower"]


@pytest.mark.parametrize("start", ["own", "neighbour"])
def test_a_batch_on_the_command_line(start, tmp_path: Path):
    path = sweep_file(tmp_path, "s", {"model.pendulum_mass": [0.1, 0.2]})
    out = tmp_path / "runs"
    options = ["--workers", "2", "--no-plots", "--json", "--warm-start", start]
    result = cli("batch", str(path), "--out", str(out), *options)
    assert result.returncode == 0, result.stderr
    body = json.loads(result.stdout)
    assert [r["status"] for r in body["runs"]] == ["solved", "solved"]
    assert Path(body["summary_csv"]) == (out / "summary.csv").resolve()
    assert "Traceback" not in result.stderr
    starts = [json.loads((Path(r["path"]) / "summary.json").read_text()) for r in body["runs"]]
    chained = ["linear", "neighbour"] if start == "neighbour" else ["linear", "linear"]
    assert [s["warm_start"] for s in sorted(starts, key=lambda s: s["name"])] == chained


def test_feasibility_mode_records_a_zero_objective_and_explains_a_failure(tmp_path: Path, capsys):
    path = write_yaml(tmp_path / "small.yaml", small())
    assert main(["solve", str(path), "--out", str(tmp_path), "--no-plots", "--feasibility"]) == 0
    resolved = yaml.safe_load((tmp_path / "small" / "config.yaml").read_text())
    assert resolved["ocp"]["objective"] == {"effort": 0.0, "time": 0.0}
    assert json.loads((tmp_path / "small" / "summary.json").read_text())["objective"] == 0.0
    capsys.readouterr()
    short = write_yaml(tmp_path / "short.yaml", small(name="short", solver={"max_iter": 1}))
    assert main(["solve", str(short), "--out", str(tmp_path), "--no-plots"]) == 1
    screen = capsys.readouterr().out
    assert "what stays violated (worst first):" in screen and "attempts:" in screen


def test_analytic_says_plainly_that_it_leaves_the_rail(capsys):
    assert main(["analytic", str(CONFIGS / "obstacle_course.yaml")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert any(line.split() == ["on", "the", "rail", "NO"] for line in lines)
    assert any(line.split() == ["within", "|F|", "max", "yes"] for line in lines)


def test_a_reader_that_stops_early_is_not_an_error():
    """``cartpend-ocp analytic FILE --json | head -0``: quiet exit 141, no internal error."""
    read_end, write_end = os.pipe()
    os.close(read_end)  # every write to stdout now fails with EPIPE
    command = [sys.executable, "-m", "cartpend_ocp", "analytic"]
    command += [str(CONFIGS / "obstacle_course.yaml"), "--json"]
    result = subprocess.run(command, stdout=write_end, stderr=subprocess.PIPE, text=True)
    os.close(write_end)
    assert result.returncode == 141, result.stderr
    assert "error" not in result.stderr


def test_an_internal_error_has_an_exit_code_of_its_own(monkeypatch, capsys):
    """A bug is neither 'not verified' (1) nor bad input (2): exit 70, one line, no traceback."""
    from cartpend_ocp.cli import commands

    def broken(args):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(commands, "analytic_command", broken)
    monkeypatch.delenv("CARTPEND_OCP_DEBUG", raising=False)
    code = main(["analytic", str(CONFIGS / "obstacle_course.yaml")])
    err = capsys.readouterr().err
    assert code == commands.INTERNAL_ERROR == 70
    assert "internal error: ZeroDivisionError: a bug" in err
    assert "Traceback" not in err
