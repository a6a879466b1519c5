# yaml-language-server: $schema=../horseleg.schema.json
#
# A crank-rocker four-bar: ground O-Q 0.40 m, crank O-A 0.10, coupler A-B 0.35, rocker Q-B 0.30.
# Grashof: s + l = 0.10 + 0.40 < p + q = 0.35 + 0.30, shortest bar is the crank -> crank-rocker.
# Open branch: B above the ground line. Three moving bodies, four pins: 3 * 3 - 2 * 4 = 1.
# Mass model: uniform slender bars of 1 kg/m.
schema_version: 1
name: fourbar_crank_rocker
units: {length: m, angle: deg, mass: kg}

points:
  O: [0.0, 0.0]
  Q: [0.40, 0.0]
  A: [0.10, 0.0]                    # crank pin on +x of O at t = 0
  B: [0.30417, 0.28428]             # open branch, B above the ground line

ground: [O, Q]

bodies:
  crank:   {type: bar, points: [O, A], length: 0.10, density: 1.0}
  coupler: {type: bar, points: [A, B], length: 0.35, density: 1.0}
  rocker:  {type: bar, points: [Q, B], length: 0.30, density: 1.0}

joints:
  O: {type: revolute, bodies: [ground, crank]}
  A: {type: revolute, bodies: [crank, coupler]}
  B: {type: revolute, bodies: [coupler, rocker]}
  Q: {type: revolute, bodies: [ground, rocker]}

drivers:
  crank:
    type: rotational
    axle: O
    pin: A
    function: {type: linear, value: 0.0, rate: 114.59155902616465}   # 2 rad/s

end_effector: B

loops:
  fourbar:
    joints: [O, A, B, Q]
    input: [O, A]     # crank angle from +x (the ground line O->Q)
    output: [Q, B]    # rocker angle from +x

analysis:
  type: kinematic
  t_end: 3.141592653589793
  dt: 0.001
