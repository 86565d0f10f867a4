# The seed's course with a 6 N force limit: the pendulum has to be pumped up over several
# swings to pass the post.
name: hard-tight-force
model:
  cart_mass: 1.0
  pendulum_mass: 0.2
  rod_length: 0.3
  gravity: 9.81
  pulley_radius: 0.028
limits:
  rail: [-0.5, 0.5]
  force: 6.0
task:
  start: {x: -0.35, theta: 3.141592653589793, dx: 0.0, dtheta: 0.0}
  goal:  {x: 0.35, theta: 3.141592653589793, dx: 0.0, dtheta: 0.0}
  duration: {min: 0.5, max: 6.0}
obstacles:
  clearance: 0.02
  items:
    - box: {x: [-0.08, 0.02], y: [-1.0, -0.1]}
      name: post under the rail
ocp:
  intervals: 40
  degree: 4
  warm_start: linear
solver:
  time_budget: 60.0
