# M. Kelly, "An Introduction to Trajectory Optimization: How to Do Your Own Direct
# Collocation", SIAM Review 59(4), 2017, section 6 and appendix E: cart-pole swing-up.
# Cart 1.0 kg, pole 0.3 kg (point mass at the end), l = 0.5 m, move the cart 1 m in 2 s,
# |u| <= 20 N, |x| <= 2 m, minimise integral u^2 dt.
# Kelly's angle q2 is measured from hanging down; in our convention theta = pi - q2
# (his bob at (x + l sin q2, -l cos q2) is ours at (x + l sin theta, l cos theta)),
# so the pole starts hanging (theta = pi) and ends upright (theta = 0).
# With the force held constant per interval the optimum converges to about 58.81 N^2 s.
name: kelly-swingup
model:
  cart_mass: 1.0
  pendulum_mass: 0.3
  rod_length: 0.5
  gravity: 9.81
limits:
  rail: [-2.0, 2.0]
  force: 20.0
task:
  start: {x: 0.0, theta: 3.141592653589793, dx: 0.0, dtheta: 0.0}
  goal: {x: 1.0, theta: 0.0, dx: 0.0, dtheta: 0.0}
  duration: 2.0
ocp:
  intervals: 100
  degree: 3
  collocation: radau
  objective: {effort: 1.0, time: 0.0}
  warm_start: linear
