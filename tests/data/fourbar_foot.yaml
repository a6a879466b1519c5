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
gait: {}  # tests only: B read as a foot, so the gait metrics apply (its x extent is a stride of 0.175 m)

loops:
  fourbar:
    joints: [O, A, B, Q]
    input: [O, A]     # crank angle from +x (the ground line O->Q)
    output: [Q, B]    # rocker angle from +x

analysis:
  type: kinematic
  t_end: 3.141592653589793
  dt: 0.001

# Expectations, checked by `horseleg check` (and by `make test`), all from the closed form of this
# four-bar (ground g = OQ = 0.40, crank a = 0.10, coupler h = 0.35, rocker b = 0.30 m):
# - The rocker's extremes are the two toggles, crank and coupler in line, |OB| = h + a = 0.45 and
#   h - a = 0.25. The angle at Q then has cos = (g^2 + b^2 - |OB|^2) / (2 g b) = 0.197917 and
#   0.78125, so the rocker angle [Q, B] from +x is 180 - 78.5848 = 101.4152 deg and
#   180 - 38.6248 = 141.3752 deg.
# - B rides on the rocker, back and forth on its arc between the toggles, so its path is that arc
#   twice: 2 b (141.3752 - 101.4152) deg = 2 * 0.30 * 0.697422 = 0.418460 m.
# - The rocker dwells at a toggle when the crank and the coupler are in line. Their angle from +x is
#   that of O->B, with cos = (g^2 + |OB|^2 - b^2) / (2 g |OB|): 40.8044 deg stretched out (|OB| = 0.45)
#   and 180 + 48.5092 = 228.5092 deg folded (|OB| = 0.25), so the crank turns 187.7047 deg for one
#   stroke and 172.2953 deg for the other: a time ratio of 1.089437 (B's path is an arc of 40 deg,
#   so its extremes along any direction near its chord are these toggles).
# - The transmission angle at B, cos mu = (h^2 + b^2 - a^2 - g^2 + 2 a g cos(crank)) / (2 h b), runs
#   from 54.3147 deg (0.947970 rad, crank at 0) to 100.2866 deg (1.750331 rad, crank at 180 deg).
# - The crank turns fully (a crank-rocker): its angle [O, A] reads [0, 360].
# - B at crank angles 90, 180, 270 deg (t = pi/4, pi/2, 3 pi/4 s), from the circle intersection
#   |AB| = h, |QB| = b on the open branch (B left of A->Q).
# Sampling (0.11 deg of crank per step) moves an extreme by under 1e-6 deg and 2e-7 m (rad), the path
# length by 2e-8 m and the time ratio by 3e-7, and linear interpolation between samples moves B by
# under 2e-7 m: hence the tolerances. B is no foot (the file has no gait: block): it gets the path
# metrics, not the gait metrics.
expect:
  targets:
    - {name: rocker range (toggles), loop: fourbar, angle: output, range: [101.41516, 141.37517], tolerance: 0.001}
    - {name: crank turns fully, loop: fourbar, angle: input, range: [0, 360], tolerance: 0.001}
    - {name: B path 0.418460 m (the arc twice), metric: path_length, value: 0.4184602, tolerance: 1.0e-6}
    - {name: time ratio 1.089437 (toggles), metric: time_ratio, value: 1.0894365, tolerance: 1.0e-6}
    - {name: transmission angle min 54.31 deg, metric: loops.fourbar.transmission_angle_min, value: 0.9479697, tolerance: 1.0e-6}
    - {name: transmission angle max 100.29 deg, metric: loops.fourbar.transmission_angle_max, value: 1.7503307, tolerance: 1.0e-6}
    - name: B at crank 90, 180, 270 deg
      path:
        point: B
        samples:
          - [0.7853981633974483, 0.2987218950531729, 0.28238758021269184]
          - [1.5707963267948966, 0.18249999999999997, 0.20662465970933866]
          - [2.356194490192345, 0.1777486931821211, 0.20150522727151537]
      tolerance: 1.0e-6
