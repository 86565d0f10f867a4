# A plant for `cartpend-ocp track RUN_DIR --plant configs/plants/aau_rig.yaml`: the AAU rig as
# the tracking benchmark models it. The cart's mass within +-10 % of the model's, each friction
# within +-30 % of the plan's (nominal values for a plan without friction: the rig's), the rod
# within +-1 %; encoder readings with 0.2 mm and 1.5 mrad of noise, read one sample late; the
# Coulomb friction near a sign function. The controller's table is written for such a rig:
# rates differenced from the positions, the reference one sample late.
tracking:
  rate: 200.0
  rates: difference
  delay: 1
plant:
  parameters:
    cart_mass: {relative: 0.10}
    rod_length: {relative: 0.01}
    friction.cart_viscous: {relative: 0.30}
    friction.cart_coulomb: {relative: 0.30}
    friction.pendulum_viscous: {relative: 0.30}
    friction.pendulum_coulomb: {relative: 0.30}
  smoothing: 1.0e-4
  sensor:
    noise: {x: 2.0e-4, theta: 1.5e-3}
    delay: 1
    velocity: difference
