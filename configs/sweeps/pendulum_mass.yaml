# A small sweep: a rest-to-rest transfer along the rail, no obstacles, for three pendulum
# masses and a tight and a loose force limit (six runs, a few seconds in all).
#   cartpend-ocp batch configs/sweeps/pendulum_mass.yaml --workers 2
name: transfer
model:
  cart_mass: 1.0
  pendulum_mass: 0.2
  rod_length: 0.3
limits:
  rail: [-0.5, 0.5]
  force: 20.0
task:
  start: {x: -0.3, theta: 3.141592653589793, dx: 0.0, dtheta: 0.0}
  goal:  {x: 0.3, theta: 3.141592653589793, dx: 0.0, dtheta: 0.0}
  duration: {min: 0.5, max: 4.0}
ocp:
  intervals: 40
  warm_start: linear
sweep:
  model.pendulum_mass: [0.1, 0.2, 0.4]
  limits.force: [0.6, 20.0]
