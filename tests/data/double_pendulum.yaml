# A double pendulum of two uniform bars (1 kg/m): O-A of 0.5 m pinned to the ground at O, A-B of
# 0.4 m pinned to the first at A. Started at rest with O->A at -30 deg and A->B horizontal.
# 3 * 2 - 2 * 2 = 2 degrees of freedom, no driver.
schema_version: 1
name: double_pendulum
units: {length: m, angle: deg, mass: kg}

points:
  O: [0.0, 0.0]
  A: [0.4330127018922193, -0.25]   # 0.5 (cos -30 deg, sin -30 deg)
  B: [0.8330127018922193, -0.25]

ground: [O]

bodies:
  upper: {type: bar, points: [O, A], length: 0.5, density: 1.0}
  lower: {type: bar, points: [A, B], length: 0.4, density: 1.0}

joints:
  O: {type: revolute, bodies: [ground, upper]}
  A: {type: revolute, bodies: [upper, lower]}

end_effector: B

analysis:
  type: dynamic
  t_end: 4.0
  dt: 0.001
  integrator: rk4
