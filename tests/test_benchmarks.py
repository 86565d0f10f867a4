"""The benchmark script runs end to end in its quick mode and writes well-formed results."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "run.py"
SECTIONS = (
    "peers", "kelly", "course", "jit", "warm_starts", "throughput", "accuracy", "tracking",
    "explore",
)  # fmt: skip


@pytest.mark.slow
def test_quick_benchmark_writes_results(tmp_path):
    command = [sys.executable, str(SCRIPT), "--quick", "--out", str(tmp_path)]
    done = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["mode"] == "quick"
    for section in SECTIONS:
        assert results[section], section
    for row in results["kelly"]:
        assert row["iterations"] > 0 and row["solve_seconds"]["median"] > 0
        assert 0 < row["function_share"] < 1 and row["peak_rss_mib"] > 0
    modes = {(w, m) for w in (1, 2) for m in ("rebuild", "reuse", "neighbour")}
    for section in ("throughput", "batch"):
        assert {(t["workers"], t["mode"]) for t in results[section]} == modes, section
        assert all(t["solved"] == t["runs"] for t in results[section]), section
    chained = [t for t in results["throughput"] if t["mode"] == "neighbour"]
    assert all(t["neighbour_starts"] > 0 for t in chained)
    assert all(t["median_iterations"] < 13 for t in chained)
    dask = results["dask"]  # the test extras have Dask
    assert sorted((t["workers"], t["mode"]) for t in dask) == [
        (w, m) for w in (1, 2) for m in ("dask", "dask-neighbour")
    ]
    assert all(t["neighbour_starts"] > 0 for t in dask if t["mode"] == "dask-neighbour")
    assert all(t["solved"] == t["runs"] and t["processes"] <= t["workers"] for t in dask)
    capacity = results["parallel_capacity"]  # a timing: its size belongs to the report
    assert len(capacity["ratios"]) == 3 and capacity["ratio"] > 0
    pictures = results["pictures"]
    assert [t["plots"] for t in pictures] == [False, True]
    assert [t["pictures"] for t in pictures] == [0, 3 * pictures[1]["runs"]]
    assert all(t["solved"] == t["runs"] for t in pictures)
    for case in results["explore"].values():  # every slider step answered, no solver rebuilt
        assert case["summary"]["steps"] == 2 and case["rebuilt"] == 0
    report = (tmp_path / "results.md").read_text()
    for heading in (
        "## Headline",
        "## Targets",
        "## Warm starts",
        "## Batch throughput",
        "on Dask",
        "## What pictures cost a batch",
    ):
        assert heading in report
    assert "nan" not in report.split("## Targets")[1].split("##")[0]
