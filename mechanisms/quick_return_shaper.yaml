# yaml-language-server: $schema=../horseleg.schema.json
#
# A crank-and-slotted-lever quick return, the drive of a shaper: the crank pin A turns on a circle of
# radius r = 0.10 m about O and slides in the slot of a lever pivoted at Q, d = 0.20 m below O. The
# lever's end B pushes the ram C along the line y = 0.27 m through a link B-C of 0.30 m.
#   The lever swings between the two positions where Q->A is tangent to the crank circle, at
#   asin(r / d) = 30 deg either side of the vertical. The crank turns pi + 2 asin(r / d) = 240 deg
#   for one stroke of the ram and pi - 2 asin(r / d) = 120 deg for the other: a time ratio of 2, the
#   slow stroke the cutting one. At both ends of the swing B is at height -0.2 + 0.5 cos(30 deg),
#   so the link leans the same way and the ram's stroke is the lever end's: 2 * 0.5 sin(30 deg) = 0.5 m.
# Bodies: crank, the block that rides in the slot, lever, link, ram (5); pins O, A, Q, B, C and the
# two sliders (the block in the slot, the ram on its guide): 3 * 5 - 2 * 7 = 1.
# The ram's point C is no foot (no gait: block): it gets the path metrics of docs/metrics.md.
# Mass model: bars of 1 kg/m; the block 0.1 kg and the ram 2 kg, point masses at A and C.
schema_version: 1
name: quick_return_shaper
units: {length: m, angle: deg, mass: kg}

points:
  O: [0.0, 0.0]                  # crank axle
  A: [0.10, 0.0]                 # crank pin, on +x of O at t = 0
  Q: [0.0, -0.20]                # lever pivot, d below O
  B: {line: [Q, A], distance: 0.5}   # the lever's end, 0.5 m from Q through the crank pin
  C: [0.52274, 0.27]             # the ram's point, |BC| = 0.30 on its guide y = 0.27 (the length fixes it)

ground: [O, Q]

bodies:
  crank: {type: bar, points: [O, A], length: 0.10, density: 1.0}
  block: {type: rigid, points: [A], mass: 0.1, com: A, inertia: 0.0}
  lever: {type: bar, points: [Q, B], density: 1.0}
  link:  {type: bar, points: [B, C], length: 0.30, density: 1.0}
  ram:   {type: rigid, points: [C], mass: 2.0, com: C, inertia: 0.0}

joints:
  O: {type: revolute, bodies: [ground, crank]}
  A: {type: revolute, bodies: [crank, block]}
  slot: {type: translational, point: A, bodies: [lever, block], axis: [0.10, 0.20]}   # along Q->A
  Q: {type: revolute, bodies: [ground, lever]}
  B: {type: revolute, bodies: [lever, link]}
  C: {type: revolute, bodies: [ram, link]}
  guide: {type: translational, point: C, bodies: [ground, ram], axis: [1.0, 0.0]}

drivers:
  crank:
    type: rotational
    axle: O
    pin: A
    function: {type: linear, value: 0.0, rate: 114.59155902616465}   # 2 rad/s

end_effector: C

analysis:
  type: kinematic
  t_end: 3.141592653589793
  dt: 0.001

# Expectations, checked by `horseleg check` (and by `make test`), from the closed forms above:
# time ratio (pi + 2 asin(r / d)) / (pi - 2 asin(r / d)) = 2, stroke 2 L sin(asin(r / d)) = 0.5 m,
# the ram on its guide (a straight path), its path the stroke there and back (1.0 m a cycle); and
# the ram at crank angles 1, 2 and 4 rad (t = 0.5, 1 and 2 s, samples of the grid), from the lever
# angle psi = atan2(r sin(theta) + d, r cos(theta)), B = Q + 0.5 (cos psi, sin psi) and
# x_C = x_B + sqrt(0.3^2 - (0.27 - y_B)^2).
# Sampling (0.11 deg of crank per step) moves the ends of the stroke by under 2e-7 m, and the
# instants of the ends, refined, by a few microseconds: hence the tolerances.
expect:
  targets:
    - {name: time ratio 2, metric: time_ratio, value: 2.0, tolerance: 1.0e-5}
    - {name: stroke 0.5 m, metric: stroke, value: 0.5, tolerance: 1.0e-6}
    - {name: on its guide, metric: straightness, max: 1.0e-12}
    - {name: there and back, metric: path_length, value: 1.0, tolerance: 2.0e-6}
    - name: the ram at crank 1, 2 and 4 rad
      path:
        point: C
        samples:
          - [0.5, 0.3926509466300384, 0.27]
          - [1.0, 0.2281601603853646, 0.27]
          - [2.0, 0.0660560260779772, 0.27]
      tolerance: 1.0e-9
