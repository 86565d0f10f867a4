"""Shared fixtures: the default scenario, its model, and a model with every friction term."""

from __future__ import annotations

from pathlib import Path

import pytest

from cartpend_ocp.physics.model import CartPendulum, Friction
from cartpend_ocp.scenario.loading import load_scenario
from cartpend_ocp.scenario.schema import Scenario

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


@pytest.fixture(scope="session")
def default_scenario() -> Scenario:
    """``configs/obstacle_course.yaml``: the seed's task on the AAU rig."""
    return load_scenario(CONFIGS / "obstacle_course.yaml")


@pytest.fixture(scope="session")
def model(default_scenario: Scenario) -> CartPendulum:
    """The default scenario's frictionless model (M 1 kg, m 0.2 kg, l 0.3 m)."""
    return default_scenario.model.to_model()


@pytest.fixture(scope="session")
def friction_model(model: CartPendulum) -> CartPendulum:
    """The default model with viscous and Coulomb friction on the cart and the pendulum."""
    return model.with_(
        friction=Friction(
            cart_viscous=0.8, cart_coulomb=0.3, pendulum_viscous=2e-3, pendulum_coulomb=1e-3
        )
    )
