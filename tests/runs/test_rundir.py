"""Run directories: what a run writes, failures recorded, atomic commits, stale staging cleaned."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from run_support import SUMMARY_KEYS, raising_solve, real_solve, small

from cartpend_ocp.runs.rundir import (
    DONE_MARK,
    clean_stale,
    commit,
    pack,
    produce_run,
    read_summary,
    stage_dir,
    unpack,
    write_json,
)
from cartpend_ocp.scenario.loading import parse_scenario


@pytest.fixture(scope="module")
def scenario():
    return parse_scenario(small())


def test_a_run_holds_every_file(tmp_path: Path, scenario):
    stage = stage_dir(tmp_path, "small")
    summary = produce_run(scenario, stage, solve_fn=real_solve, plots=False, extra={"k": 1})
    assert summary["status"] == "solved"
    assert set(summary) >= SUMMARY_KEYS
    assert summary["run"]["k"] == 1 and summary["run"]["error"] is None
    names = {p.name for p in stage.iterdir()}
    assert names == {
        "config.yaml",
        "trajectory.csv",
        "analytic.csv",
        "summary.json",
        "solve.log",
        DONE_MARK,
    }
    assert (stage / "trajectory.csv").read_text().startswith("t,x,theta,dx,dtheta,F\n")
    assert "EXIT: Optimal Solution Found" in (stage / "solve.log").read_text()
    assert json.loads((stage / "summary.json").read_text()) == summary


def test_a_raising_solver_is_recorded_as_failed(tmp_path: Path, scenario):
    stage = stage_dir(tmp_path, "small")
    summary = produce_run(scenario, stage, solve_fn=raising_solve, plots=False)
    assert summary["status"] == "failed"
    assert summary["run"]["error"] == {
        "kind": "exception",
        "message": "ValueError: injected failure in small",
    }
    assert summary["objective"] is None
    assert not (stage / "trajectory.csv").exists()
    log = (stage / "solve.log").read_text()
    assert "Traceback" in log and "injected failure in small" in log
    assert (stage / "config.yaml").exists() and (stage / "analytic.csv").exists()


def run_like(stage: Path) -> Path:
    """``stage`` with the files by which a run directory is recognised."""
    (stage / "config.yaml").write_text("name: run\n")
    write_json(stage / "summary.json", dict.fromkeys(SUMMARY_KEYS))
    return stage


def test_commit_renames_and_replaces_whole_runs(tmp_path: Path):
    first = run_like(stage_dir(tmp_path, "run"))
    (first / "a.txt").write_text("old")
    (first / "old-only.txt").write_text("old")
    final = commit(first, tmp_path / "run")
    second = run_like(stage_dir(tmp_path, "run"))
    (second / "a.txt").write_text("new")
    commit(second, final)
    assert {p.name for p in final.iterdir()} == {"a.txt", "config.yaml", "summary.json"}
    assert (final / "a.txt").read_text() == "new"
    assert [p.name for p in tmp_path.iterdir()] == ["run"]
    third = stage_dir(tmp_path, "run")
    with pytest.raises(FileExistsError):
        commit(third, final, replace=False)
    assert (final / "a.txt").read_text() == "new" and third.is_dir()


def test_stale_staging_of_dead_processes_is_removed(tmp_path: Path):
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        capture_output=True,
        text=True,
        check=True,
    )
    stale = tmp_path / f".run.tmp-{dead.stdout.strip()}-0abc"
    stale.mkdir()
    live = stage_dir(tmp_path, "other")
    (tmp_path / "finished").mkdir()
    assert clean_stale(tmp_path) == [stale]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([live.name, "finished"])


def test_pack_and_unpack_round_trip_and_stay_inside(tmp_path: Path):
    source = tmp_path / "a"
    (source / "plots").mkdir(parents=True)
    (source / "x.txt").write_text("x")
    (source / "plots" / "p.png").write_bytes(b"\x89PNG")
    files = pack(source)
    assert files == {"plots/p.png": b"\x89PNG", "x.txt": b"x"}
    unpack(files, tmp_path / "b")
    assert pack(tmp_path / "b") == files
    with pytest.raises(ValueError, match="outside"):
        unpack({"../evil": b""}, tmp_path / "c")


def test_summaries_are_strict_json(tmp_path: Path):
    write_json(tmp_path / "s.json", {"a": float("inf"), "b": [float("nan"), 1.0], "c": (1, 2)})
    assert read_summary(tmp_path.parent / tmp_path.name) is None  # summary.json absent
    assert json.loads((tmp_path / "s.json").read_text()) == {
        "a": None,
        "b": [None, 1.0],
        "c": [1, 2],
    }
    os.rename(tmp_path / "s.json", tmp_path / "summary.json")
    assert read_summary(tmp_path)["a"] is None


def test_where_the_analytic_method_does_not_apply_the_run_still_says_why(tmp_path: Path):
    """A free goal position is no task for the completed method: no ``analytic.csv``, the
    ``analytic`` block says why, and the optimal solve is the one the seed's method gets."""
    results = {}
    for method in ("complete", "seed"):
        data = small(name=method, analytic={"method": method})
        data["task"]["goal"]["x"] = None
        stage = stage_dir(tmp_path, method)
        summary = produce_run(parse_scenario(data), stage, solve_fn=real_solve, plots=False)
        results[method] = (stage, summary)
    stage, summary = results["complete"]
    analytic = summary["analytic"]
    assert analytic["method"] == "complete" and analytic["status"] == "not_applicable"
    assert analytic["reason"].startswith("task.goal.x: free")
    assert analytic["feasible"] is False and analytic["objective"] is None
    assert analytic["phases"] == [] and analytic["forces_from"] is None
    assert not (stage / "analytic.csv").exists() and (stage / "trajectory.csv").exists()
    seed_stage, seed = results["seed"]
    assert (seed_stage / "analytic.csv").exists() and seed["analytic"]["method"] == "seed"
    assert set(seed["analytic"]) == set(analytic)
    assert summary["status"] == seed["status"] == "solved"
    for key in ("objective", "iterations", "final_time"):
        assert summary[key] == seed[key], key
