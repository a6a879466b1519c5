# yaml-language-server: $schema=../horseleg.schema.json
#
# Joe Klann's walking linkage, from the worked example of US patent 6,260,862.
# The patent's numbers are read as centimetres.
#
#   Ground: crank axle (17.607, 11.807), first rocker axle (17.818, 16.076) and second rocker
#   axle (12.101, 10.186). Five moving bodies:
#     crank    crank_axle - crank_pin                 2.976
#     coupler  ternary link crank_pin, elbow, knee    5.506 / 6.236 / 11.679
#     rocker2  rocker2_axle - elbow                   3.390
#     rocker1  rocker1_axle - hip                     7.391
#     leg      ternary link hip, knee, foot           10.137 / 13.442 / 22.188
#   Seven pins (crank_axle, crank_pin, elbow, rocker2_axle, rocker1_axle, hip, knee), one degree
#   of freedom:  3 * 5 - 2 * 7 = 1, taken by the crank driver.
#   crank, coupler (crank_pin-elbow) and rocker2 close a crank-rocker four-bar on the ground
#   line crank_axle-rocker2_axle (5.740): s + l = 2.976 + 5.740 < p + q = 5.506 + 3.390.
#
# Reference pose: the patent's drawing, with the crank at 180 deg (crank pin at crank_axle - 2.976 x).
# The crank driver starts at 0 deg at t = 0, so the solver first carries the assembly from 180 deg
# back to 0 deg in steps of at most 5 deg, keeping the patent's branch:
#   elbow above the line crank_pin-rocker2_axle, knee above the line crank_pin-elbow (outboard,
#   towards -x), hip above the line knee-rocker1_axle, foot below the line hip-knee.
#
# The link lengths are given exactly, so the coordinates only pick the branch. The patent's
# coordinates (rounded to 0.001) match them only to about 0.002 (distances measured from the
# coordinates, minus the listed length):
#   rocker2_axle-elbow  3.38884  (-0.00116)     crank_pin-knee  11.67869  (-0.00031)
#   elbow-knee          6.23630  (+0.00030)     knee-hip        10.13663  (-0.00037)
#   rocker1_axle-hip    7.39162  (+0.00062)     knee-foot       13.44353  (+0.00153)
#   hip-foot           22.18721  (-0.00079)
#   (crank 2.976 and crank_pin-elbow 5.506 agree to the last digit.)
# So the assembled reference pose (crank at 180 deg) differs from the drawing: elbow by 0.0024 cm,
# knee 0.0012, hip 0.0012, and the foot, at the end of the long leg, by 0.0072 (-0.0070, +0.0020).
#
# Mass model (shared by all shipped linkages): every bar is a uniform slender rod of 1 kg/m
# (I = m L^2 / 12 about its centre); a triangle is the rigid union of its three bars.
# In this file's units that is 1 kg/m = 0.01 kg/cm.
schema_version: 1
name: klann
description: Klann linkage, US patent 6,260,862 example read in cm, the patent's branch
units: {length: cm, angle: deg, mass: kg}

points:
  crank_axle:   [17.607, 11.807]
  rocker1_axle: [17.818, 16.076]   # first rocker axle (upper)
  rocker2_axle: [12.101, 10.186]   # second rocker axle (lower)
  crank_pin:    [14.631, 11.807]   # crank at 180 deg in the reference pose
  elbow:        [9.125, 11.807]    # coupler-rocker2 pin
  knee:         [3.024, 13.099]    # coupler-leg pin
  hip:          [11.119, 19.200]   # rocker1-leg pin
  foot:         [0.0, 0.0]

ground: [crank_axle, rocker1_axle, rocker2_axle]

