# yaml-language-server: $schema=../horseleg.schema.json
#
# The Peaucellier-Lipkin inversor: an exact straight line from pins and bars alone. Two long arms
# O-A and O-B (L = 0.30 m) from the fixed pivot O hold a rhombus C-A-P-B of side s = 0.12 m, so
# |OC| |OP| = L^2 - s^2 whatever the pose: P is the inverse of C in the circle of radius
# sqrt(L^2 - s^2) about O. A crank M-C of a = 0.10 m about M = (a, 0) keeps C on a circle through O,
# and the inverse of such a circle is a straight line: P runs on x = (L^2 - s^2) / (2 a) = 0.378 m,
# at y = 0.378 tan(theta / 2) when the crank is at theta.
# The crank cannot turn fully (C would reach O), so it rocks: theta = 40 deg sin(2 t), one swing
# every pi s, P up and down the line, 2 * 0.378 tan(20 deg) = 0.2751615 m.
# Seven moving bodies; pins O (3 bodies), M, C (3), A (3), B (3), P: 2 + 1 + 2 + 2 + 2 + 1 = 10
# pairwise pins: 3 * 7 - 2 * 10 = 1.
# P is no foot (no gait: block): it gets the path metrics of docs/metrics.md.
# Mass model: uniform slender bars of 1 kg/m.
schema_version: 1
name: peaucellier_lipkin
units: {length: m, angle: deg, mass: kg}

points:
  O: [0.0, 0.0]
  M: [0.10, 0.0]                # the crank's axle, a from O
  C: [0.20, 0.0]                # crank pin at theta = 0: |OC| = 2a
  A: [0.289, 0.0804922356]      # |OA| = L, |CA| = s
  B: [0.289, -0.0804922356]
  P: [0.378, 0.0]               # the rhombus' far corner, (L^2 - s^2) / |OC| from O

ground: [O, M]

bodies:
  crank: {type: bar, points: [M, C], length: 0.10, density: 1.0}
  arm_a: {type: bar, points: [O, A], length: 0.30, density: 1.0}
  arm_b: {type: bar, points: [O, B], length: 0.30, density: 1.0}
  ca:    {type: bar, points: [C, A], length: 0.12, density: 1.0}
  cb:    {type: bar, points: [C, B], length: 0.12, density: 1.0}
  ap:    {type: bar, points: [A, P], length: 0.12, density: 1.0}
  bp:    {type: bar, points: [B, P], length: 0.12, density: 1.0}

joints:
  O: {type: revolute, bodies: [ground, arm_a, arm_b]}
  M: {type: revolute, bodies: [ground, crank]}
  C: {type: revolute, bodies: [crank, ca, cb]}
  A: {type: revolute, bodies: [arm_a, ca, ap]}
  B: {type: revolute, bodies: [arm_b, cb, bp]}
  P: {type: revolute, bodies: [ap, bp]}

drivers:
  crank:
    type: rotational
    axle: M
    pin: C
    function: {type: harmonic, amplitude: 40.0, omega: 2.0}   # deg, rad/s: one swing every pi s

end_effector: P

analysis:
  type: kinematic
  t_end: 3.141592653589793
  dt: 0.001

# Expectations, checked by `horseleg check` (and by `make test`), from the closed form above: P on
# the line x = 0.378 (straight to round-off), its stroke 2 * 0.378 tan(20 deg) = 0.2751615 m (the
# crank's extremes, 40 deg at t = pi/4 and 3 pi/4, fall between samples, under 1e-7 m off the ends),
# there and back a cycle (0.5503230 m), in equal
# times (a sinusoid swings symmetrically), and at y = 0.378 tan(theta / 2) on the way: at t = 0.5 and
# 2.5 s, samples of the time grid, so nothing is interpolated and the solver's round-off is all the
# tolerance allows.
expect:
  targets:
    - {name: an exact straight line, metric: straightness, max: 1.0e-12}
    - {name: stroke 0.756 tan(20 deg), metric: stroke, value: 0.2751615, tolerance: 1.0e-6}
    - {name: there and back, metric: path_length, value: 0.5503230, tolerance: 2.0e-6}
    - {name: equal swings, metric: time_ratio, value: 1.0, tolerance: 1.0e-6}
    - name: P on x = 0.378 at crank 40 deg sin(2 t)
      path:
        point: P
        samples:
          - [0.0, 0.378, 0.0]
          - [0.5, 0.378, 0.11433674558778759]
          - [2.5, 0.378, -0.1314743964866049]
      tolerance: 1.0e-9
