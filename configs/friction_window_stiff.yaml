# A window course (a post below and a ceiling block above the rail, a 0.2 m window) with stiff
# cart friction: Coulomb 0.8 N, as a worn belt or a tight bearing would give.
# What it shows: the stronger Coulomb force makes every cart reversal a larger jump of the
# acceleration (0.8 m/s^2 and more), so the uniform mesh is furthest from verified here
# (failed after the whole budget, 121 s, defect 2.1e-3), and a first solve at the real
# smoothing from the analytic start ends infeasible on a single mesh. Solved at smoothing 0.1
# and 0.03 first and then on a mesh cut at its reversals, it verifies on 176 intervals in 17
# phases, dense clearance 20.0 mm, J = 40.7.
name: friction-window-stiff
model:
  cart_mass: 1.0
  pendulum_mass: 0.2
  rod_length: 0.3
  gravity: 9.81
  pulley_radius: 0.028
  friction:
    cart_viscous: 1.8
    cart_coulomb: 0.8
    pendulum_viscous: 0.0015
    pendulum_coulomb: 0.002
    smoothing: 0.01
limits:
  rail: [-0.5, 0.5]
  force: 30.0
task:
  start: {x: -0.35, theta: 3.141592653589793, dx: 0.0, dtheta: 0.0}
  goal:  {x: 0.35, theta: 3.141592653589793, dx: 0.0, dtheta: 0.0}
  duration: {min: 0.5, max: 6.0}
obstacles:
  clearance: 0.02
  items:
    - box: {x: [-0.08, 0.02], y: [-1.0, -0.1]}
      name: post under the rail
    - box: {x: [-0.08, 0.02], y: [0.1, 1.0]}
      name: ceiling block over the post
ocp:
  intervals: 100
  degree: 4
  warm_start: analytic
