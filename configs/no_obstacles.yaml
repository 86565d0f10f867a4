# The seed's rail and rig without obstacles: move the hanging pendulum from -0.35 m to 0.35 m
# and bring it to rest, trading effort against time.
name: no-obstacles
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
  goal: {x: 0.35, theta: 3.141592653589793, dx: 0.0, dtheta: 0.0}
  duration: {min: 0.5, max: 6.0}
ocp:
  intervals: 60
  degree: 3
  collocation: radau
  objective: {effort: 1.0, time: 1.0}
  warm_start: linear
solver:
  max_iter: 3000
  tol: 1.0e-8
