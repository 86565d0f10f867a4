"""Assembled NLP derivatives with friction: the general structure's, against CasADi's AD."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np

from cartpend_ocp.config import load_scenario
from cartpend_ocp.derivatives import derivative_functions
from cartpend_ocp.transcription import CollocationProblem, Structure, scenario_parameters

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def test_assembled_derivatives_with_friction_match_casadi_ad():
    """``g``, its Jacobian and the Hessian's upper triangle equal AD of the whole NLP."""
    kelly = load_scenario(CONFIGS / "kelly_swingup.yaml")
    coefficients = {"cart_viscous": 0.3, "cart_coulomb": 0.2, "pendulum_coulomb": 0.01}
    friction = kelly.model.friction.model_copy(update=coefficients)
    scenario = kelly.with_changes(model={"friction": friction}, ocp={"intervals": 4})
    problem = CollocationProblem(Structure.of(scenario))
    assert problem.structure.friction
    nlp, functions = problem.nlp, derivative_functions(problem)
    rng = np.random.default_rng(3)
    w = rng.normal(size=problem.size)
    p = scenario_parameters(scenario)
    lam = rng.normal(size=nlp["g"].numel())
    lam_g = ca.MX.sym("lam_g", nlp["g"].numel())
    lagrangian = 0.7 * nlp["f"] + ca.dot(lam_g, nlp["g"])
    hessian = ca.triu(ca.hessian(lagrangian, nlp["x"])[0])
    reference = ca.Function(
        "reference",
        [nlp["x"], nlp["p"], lam_g],
        [nlp["g"], ca.jacobian(nlp["g"], nlp["x"]), hessian],
    )
    g_ref, jac_ref, hess_ref = (m.full() for m in reference(w, p, lam))
    g, jac = functions["jac_g"](w, p)
    hess = functions["hess_lag"](w, p, 0.7, lam)
    np.testing.assert_allclose(g.full(), g_ref, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(jac.full(), jac_ref, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(hess.full(), hess_ref, rtol=1e-10, atol=1e-10)
    assert hess.sparsity().is_triu()
