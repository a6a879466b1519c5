# A free pendulum: one uniform bar O-A of 0.5 m and 2 kg/m (m = 1 kg) pinned to the ground at O,
# started horizontal (A on +x of O). 3 * 1 - 2 * 1 = 1 degree of freedom, no driver.
# Minimal coordinate: theta, the angle of O->A from +x; (m L^2 / 3) theta'' = -m g (L / 2) cos(theta).
schema_version: 1
name: pendulum
units: {length: m, angle: rad, mass: kg}

points:
  O: [0.0, 0.0]
  A: [0.5, 0.0]

ground: [O]

bodies:
  bar: {type: bar, points: [O, A], length: 0.5, density: 2.0}

joints:
  O: {type: revolute, bodies: [ground, bar]}

end_effector: A

analysis:
  type: dynamic
  t_end: 4.0
  dt: 0.001
  integrator: rk4
