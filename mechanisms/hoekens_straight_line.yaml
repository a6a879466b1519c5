# yaml-language-server: $schema=../horseleg.schema.json
#
# Hoekens' straight-line linkage: a crank-rocker four-bar whose coupler point P, on the extension of
# the coupler A-B at twice its length (AP = 2 |AB|), runs along a nearly straight line for half of
# every crank turn. The classic proportions, crank : ground : coupler : rocker : AP = 1 : 2 : 2.5 :
# 2.5 : 5, with a crank of 0.1 m:
#   crank O-A 0.10 about O (0, 0), rocker Q-B 0.25 about Q (0.20, 0), coupler A-B 0.25, P beyond B.
# P is declared by its place on the coupler, {line: [A, B], ratio: 2}, not by rounded coordinates:
# horseleg computes it from A and B exactly, on the coupler as its lengths place it, so it stays
# A + 2 (B - A) at every sample (to round-off). Three moving bodies, four pins: 3 * 3 - 2 * 4 = 1.
# P is no foot (no gait: block): it gets the path metrics of docs/metrics.md, its straightness over
# the straightest half of the cycle (path_metrics: straight_fraction 0.5).
# Mass model: uniform slender bars of 1 kg/m.
schema_version: 1
name: hoekens_straight_line
units: {length: m, angle: deg, mass: kg}

points:
  O: [0.0, 0.0]
  Q: [0.20, 0.0]
  A: [0.10, 0.0]                       # crank pin on +x of O at t = 0
  B: [0.15, 0.2449489742783178]        # |AB| = |QB| = 0.25: (0.15, sqrt(0.06)), B above the ground line
  P: {line: [A, B], ratio: 2.0}        # the coupler point, 2 |AB| from A along A->B

ground: [O, Q]

bodies:
  crank:   {type: bar, points: [O, A], length: 0.10, density: 1.0}
  coupler: {type: bar, points: [A, B, P], length: 0.25, density: 1.0}   # P rides on the coupler's line
  rocker:  {type: bar, points: [Q, B], length: 0.25, density: 1.0}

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

end_effector: P
path_metrics: {straight_fraction: 0.5}   # the straight stretch of Hoekens' path is half the cycle

loops:
  fourbar: {joints: [O, A, B, Q], input: [O, A], output: [Q, B]}

analysis:
  type: kinematic
  t_end: 3.141592653589793
  dt: 0.001

# Expectations, checked by `horseleg check` (and by `make test`):
# - P at crank 0, 90, 180 and 270 deg (t = 0, pi/4, pi/2, 3 pi/4 s) from the closed form: B is the
#   intersection |AB| = 0.25, |QB| = 0.25 on the left of A->Q, and P = A + 2 (B - A): (0.2, 2 sqrt(0.06)),
#   then (0.4, 0.4), (0.2, 0.4) and (0, 0.4), the last three on the straight stretch y = 0.4.
# - That stretch, as a design requirement: straight to 0.5 mm over at least 0.39 m of the straightest
#   half of the cycle (the tests take the minimum zone of every half-cycle segment by an independent,
#   exhaustive method: 0.4877 mm over 0.400 m).
# - The transmission angle at B, cos mu = (h^2 + b^2 - a^2 - g^2 + 2 a g cos(crank)) / (2 h b) with
#   g = 0.2, a = 0.1, h = b = 0.25: from 0.402716 rad (23.07 deg, crank at 0) to 1.287002 rad
#   (73.74 deg, crank at 180 deg): well under the usual 40 deg floor, the price of the straight line.
# Sampling (0.11 deg of crank per step) moves an extreme by under 1e-6 rad, and P by under 1e-6 m
# between the samples the path targets interpolate: hence the tolerances.
expect:
  targets:
    - {name: straight to 0.5 mm, metric: straightness, max: 5.0e-4}
    - {name: over 0.39 m or more, metric: straight_length, min: 0.39}
    - {name: transmission angle min 23.07 deg, metric: loops.fourbar.transmission_angle_min, value: 0.4027158, tolerance: 1.0e-6}
    - {name: transmission angle max 73.74 deg, metric: loops.fourbar.transmission_angle_max, value: 1.2870022, tolerance: 1.0e-6}
    - name: P at crank 0, 90, 180, 270 deg
      path:
        point: P
        samples:
          - [0.0, 0.2, 0.4898979485566356]
          - [0.7853981633974483, 0.4, 0.4]
          - [1.5707963267948966, 0.2, 0.4]
          - [2.356194490192345, 0.0, 0.4]
      tolerance: 1.0e-6
