# The default obstacle course (obstacle_course.yaml) with a ceiling block over the post, leaving
# a window 0.2 m high at the rail (y from -0.1 to 0.1), and the rig's friction.
# What it shows: the pendulum is pumped and passes the window near horizontal; with friction
# there are about 25 velocity reversals in 6 s, each a flip of the Coulomb force. On the uniform
# mesh with bisection refinement it failed after 10 attempts and the whole time budget (121 s,
# defect 2.7e-3); solved at smoothing 0.1 and 0.03 first and then on a mesh cut at its
# reversals it verifies on 208 intervals in 23 phases, dense clearance 20.0 mm, J = 34.0, in
# about 2.5x the time of the same course without friction (benchmarks/README.md).
name: friction-course
model:
  cart_mass: 1.0
  pendulum_mass: 0.2
  rod_length: 0.3
  gravity: 9.81
  pulley_radius: 0.028
  friction:
    cart_viscous: 1.8
    cart_coulomb: 0.45
    pendulum_viscous: 0.0015
    pendulum_coulomb: 0.002
    smoothing: 0.01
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
    - box: {x: [-0.08, 0.02], y: [-1.0, -0.1]}
      name: post under the rail
    - circle: {center: [0.25, 0.2], radius: 0.05}
      name: ball above the rail
    - box: {x: [-0.08, 0.02], y: [0.1, 1.0]}
      name: ceiling block over the post
ocp:
  intervals: 100
  degree: 4
  warm_start: analytic
