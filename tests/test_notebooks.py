"""The notebooks: stored without outputs, and each runs top to bottom on small settings."""

from __future__ import annotations

import time
from pathlib import Path

import nbclient
import nbformat
import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))
SMALL = {
    "03_optimal_trajectory.ipynb": (
        'SCENARIO = "obstacle_course.yaml"\nINTERVALS = 40\n'
        'SWEEP_SCENARIO = "no_obstacles.yaml"\nSWEEP_WEIGHTS = [0.5, 2.0]\n'
    ),
    "04_tracking.ipynb": 'SCENARIO = "obstacle_course.yaml"\nRUNS = 8\nSEED = 1\n',
    "06_identification.ipynb": (
        'SCENARIO = "obstacle_course.yaml"\nDURATION = 6.0\nDESIGN_ITERATIONS = 20\n'
        'REPLAN = "no_obstacles.yaml"\nSEED = 0\n'
    ),
    "07_explore.ipynb": (
        'SCENARIO = "obstacle_course.yaml"\nANALYTIC_SCENARIO = "two_posts.yaml"\n'
        "FUNNEL_RUNS = 4\nBUDGET = 2.0\n"
    ),
}
"""Replacement ``parameters`` cells: fewer intervals and sweep points than a person would use."""
SECONDS = 60
"""Most a notebook may take at the small settings (generous on a loaded 2-core machine)."""


def test_there_are_the_notebooks():
    names = {path.name for path in NOTEBOOKS}
    assert names >= {"05_friction.ipynb", "06_identification.ipynb", "07_explore.ipynb"}
    assert len(NOTEBOOKS) == 7


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_stored_without_outputs(path):
    assert_no_outputs(nbformat.read(path, as_version=4), path.name)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_runs_top_to_bottom(path):
    book = nbformat.read(path, as_version=4)
    set_parameters(book, SMALL.get(path.name))
    began = time.perf_counter()
    nbclient.NotebookClient(
        book, timeout=SECONDS, kernel_name="python3", resources={"metadata": {"path": path.parent}}
    ).execute()
    assert time.perf_counter() - began < SECONDS
    images = [
        output
        for cell in book.cells
        if cell.cell_type == "code"
        for output in cell.outputs
        if "image/png" in output.get("data", {})
    ]
    assert images, f"{path.name} shows no figure"


def assert_no_outputs(book, name: str) -> None:
    """Every code cell of ``book`` has no outputs and no execution count."""
    for index, cell in enumerate(book.cells):
        if cell.cell_type != "code":
            continue
        assert not cell.outputs, f"{name}: cell {index} stores outputs"
        assert cell.execution_count is None, f"{name}: cell {index} stores an execution count"


def set_parameters(book, source: str | None) -> None:
    """Replace the source of the cell tagged ``parameters`` (when ``source`` is given)."""
    if source is None:
        return
    tagged = [c for c in book.cells if "parameters" in c.metadata.get("tags", [])]
    assert len(tagged) == 1, "expected one cell tagged 'parameters'"
    tagged[0].source = source