bodies:
  crank:   {type: bar, points: [crank_axle, crank_pin], length: 2.976, density: 0.01}
  # sides crank_pin-elbow, elbow-knee, knee-crank_pin
  coupler: {type: triangle, points: [crank_pin, elbow, knee], lengths: [5.506, 6.236, 11.679], density: 0.01}
  rocker2: {type: bar, points: [rocker2_axle, elbow], length: 3.390, density: 0.01}
  rocker1: {type: bar, points: [rocker1_axle, hip], length: 7.391, density: 0.01}
  # sides hip-knee, knee-foot, foot-hip
  leg:     {type: triangle, points: [hip, knee, foot], lengths: [10.137, 13.442, 22.188], density: 0.01}

joints:
  crank_axle:   {type: revolute, bodies: [ground, crank]}
  crank_pin:    {type: revolute, bodies: [crank, coupler]}
  elbow:        {type: revolute, bodies: [coupler, rocker2]}
  rocker2_axle: {type: revolute, bodies: [ground, rocker2]}
  rocker1_axle: {type: revolute, bodies: [ground, rocker1]}
  hip:          {type: revolute, bodies: [rocker1, leg]}
  knee:         {type: revolute, bodies: [coupler, leg]}

drivers:
  crank:
    type: rotational
    axle: crank_axle
    pin: crank_pin
    function: {type: linear, value: 0.0, rate: 114.59155902616465}   # 2 rad/s in deg/s, 0 deg at t = 0

end_effector: foot
reference_point: crank_axle
gait: {}  # the end effector is a foot: gait metrics too, under the default rule (2 % of the step height)

loops:
  drive:   # the crank-rocker four-bar that drives the coupler
    joints: [crank_axle, crank_pin, elbow, rocker2_axle]
    input: [crank_axle, crank_pin]     # crank angle from +x
    output: [rocker2_axle, elbow]      # rocker2 angle from +x

analysis:
  type: kinematic
  t_end: 3.141592653589793   # one crank period at 2 rad/s
  dt: 0.001

# Expectations, checked by `horseleg check` (and by `make test`):
# - The patent's reference pose, at crank angle 180 deg (t = pi/2 s at 2 rad/s): elbow (9.125, 11.807),
#   knee (3.024, 13.099), hip (11.119, 19.200), foot (0, 0). The patent's coordinates and lengths
#   agree only to about 0.002 (see the top of this file), and the error grows along the leg, so each
#   point must be within 0.01 cm of the drawing: a wrong branch or length misses by centimetres.
# - The drive four-bar crank_axle-crank_pin-elbow-rocker2_axle (ground g = 5.73966 from the fixed
#   points, crank 2.976, coupler 5.506, rocker 3.390) is a crank-rocker: s + l = 8.716 < p + q =
#   8.896, so the crank turns fully ([0, 360]). The rocker's extremes are the toggles, crank and
#   coupler in line, |crank_axle-elbow| = 5.506 +- 2.976. The angle at rocker2_axle between the
#   ground line (16.4048 deg from +x) and the rocker has cos = (g^2 + 3.390^2 - |crank_axle-elbow|^2)
#   / (2 g 3.390), so the rocker angle [rocker2_axle, elbow] spans 16.4048 + 12.2080 = 28.6127 to
#   16.4048 + 134.9824 = 151.3872 deg. The crank-180 pose is the extended toggle.
expect:
  targets:
    - {name: drive crank turns fully, loop: drive, angle: input, range: [0, 360], tolerance: 0.001}
    - {name: drive rocker range (toggles), loop: drive, angle: output, range: [28.61275, 151.38720], tolerance: 0.001}
    - {name: 'patent pose: elbow', path: {point: elbow, samples: [[1.5707963267948966, 9.125, 11.807]]}, tolerance: 0.01}
    - {name: 'patent pose: knee', path: {point: knee, samples: [[1.5707963267948966, 3.024, 13.099]]}, tolerance: 0.01}
    - {name: 'patent pose: hip', path: {point: hip, samples: [[1.5707963267948966, 11.119, 19.200]]}, tolerance: 0.01}
    - {name: 'patent pose: foot', path: {point: foot, samples: [[1.5707963267948966, 0.0, 0.0]]}, tolerance: 0.01}
