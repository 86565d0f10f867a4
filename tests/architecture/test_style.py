"""The code keeps its style: ruff's lint (with the docstring and annotation rules) and format."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
RUFF = shutil.which("ruff", path=str(Path(sys.executable).parent)) or shutil.which("ruff")


@pytest.mark.skipif(RUFF is None, reason="ruff is not installed (pip install -e '.[test]')")
@pytest.mark.parametrize("command", [["check", "--no-cache"], ["format", "--check", "--no-cache"]])
def test_ruff_finds_nothing(command: list[str]):
    result = subprocess.run([RUFF, *command, "."], cwd=ROOT, capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_public_functions_are_documented_in_the_numpy_convention():
    """The rules are on: a public function without a docstring or annotations is refused."""
    if RUFF is None:
        pytest.skip("ruff is not installed")
    bad = "def exported(x):\n    return x\n"
    result = subprocess.run(
        [RUFF, "check", "--no-cache", "--stdin-filename", "cartpend_ocp/physics/probe.py", "-"],
        cwd=ROOT, input=bad, capture_output=True, text=True,
    )  # fmt: skip
    assert result.returncode == 1
    assert "D103" in result.stdout and "ANN001" in result.stdout and "ANN201" in result.stdout
