# yaml-language-server: $schema=../horseleg.schema.json
#
# Theo Jansen's Strandbeest leg with his "holy numbers" (his published link lengths), in millimetres.
#
#   crank axle O at the origin, fixed pivot P at (-a, -l) = (-38, -7.8); crank O-C of length m.
#   Seven moving bodies, ten pairwise pins, one degree of freedom:
#     3 * 7 - 2 * 10 = 1, taken by the crank driver.
#   Walking branch: U above the line P-C, L below it, T and K outboard (towards -x), foot below.
#   The coordinates below are that branch at crank angle 0; the link lengths are given exactly,
#   so the coordinates only pick the branch (and `--set bodies.bar_j.length=...` changes a bar).
#
# Mass model (shared by all shipped linkages): every bar is a uniform slender rod of 1 kg/m
# (I = m L^2 / 12 about its centre); a triangle is the rigid union of its three bars.
# In this file's units that is 1 kg/m = 0.001 kg/mm.
schema_version: 1
name: theo_jansen
description: Theo Jansen's linkage, holy numbers, walking branch
units: {length: mm, angle: deg, mass: kg}

points:
  O: [0.0, 0.0]            # crank axle
  P: [-38.0, -7.8]         # fixed pivot (-a, -l)
  C: [15.0, 0.0]           # crank pin, on +x of O at t = 0
  U: [-24.0135, 31.2721]   # upper joint
  L: [-26.9521, -45.5152]  # lower joint
  T: [-74.7944, 8.1432]    # top apex of the upper triangle
  K: [-59.2315, -28.0529]  # knee
  foot: [-43.1601, -91.7569]

ground: [O, P]

bodies:
  crank:     {type: bar, points: [O, C], length: 15.0, density: 0.001}        # m
  bar_j:     {type: bar, points: [C, U], length: 50.0, density: 0.001}        # j
  bar_k:     {type: bar, points: [C, L], length: 61.9, density: 0.001}        # k
  bar_c:     {type: bar, points: [P, L], length: 39.3, density: 0.001}        # c
  bar_f:     {type: bar, points: [T, K], length: 39.4, density: 0.001}        # f
  # {b, d, e}: sides P-U (b), U-T (e), T-P (d)
  upper:     {type: triangle, points: [P, U, T], lengths: [41.5, 55.8, 40.1], density: 0.001}
  # {g, h, i}: sides L-K (g), K-foot (h), foot-L (i)
  lower:     {type: triangle, points: [L, K, foot], lengths: [36.7, 65.7, 49.0], density: 0.001}

joints:
  O: {type: revolute, bodies: [ground, crank]}
  C: {type: revolute, bodies: [crank, bar_j, bar_k]}    # a pin joining three bodies
  P: {type: revolute, bodies: [ground, upper, bar_c]}
  U: {type: revolute, bodies: [bar_j, upper]}
  L: {type: revolute, bodies: [bar_c, bar_k, lower]}
  T: {type: revolute, bodies: [upper, bar_f]}
  K: {type: revolute, bodies: [bar_f, lower]}

drivers:
  crank:
    type: rotational
    axle: O
    pin: C
    function: {type: linear, value: 0.0, rate: 114.59155902616465}   # 2 rad/s in deg/s

end_effector: foot
reference_point: P
gait: {}  # the end effector is a foot: gait metrics too, under the default rule (2 % of the step height)

analysis:
  type: kinematic
  t_end: 3.141592653589793   # one crank period at 2 rad/s
  dt: 0.001

# Expectations, checked by `horseleg check mechanisms/theo_jansen.yaml` (and by `make test`).
# Jansen's published foot path on the walking branch: x from -71.52 to -3.61 mm, y from -91.83 to
# -69.38 mm. Each end is rounded to 0.01 mm, so the stride (67.91) and the lift (22.46) are known to
# +-0.01 mm; the depth below the fixed pivot P (y = -7.8) is -7.8 - (-91.83) = 84.03 mm, also
# +-0.01 mm. The time within 1 mm of the lowest point, 43 % of the cycle, and within 0.25 mm, 32 %,
# are given to 1 %: +-0.005. The sampled path (dt 1 ms, 0.11 deg of crank) adds well under 1e-3 mm.
# Metric values are in SI units, as `summary --json` prints them.
expect:
  targets:
    - {name: stride 67.91 mm, metric: stride_length, value: 0.06791, tolerance: 1.0e-5}
    - {name: lift 22.46 mm, metric: step_height, value: 0.02246, tolerance: 1.0e-5}
    - {name: depth below P 84.03 mm, metric: depth_below_pivot, value: 0.08403, tolerance: 1.0e-5}
    - name: 43 % of the cycle within 1 mm of the lowest point
      metric: duty_factor
      gait: {ground_tolerance: 1mm}
      value: 0.43
      tolerance: 0.005
    - name: 32 % of the cycle within 0.25 mm of the lowest point
      metric: duty_factor
      gait: {ground_tolerance: 0.25mm}
      value: 0.32
      tolerance: 0.005
