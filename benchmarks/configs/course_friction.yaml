# The default obstacle course planned with the AAU rig's friction, for the tracking benchmark
# (benchmarks/tracking_suite.py). What verifies today: Coulomb smoothing 0.03 (0.01 ends
# infeasible after 131 s), 300 intervals of degree 4 (100 and 200 converge but leave a defect
# of 1e-4 to 3e-4 near the velocity reversals), and a time budget of 400 s (a solve takes
# 80-130 s and is refined to about 313 intervals).
name: course-friction
model:
  cart_mass: 1.0
  pendulum_mass: 0.2
  rod_length: 0.3
  gravity: 9.81
  pulley_radius: 0.028
  friction:
    cart_viscous: 1.8
    cart_coulomb: 0.45
    pendulum_viscous: 0.0015
    pendulum_coulomb: 0.002
    smoothing: 0.03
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
    # shifted 3 cm left of the seed's [-0.05, 0.05]: lowering at the goal with the bob
    # trailing left sweeps to x = 0.05, which left the seed's box 0 mm short of the clearance
    - box: {x: [-0.08, 0.02], y: [-1.0, -0.1]}
      name: post under the rail
    - circle: {center: [0.25, 0.2], radius: 0.05}
      name: ball above the rail
analytic:
  target_angle: null
ocp:
  intervals: 300
  degree: 4
  collocation: radau
  objective: {effort: 1.0, time: 1.0}
  warm_start: analytic
solver:
  max_iter: 3000
  tol: 1.0e-8
  time_budget: 400
