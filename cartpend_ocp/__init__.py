"""cartpend_ocp: trajectory planning for the AAU cart-pendulum rig.

Symbolic cart-pendulum dynamics in CasADi, the seed report's analytic three-phase trajectory,
and a direct-collocation NLP solved with Ipopt that keeps the rod clear of obstacles, the cart
on its rail and the force within the motor's limit.
"""

from cartpend_ocp.physics.model import STATE_NAMES, CartPendulum, Friction

__all__ = ["STATE_NAMES", "CartPendulum", "Friction"]
__version__ = "0.1.0"
