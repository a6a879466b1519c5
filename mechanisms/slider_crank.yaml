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

# Expectations, checked by `horseleg check` (and by `make test`), from the closed form of the in-line
# slider-crank (crank r = 0.10, rod l = 0.30 m): x_S = r cos(theta) + sqrt(l^2 - r^2 sin^2(theta)).
# - The stroke is 2 r = 0.2 m (dead centres at theta = 0 and 180 deg), on the line y = 0 (S is no
#   foot: the file has no gait: block, so it gets the path metrics): a straight path, run through twice
#   a cycle (0.4 m), in equal times by symmetry (time ratio 1).
# - The slide's travel from the reference pose (S at 0.40) is x_S - 0.40, so it spans the stroke.
# - S at theta = 90 deg is at sqrt(l^2 - r^2) = 0.2828427 m, at 180 deg at l - r = 0.2 m.
# A step of 0.11 deg of crank moves a sampled extreme by under 1e-7 m: hence the tolerances.
expect:
  targets:
    - {name: stroke 2r, metric: stroke, value: 0.2, tolerance: 1.0e-6}
    - {name: stays on the axis, metric: straightness, max: 1.0e-12}
    - {name: path 4r a cycle, metric: path_length, value: 0.4, tolerance: 1.0e-6}
    - {name: equal strokes, metric: time_ratio, value: 1.0, tolerance: 1.0e-6}
    - name: S at crank 90 and 180 deg
      path:
        point: S
        samples:
          - [0.7853981633974483, 0.28284271247461906, 0.0]
          - [1.5707963267948966, 0.2, 0.0]
      tolerance: 1.0e-6
