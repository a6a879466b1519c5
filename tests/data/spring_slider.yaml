# A 0.5 kg block sliding along the x axis, tied to the ground point O by a spring-damper.
# The block's point S starts at x = 0.3 m; free length 0.2 m, so the spring starts stretched by 0.1 m.
# Gravity is normal to the slide and the joint carries it. Along the slide:
#   m x'' = -k (x - free_length) - c x' + actuator_force.
# 3 * 1 - 2 * 1 = 1 degree of freedom, no driver.
schema_version: 1
name: spring_slider
units: {length: m, angle: rad, mass: kg}

points:
  O: [0.0, 0.0]
  S: [0.3, 0.0]

ground: [O]

bodies:
  block: {type: rigid, points: [S], mass: 0.5, com: S, inertia: 0.0}

joints:
  slide: {type: translational, point: S, bodies: [ground, block], axis: [1.0, 0.0]}

forces:
  spring: {type: spring_damper, points: [O, S], bodies: [ground, block], stiffness: 50.0, free_length: 0.2}

end_effector: S

analysis:
  type: dynamic
  t_end: 2.0
  dt: 0.001
  integrator: rk4
