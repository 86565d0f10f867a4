# A swing-up with the rig's friction (seed Table 1.1 and section 1.4): from hanging at rest to
# upright at rest at x = 0, with viscous and Coulomb friction on the cart and on the pendulum.
# What it shows: every pumping swing reverses the cart and the pendulum, and the smoothed
# Coulomb friction flips within 0.5-2 ms at each reversal, far inside one 30 ms mesh interval.
# On the uniform mesh (ocp.friction.mesh: uniform) this plan ends "converged, not verified"
# (interval defect 6e-3 after 11 attempts); solved at smoothing 0.1 and 0.03 first and then on
# a mesh cut at its 6 fast reversals (docs/method.md, "Friction") it verifies on 128
# intervals in 7 phases: J = 50.2, T = 2.98 s. Without friction the same task takes the
# longest duration allowed (T = 5 s, J = 17.3): friction makes slow pumping expensive.
name: friction-swingup
model:
  cart_mass: 1.1
  pendulum_mass: 0.22
  rod_length: 0.3
  gravity: 9.81
  pulley_radius: 0.028
  friction:
    cart_viscous: 2.5        # b_cv [N s/m]
    cart_coulomb: 0.7        # b_cc [N]
    pendulum_viscous: 0.002  # b_pv [N m s]
    pendulum_coulomb: 0.002  # b_pc [N m]
    smoothing: 0.01          # eps [m/s, rad/s] of tanh(v / eps)
limits:
  rail: [-0.5, 0.5]
  force: 15.0
task:
  start: {x: 0.0, theta: 3.141592653589793, dx: 0.0, dtheta: 0.0}
  goal:  {x: 0.0, theta: 0.0, dx: 0.0, dtheta: 0.0}
  duration: {min: 1.0, max: 5.0}
ocp:
  intervals: 100
  degree: 3
  warm_start: analytic
  # how a plan with Coulomb friction is solved (these are the defaults):
  friction: {mesh: reversals, smoothing_path: [0.1, 0.03], rounds: 4}
