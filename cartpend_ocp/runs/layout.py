"""The files of a run directory (``docs/run-directory.md``), by name.

Shared by what writes runs (:mod:`cartpend_ocp.runs.rundir`) and what reads them back
(:mod:`cartpend_ocp.runs.record`).
"""

from __future__ import annotations

from cartpend_ocp.physics.files import MEBIBYTE

SUMMARY = "summary.json"
CONFIG = "config.yaml"
LOG = "solve.log"
PLOTS = "plots"
DONE_MARK = ".done"
"""Written last by :func:`~cartpend_ocp.runs.rundir.produce_run`; its absence means the
producer died."""
RUN_FIELDS = (
    "name",
    "status",
    "objective",
    "final_time",
    "iterations",
    "solve_seconds",
    "max_abs_force",
    "min_clearance",
    "rail_margin",
    "verification",
    "analytic",
)
"""The fields every run's ``summary.json`` has (null where a run has no value), by which a run
directory of this tool is recognised (:func:`~cartpend_ocp.runs.rundir.is_run_dir`)."""
MAX_SUMMARY_BYTES = 16 * MEBIBYTE
"""Largest ``summary.json`` read back (a run's is some kilobytes, 200 KB at 5000 intervals)."""
