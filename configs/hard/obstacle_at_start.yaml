# A post right beside the hanging rod at the start: the straight-line guess drives the rod
# through it from the first interval on.
name: hard-obstacle-at-start
model:
  cart_mass: 1.0
  pendulum_mass: 0.2
  rod_length: 0.3
  gravity: 9.81
  pulley_radius: 0.028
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
    - box: {x: [-0.32, -0.22], y: [-1.0, -0.1]}
      name: post beside the start
ocp:
  intervals: 30
  degree: 4
  warm_start: linear
solver:
  time_budget: 60.0
