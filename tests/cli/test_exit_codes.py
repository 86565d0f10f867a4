"""Exit 2 with a line naming the file for every bad input the probe found; reasons for failures.

Regression tests of issue 18: each failed before the fix (most with an internal error).
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from pictures_support import synthetic_run
from run_support import course, small, sweep_file, write_yaml

from cartpend_ocp.cli.main import main

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


def one_error(capsys) -> str:
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert "internal error" not in lines[0] and "Traceback" not in captured.err
    return lines[0]


# --- 7: damaged run directories -------------------------------------------------------------------
def _truncate(run: Path) -> Path:
    path = run / "trajectory.csv"
    text = path.read_text()
    path.write_text(text[: len(text) // 2])
    return path


def _nan(run: Path) -> Path:
    path = run / "trajectory.csv"
    lines = path.read_text().splitlines()
    lines[3] = "nan," + lines[3].split(",", 1)[1]
    path.write_text("\n".join(lines) + "\n")
    return path


def _garbage_summary(run: Path) -> Path:
    path = run / "summary.json"
    path.write_text('{"name": "x", "status": ')
    return path


def _invalid_config(run: Path) -> Path:
    path = run / "config.yaml"
    config = yaml.safe_load(path.read_text())
    config["model"]["cart_mass"] = -1.0
    path.write_text(yaml.safe_dump(config))
    return path


def _plots_is_a_file(run: Path) -> Path:
    path = run / "plots"
    path.write_text("not a folder")
    return path


DAMAGE = {
    "truncated trajectory.csv": _truncate,
    "NaN in trajectory.csv": _nan,
    "garbage summary.json": _garbage_summary,
    "invalid config.yaml": _invalid_config,
    "a file where plots/ should be": _plots_is_a_file,
}


@pytest.mark.parametrize("command", ["plot", "animate"])
@pytest.mark.parametrize("damage", sorted(DAMAGE))
def test_a_damaged_run_directory_is_bad_input_naming_the_file(command, damage, tmp_path, capsys):
    run = synthetic_run(tmp_path / "run")
    damaged = DAMAGE[damage](run)
    assert main([command, str(run), *(["--speed", "8"] if command == "animate" else [])]) == 2
    assert str(damaged) in one_error(capsys)


def test_plot_with_nothing_to_draw_says_so(tmp_path, capsys):
    run = synthetic_run(tmp_path / "run")
    (run / "trajectory.csv").unlink()
    (run / "analytic.csv").unlink()
    assert main(["plot", str(run)]) == 2
    line = one_error(capsys)
    assert "trajectory.csv" in line and "analytic.csv" in line
    assert not (run / "plots").exists()


# --- 7: paths and numbers on the command line -----------------------------------------------------
def test_an_unreadable_batch_folder_is_bad_input(tmp_path, capsys, monkeypatch):
    folder = tmp_path / "locked"
    folder.mkdir()
    real = Path.iterdir

    def iterdir(self):
        if self == folder:
            raise PermissionError(13, "Permission denied", str(self))
        return real(self)

    monkeypatch.setattr(Path, "iterdir", iterdir)  # the tests may run as root
    assert main(["batch", str(folder), "--out", str(tmp_path / "runs")]) == 2
    line = one_error(capsys)
    assert str(folder) in line and "Permission denied" in line


@pytest.mark.parametrize("command", ["solve", "batch"])
def test_out_below_a_file_is_bad_input(command, tmp_path, capsys):
    (tmp_path / "FILE").write_text("x")
    path = write_yaml(tmp_path / "s.yaml", small())
    assert main([command, str(path), "--out", str(tmp_path / "FILE" / "sub")]) == 2
    assert "FILE" in one_error(capsys)
    assert (tmp_path / "FILE").read_text() == "x"


def test_analytic_csv_into_a_folder_is_bad_input(tmp_path, capsys):
    assert main(["analytic", str(CONFIGS / "obstacle_course.yaml"), "--csv", str(tmp_path)]) == 2
    assert str(tmp_path) in one_error(capsys)


@pytest.mark.parametrize(
    ("option", "value"),
    [("--fps", "inf"), ("--fps", "nan"), ("--speed", "inf"), ("--speed", "1e-300")],
)
def test_animate_refuses_numbers_it_cannot_play(option, value, tmp_path, capsys):
    run = synthetic_run(tmp_path / "run")
    began = time.monotonic()
    assert main(["animate", str(run), option, value]) == 2
    assert option in one_error(capsys)
    assert time.monotonic() - began < 30 and not (run / "plots").exists()


@pytest.mark.parametrize("force", ["nan", "inf", "-inf"])
def test_portrait_refuses_a_force_that_is_not_finite(force, capsys):
    assert main(["portrait", str(CONFIGS / "obstacle_course.yaml"), f"--force={force}"]) == 2
    assert "--force" in one_error(capsys)


# --- 12: portrait work is bounded -----------------------------------------------------------------
def test_portrait_refuses_a_force_beyond_its_bound_at_once(tmp_path):
    command = [sys.executable, "-m", "cartpend_ocp", "portrait"]
    command += [str(CONFIGS / "obstacle_course.yaml"), "--force", "1e6", "--out"]
    result = subprocess.run(
        [*command, str(tmp_path / "p.png")], capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 2, result.stderr
    assert "--force" in result.stderr and not (tmp_path / "p.png").exists()


# --- 13: portrait --out ---------------------------------------------------------------------------
def test_portrait_prints_the_file_it_wrote(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    folder = tmp_path / "pictures"
    folder.mkdir()
    scenario = str(CONFIGS / "obstacle_course.yaml")
    for out, expected in [
        (folder, folder / "obstacle-course-portrait.png"),
        (tmp_path / "pic", tmp_path / "pic.png"),
        (tmp_path / "pic.png", tmp_path / "pic.png"),
    ]:
        assert main(["portrait", scenario, "--out", str(out)]) == 0
        printed = Path(capsys.readouterr().out.strip())
        assert printed == expected.resolve() and printed.is_file()


# --- 8: a time budget too short for anything ------------------------------------------------------
def test_a_tiny_time_budget_says_why_nothing_more_was_tried(tmp_path, capsys):
    data = course()
    data["solver"] = {"time_budget": 0.1}
    path = write_yaml(tmp_path / "s.yaml", data)
    assert main(["solve", str(path), "--out", str(tmp_path / "runs"), "--no-plots", "--json"]) == 1
    body = json.loads(capsys.readouterr().out)
    assert "solver.time_budget" in body["message"] and "0.1 s" in body["message"]
    assert body["attempts"], "the first attempt always runs"


def test_a_sweep_folder_is_still_fine(tmp_path):
    """(The unreadable-folder check does not refuse readable ones.)"""
    sweep_file(tmp_path, "s", {"model.pendulum_mass": [0.1]})
    from cartpend_ocp.scenario.sweep import collect_runs

    assert [r.name for r in collect_runs([tmp_path])] == ["s__pendulum_mass=0.1"]
