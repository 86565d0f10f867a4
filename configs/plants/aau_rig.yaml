# A plant for `cartpend-ocp track RUN_DIR --plant configs/plants/aau_rig.yaml`: the AAU rig as
# the tracking benchmark models it, whatever the plan assumed. The cart's mass within +-10 % of
# the model's and the rod within +-1 %; each friction within +-30 % of the rig's (the nominal
# values, which a plan made without friction does not have); encoder readings with 0.2 mm and
# 1.5 mrad of noise, read one sample late; Coulomb friction close to a sign function. The
# controller's table is written for such a rig: its rates differenced from the positions, its
# reference one sample late (docs/tracking.md).
tracking:
  rate: 200.0
  rates: difference
  delay: 1
plant:
  parameters:
    cart_mass: {relative: 0.10}
    rod_length: {relative: 0.01}
    friction.cart_viscous: {relative: 0.30, nominal: 1.8}
    friction.cart_coulomb: {relative: 0.30, nominal: 0.45}
    friction.pendulum_viscous: {relative: 0.30, nominal: 0.0015}
    friction.pendulum_coulomb: {relative: 0.30, nominal: 0.002}
  smoothing: 1.0e-4
  sensor:
    noise: {x: 2.0e-4, theta: 1.5e-3}
    delay: 1
    velocity: difference
