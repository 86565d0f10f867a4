"""The room works without ipywidgets: only ``explore/widgets.py`` imports it."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[2] / "cartpend_ocp"


def test_only_the_widgets_module_imports_ipywidgets():
    importers = set()
    for path in PACKAGE.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            if any(name.split(".")[0] == "ipywidgets" for name in names):
                importers.add(path.relative_to(PACKAGE).as_posix())
    assert importers == {"explore/widgets.py"}


def test_the_room_loads_without_importing_ipywidgets():
    code = (
        "import sys; import cartpend_ocp, cartpend_ocp.explore, cartpend_ocp.explore.figures; "
        "assert 'ipywidgets' not in sys.modules, 'ipywidgets imported'"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
