# The wide-limits course (wide_limits.yaml) made rest to rest: the same rail, force limit, post
# and goal x, but the cart must stop at the goal (dx: 0) and the raise angle is the completed
# method's choice (target_angle: null). The seed's three phases cannot do this (they never
# brake), nor can wide_limits.yaml's raise to 4.15 rad: without carries its five-phase transfer
# already covers 2.78 m of the 2.61 m. The completed method (analytic.method: complete) chooses
# a raise of 0.955 rad whose raise, swing over and lowering cover exactly 2.61 m with carries of
# zero length; the post is passed near the end of the raise. The CI comparison sets this
# feasible analytic trajectory's cost beside the optimum's.
name: wide-limits-rest
model:
  cart_mass: 1.0
  pendulum_mass: 0.2
  rod_length: 0.3
  gravity: 9.81
  pulley_radius: 0.028
limits:
  rail: [-1.0, 5.0]
  force: 50.0
task:
  start: {x: -0.35, theta: 3.141592653589793, dx: 0.0, dtheta: 0.0}
  goal: {x: 2.25617582, theta: 3.141592653589793, dx: 0.0, dtheta: 0.0}
  duration: {min: 0.5, max: 6.0}
obstacles:
  clearance: 0.02
  items:
    - box: {x: [-0.05, 0.05], y: [-1.0, -0.2]}
      name: post under the rail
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
