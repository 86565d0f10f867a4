"""The generated C law equals the Python law."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from cartpend_ocp.control.export import (
    c_source,
    compile_shared,
    evaluate_entry_point,
    law_function,
    load_entry_point,
)
from cartpend_ocp.control.tvlqr import design


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
def test_the_compiled_law_equals_the_python_law_on_random_states(tmp_path, course):
    scenario, solution = course
    table = design(solution.trajectory, scenario.model.to_model(), scenario.limits.force)
    source = tmp_path / "gains.c"
    source.write_text(c_source(table, "test"))
    law = load_entry_point(compile_shared(source))
    rng = np.random.default_rng(4)
    t = np.concatenate(
        [rng.uniform(-0.5, table.t[-1] + 2, 3000), table.t, table.t + 0.999999 * table.period]
    )
    states = table.reference[table.index(t)] + rng.normal(size=(t.size, 4)) * [0.05, 0.3, 0.3, 2]
    python = table.law(t, states)
    assert np.mean(np.abs(python) >= table.force_limit) > 0.01  # the clip is exercised
    np.testing.assert_allclose(evaluate_entry_point(law, t, states), python, rtol=1e-13, atol=1e-12)
    casadi = np.asarray(law_function(table).map(t.size)(t[None], states.T)).ravel()
    np.testing.assert_allclose(casadi, python, rtol=1e-13, atol=1e-12)
    assert f"{table.rows} rows" in source.read_text()[:400]
