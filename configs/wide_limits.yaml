# Limits wide enough for the seed's analytic three-phase trajectory (analytic.method: seed) to
# be feasible: a long rail, a generous force limit, and a goal where that trajectory (target
# angle 4.15) ends: x = 2.256 m with the pendulum hanging at rest, the cart's speed left free
# (the seed's three phases never brake). Re-check the goal x if seed/analytic.py changes.
# The comparison test checks that the optimum is no worse than the seed's trajectory here;
# wide_limits_rest.yaml is the same course at rest at the goal, for the completed method.
name: wide-limits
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
  goal: {x: 2.25617582, theta: 3.141592653589793, dx: null, dtheta: 0.0}
  duration: {min: 0.5, max: 6.0}
obstacles:
  clearance: 0.02
  items:
    - box: {x: [-0.05, 0.05], y: [-1.0, -0.2]}
      name: post under the rail
analytic:
  method: seed         # the seed's three phases; the completed method cannot stop at this goal
  target_angle: 4.15   # raised 1.01 rad: the whole rod clears the post by 32 mm
ocp:
  intervals: 60
  degree: 4
  collocation: radau
  objective: {effort: 1.0, time: 1.0}
  warm_start: analytic
solver:
  max_iter: 3000
  tol: 1.0e-8
