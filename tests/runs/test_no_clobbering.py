"""Only a run directory of this tool is ever replaced; failed pictures are said, not hidden.

Regression tests of issue 18: each failed before the fix.
"""

from __future__ import annotations

import errno
import json
import os
from pathlib import Path

import pytest
from run_support import small, sweep_file, write_yaml

from cartpend_ocp.cli.main import main

TINY = {"intervals": 12, "warm_start": "linear"}


def user_data(folder: Path) -> dict[str, bytes]:
    """A user's folder ``folder/sub/f`` (not a run); returns its files' contents."""
    (folder / "sub").mkdir(parents=True)
    (folder / "sub" / "f").write_text("x\n")
    return contents(folder)


def contents(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def hidden(out: Path) -> list[str]:
    return [p.name for p in out.iterdir() if p.name.startswith(".")]


# --- 2: whatever sits at OUT/<name> ---------------------------------------------------------------
def test_solve_overwrite_refuses_a_folder_that_is_not_a_run(tmp_path, capsys):
    out = tmp_path / "d"
    before = user_data(out / "mydata")
    path = write_yaml(tmp_path / "s.yaml", small(name="mydata", ocp=TINY))
    assert main(["solve", str(path), "--out", str(out), "--overwrite", "--no-plots"]) == 2
    assert contents(out / "mydata") == before and hidden(out) == []
    (line,) = capsys.readouterr().err.splitlines()
    assert str(out / "mydata") in line and "not a run directory" in line


def test_solve_overwrite_never_moves_a_plain_file(tmp_path, capsys):
    out = tmp_path / "d"
    out.mkdir()
    (out / "small").write_text("my notes\n")
    path = write_yaml(tmp_path / "s.yaml", small(ocp=TINY))
    for flags in ([], ["--overwrite"]):
        assert main(["solve", str(path), "--out", str(out), "--no-plots", *flags]) == 2
        assert (out / "small").read_text() == "my notes\n"
        assert sorted(p.name for p in out.iterdir()) == ["small"]
        (line,) = capsys.readouterr().err.splitlines()
        assert "not a run directory" in line


def test_a_batch_refuses_a_folder_that_is_not_a_run(tmp_path, capsys):
    out = tmp_path / "d"
    path = sweep_file(tmp_path, "s", {"model.pendulum_mass": [0.1, 0.2]})
    before = user_data(out / "s__pendulum_mass=0.2")
    args = ["batch", str(path), "--out", str(out), "--no-plots", "--no-progress"]
    assert main(args) == 2
    assert contents(out / "s__pendulum_mass=0.2") == before
    assert sorted(p.name for p in out.iterdir()) == ["s__pendulum_mass=0.2"]  # nothing written
    (line,) = capsys.readouterr().err.splitlines()
    assert "s__pendulum_mass=0.2" in line and "not a run directory" in line


def test_a_real_run_is_still_replaced(tmp_path):
    out = tmp_path / "d"
    path = write_yaml(tmp_path / "s.yaml", small(ocp=TINY))
    assert main(["solve", str(path), "--out", str(out), "--no-plots"]) == 0
    first = (out / "small" / "summary.json").stat().st_ino
    assert main(["solve", str(path), "--out", str(out), "--no-plots", "--overwrite"]) == 0
    assert (out / "small" / "summary.json").stat().st_ino != first and hidden(out) == []


def test_recognising_a_run_directory(tmp_path):
    from cartpend_ocp.runs.rundir import is_run_dir

    out = tmp_path / "d"
    path = write_yaml(tmp_path / "s.yaml", small(ocp=TINY))
    assert main(["solve", str(path), "--out", str(out), "--no-plots"]) == 0
    run = out / "small"
    assert is_run_dir(run)
    (tmp_path / "link").symlink_to(run)
    assert not is_run_dir(tmp_path / "link")
    summary = json.loads((run / "summary.json").read_text())
    del summary["verification"]
    (run / "summary.json").write_text(json.dumps(summary))
    assert not is_run_dir(run)


def test_the_fields_that_make_a_run_are_the_documented_ones():
    import re

    from cartpend_ocp.runs.layout import RUN_FIELDS

    docs = Path(__file__).resolve().parents[2] / "docs" / "run-directory.md"
    text = docs.read_text().split("**What counts as a run directory.**", 1)[1]
    listed = text.split("every one of the fields every run has:", 1)[1].split("(null", 1)[0]
    assert re.findall(r"`(\w+)`", listed) == list(RUN_FIELDS)


# --- 6: failed pictures ---------------------------------------------------------------------------
def test_failed_pictures_are_said_on_the_terminal_and_in_the_summary(tmp_path, capsys, monkeypatch):
    def no_space(run_dir):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(Path(run_dir) / "plots"))

    monkeypatch.setattr("cartpend_ocp.runs.record.plot_run", no_space)
    path = write_yaml(tmp_path / "s.yaml", small(ocp=TINY))
    out = tmp_path / "d"
    assert main(["solve", str(path), "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert "pictures" in captured.err and "No space left on device" in captured.err
    summary = json.loads((out / "small" / "summary.json").read_text())
    assert "No space left on device" in summary["plots"]["error"]
    assert summary["plots"]["files"] == []


def test_drawn_pictures_are_listed_in_the_summary(tmp_path):
    path = write_yaml(tmp_path / "s.yaml", small(ocp=TINY))
    out = tmp_path / "d"
    assert main(["solve", str(path), "--out", str(out)]) == 0
    plots = json.loads((out / "small" / "summary.json").read_text())["plots"]
    assert plots["error"] is None
    assert plots["files"] == ["plots/time_series.png", "plots/geometry.png", "plots/phase.png"]
    assert all((out / "small" / name).is_file() for name in plots["files"])


@pytest.mark.parametrize("flag", ["--no-plots"])
def test_no_pictures_asked_for_is_recorded_as_none(flag, tmp_path):
    path = write_yaml(tmp_path / "s.yaml", small(ocp=TINY))
    out = tmp_path / "d"
    assert main(["solve", str(path), "--out", str(out), flag]) == 0
    assert json.loads((out / "small" / "summary.json").read_text())["plots"] is None


def test_a_run_written_with_the_old_null_keys_still_counts_as_complete(tmp_path):
    """``config.yaml`` no longer writes ``box: null``: a batch resumed over older runs skips
    them."""
    import yaml
    from run_support import course

    from cartpend_ocp.runs.batch import run_batch
    from cartpend_ocp.scenario.sweep import collect_runs

    data = course()
    data["ocp"] = TINY
    data["obstacles"]["items"][0].pop("name")
    runs = collect_runs([write_yaml(tmp_path / "c.yaml", data)])
    out = tmp_path / "d"
    (first,) = run_batch(runs, out, 1, plots=False).outcomes
    config = yaml.safe_load((first.path / "config.yaml").read_text())
    for item in config["obstacles"]["items"]:
        item.update({key: item.get(key) for key in ("box", "circle", "name")})
    (first.path / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
    (again,) = run_batch(runs, out, 1, plots=False).outcomes
    assert again.skipped
