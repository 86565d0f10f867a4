# Two posts under the rail, one early and one late, with a free stretch between them: what the
# completed analytic method (analytic.method: complete, the default) is for. It raises the
# pendulum to 0.70 rad, passes the first post in the accelerating carry (bob trailing), swings
# over through hanging where nothing stands, passes the second post in the braking carry (bob
# leading) and lowers it to rest at the goal: a feasible analytic trajectory whose cost the
# CI comparison sets beside the optimum's. The posts' tops at -0.25 m ask for a raise of at least
# 0.70 rad; the rail leaves room for carries of about 0.18 s. The ball above the rail keeps
# raises beyond horizontal honest.
name: two-posts
model:
  cart_mass: 1.0
  pendulum_mass: 0.2
  rod_length: 0.3
  gravity: 9.81
  pulley_radius: 0.028
limits:
  rail: [-0.5, 3.3]
  force: 20.0
task:
  start: {x: -0.35, theta: 3.141592653589793, dx: 0.0, dtheta: 0.0}
  goal: {x: 3.15, theta: 3.141592653589793, dx: 0.0, dtheta: 0.0}
  duration: {min: 0.5, max: 6.0}
obstacles:
  clearance: 0.02
  items:
    - box: {x: [0.20, 0.26], y: [-1.0, -0.25]}
      name: first post
    - box: {x: [2.47, 2.53], y: [-1.0, -0.25]}
      name: second post
    - circle: {center: [1.4, 0.2], radius: 0.05}
      name: ball above the rail
analytic:
  method: complete
  target_angle: null
ocp:
  intervals: 60
  degree: 4
  collocation: radau
  objective: {effort: 1.0, time: 1.0}
  warm_start: analytic
solver:
  max_iter: 3000
  tol: 1.0e-8
