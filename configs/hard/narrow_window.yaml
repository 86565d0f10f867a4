# A post below and a beam above the rail leave a window 0.24 m high: with 2 cm clearance
# the rod passes it only within about 20 degrees of horizontal.
name: hard-narrow-window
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
    - box: {x: [-0.05, 0.05], y: [-1.0, -0.12]}
      name: post
    - box: {x: [-0.05, 0.05], y: [0.12, 1.0]}
      name: beam
ocp:
  intervals: 30
  degree: 4
  warm_start: linear
solver:
  time_budget: 60.0
