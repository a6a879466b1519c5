# yaml-language-server: $schema=../horseleg.schema.json
#
# An in-line slider-crank: crank O-A 0.10 m about O (0, 0), connecting rod A-S 0.30 m, the slider
# pin S on a 0.5 kg block running along the x axis on the +x side (S at (0.40, 0) at t = 0).
# Bodies: crank, rod, block (3); pins O, A, S and the slider joint: 3 * 3 - 2 * 4 = 1.
# Mass model: bars of 1 kg/m; the block is a 0.5 kg point mass at S.
schema_version: 1
name: slider_crank
units: {length: m, angle: deg, mass: kg}

points:
  O: [0.0, 0.0]
  A: [0.10, 0.0]
  S: [0.40, 0.0]

ground: [O]

bodies:
  crank: {type: bar, points: [O, A], length: 0.10, density: 1.0}
  rod:   {type: bar, points: [A, S], length: 0.30, density: 1.0}
  block: {type: rigid, points: [S], mass: 0.5, com: S, inertia: 0.0}

joints:
  O: {type: revolute, bodies: [ground, crank]}
  A: {type: revolute, bodies: [crank, rod]}
  S: {type: revolute, bodies: [block, rod]}          # S is reported on the block
  slide: {type: translational, point: S, bodies: [ground, block], axis: [1.0, 0.0]}

drivers:
  crank:
    type: rotational
    axle: O
    pin: A
    function: {type: linear, value: 0.0, rate: 114.59155902616465}   # 2 rad/s

end_effector: S

analysis:
  type: kinematic
  t_end: 3.141592653589793
  dt: 0.001
