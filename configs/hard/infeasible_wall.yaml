# Truly infeasible: a wall reaching to 1 cm below the rail, with 2 cm clearance the pivot
# itself cannot pass over it, so the cart can never get from one side to the other.
name: infeasible-wall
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
    - box: {x: [-0.05, 0.05], y: [-1.0, -0.01]}
      name: wall
ocp:
  intervals: 20
  degree: 3
  warm_start: analytic
solver:
  time_budget: 25.0
  ipopt: {max_wall_time: 8.0}
