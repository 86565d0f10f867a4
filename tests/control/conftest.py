"""Fixtures of the control room's tests: verified plans of Kelly's swing-up and the default
course, and a small Monte Carlo plant."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cartpend_ocp.scenario.loading import load_scenario
from cartpend_ocp.solve.api import solve_scenario

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


def solved(file: str):
    """A shipped scenario and its verified solution."""
    scenario = load_scenario(CONFIGS / file)
    solution = solve_scenario(scenario)
    assert solution.solved
    return scenario, solution


@pytest.fixture(scope="session")
def kelly():
    """Kelly's swing-up (T = 2 s fixed, 100 intervals of 20 ms: 4 controller periods each)."""
    return solved("kelly_swingup.yaml")


@pytest.fixture(scope="session")
def course():
    """The default obstacle course (frictionless), verified."""
    return solved("obstacle_course.yaml")


def symplectic_dare(A, B, Q, R) -> np.ndarray:
    """The DARE's solution from the stable eigenvectors of the symplectic matrix: a method
    independent of the doubling algorithm under test."""
    n = A.shape[0]
    G = B @ np.linalg.solve(R, B.T)
    inv_t = np.linalg.inv(A).T
    Z = np.block([[A + G @ inv_t @ Q, -G @ inv_t], [-inv_t @ Q, inv_t]])
    values, vectors = np.linalg.eig(Z)
    stable = vectors[:, np.abs(values) < 1]
    return np.real(stable[n:] @ np.linalg.inv(stable[:n]))


@pytest.fixture(scope="session")
def reference_dare():
    """:func:`symplectic_dare`."""
    return symplectic_dare
