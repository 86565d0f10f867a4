"""The compiled path: the same numbers as CasADi's, loaded from the index the second time,
and CasADi's own functions without a compiler (the default needs none)."""

from __future__ import annotations

import numpy as np
import pytest

from cartpend_ocp.identify import compiled as compiled_module
from cartpend_ocp.identify import derivatives
from cartpend_ocp.identify.design_nlp import InformationStructure, information_functions
from cartpend_ocp.nlp import jit

ESTIMATED = ("cart_mass",)
LOCAL = np.concatenate([[0.0, 3.0, 0.1, -0.4, 0.0005, 3.0, 0.11, -0.41], [1.0]])
ARGS = (1.5, 0.005, [1.0, 0.2, 0.3, 9.81, 1.8, 0.55, 8e-4, 2.5e-3], 1e-3, [1.05])


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("CARTPEND_OCP_CACHE", str(tmp_path))
    derivatives.local_functions.cache_clear()
    yield tmp_path / "jit"
    derivatives.local_functions.cache_clear()


@pytest.mark.skipif(jit.compiler() is None, reason="no C compiler")
def test_compiled_derivatives_equal_casadis_and_load_from_the_index(cache, monkeypatch):
    plain = derivatives.local_functions(ESTIMATED, 1, False)
    built = derivatives.local_functions(ESTIMATED, 1, True)
    assert built.jacobian.class_name() == "External"
    for name in ("jacobian", "hessian"):
        extra = [[0.3, -1.0, 2.0, 0.5]] if name == "hessian" else []
        expected = np.asarray(getattr(plain, name)(LOCAL, *ARGS, *extra))
        np.testing.assert_allclose(
            np.asarray(getattr(built, name)(LOCAL, *ARGS, *extra)), expected, rtol=1e-12
        )
    assert len(list((cache / "index").glob("identify-interval-*.json"))) == 1

    def no_compiling(functions):
        raise AssertionError("compiled again instead of loading from the index")

    monkeypatch.setattr(compiled_module, "compile_functions", no_compiling)
    derivatives.local_functions.cache_clear()
    again = derivatives.local_functions(ESTIMATED, 1, True)
    assert again.jacobian.class_name() == "External"


def test_without_a_compiler_the_functions_stay_casadis(cache, monkeypatch):
    monkeypatch.setattr(compiled_module, "compiler", lambda: None)
    local = derivatives.local_functions(ESTIMATED, 1, True)
    assert local.jacobian.class_name() != "External"
    f, grad = information_functions(InformationStructure(3, 1, (0,)), True)
    assert f.class_name() != "External" and grad.n_out() == 2
    assert not cache.exists()


def test_a_failing_compiler_falls_back(cache, monkeypatch):
    def broken(functions):
        raise OSError("the compiler crashed")

    monkeypatch.setattr(compiled_module, "compiler", lambda: "/usr/bin/cc")
    monkeypatch.setattr(compiled_module, "compile_functions", broken)
    assert compiled_module.compiled("interval", ("x",), lambda: []) is None
