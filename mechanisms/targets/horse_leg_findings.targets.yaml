# What the paper finds that mechanisms/targets/horse_leg.targets.yaml does not hold: Table 2's loop
# classes, the trends over L3 and the readings of its speed (that file holds Table 2's angle ranges,
# the depths, the duty factors and the findings at L3 = avg, and is what horse_leg.yaml is fitted to;
# this one is never fitted). A check-only file: no parameters, and no run block, so the
# runs are the mechanism file's own (the paper's Table 1: dt 1 ms, 4 s). It applies to any mechanism
# with a distance driver L3 that declares the levels min and max, both horse models alike:
#
#   horseleg check mechanisms/horse_leg.yaml mechanisms/horse_leg_gait.yaml \
#       --targets mechanisms/targets/horse_leg_findings.targets.yaml
#
# docs/reproduction.md checks it beside horse_leg.targets.yaml.
schema_version: 1
targets:
  # Table 2's last rows: each loop's type, label and transmission as `horseleg classify` reports
  # them (over every declared L3 level; the type at the reference level, avg)
  - {name: three_bar class, classify: three_bar, type: crank-rocker, label: engineering, transmission: non-linear}
  - {name: parallelogram_1 class, classify: parallelogram_1, type: 2Plsls, label: biological, transmission: linear}
  - {name: five_bar class, classify: five_bar, type: 5R, label: engineering, transmission: non-linear}
  - {name: parallelogram_2 class, classify: parallelogram_2, type: 2Plsls, label: biological, transmission: linear}
  - {name: foot class, classify: foot, type: foot, label: biological, transmission: linear}
  # The duty factors (0.1782, 0.227, 0.3267) and the depths below O2 (0.073, 0.1924, 0.281 m) grow
  # with the length of the distance driver ("linearly dependent to the length"). The paper's own
  # steps are uneven (depth +0.119 then +0.089 m, duty factor +0.049 then +0.100), so only the
  # direction is a target: rising at every step over seven lengths from the min level to the max
  # level, so that a trend turning between the levels shows. The step height is our reading of the
  # "height of step" a walker should be able to change (the paper gives no number for it).
  - {name: depth grows with L3, trend: depth_below_pivot, over: {L3: "min:max:7"}, scale: 0.01}
  - {name: duty factor grows with L3, trend: duty_factor, over: {L3: "min:max:7"}, scale: 0.01}
  - {name: step height grows with L3, trend: step_height, over: {L3: "min:max:7"}, scale: 0.005}
  # "Minimum velocity estimated 1.08 m/s regards to the maximum length": the paper does not say which
  # velocity, so each reading is a target of its own, with the depths' 10 %. As the toe's minimum
  # speed it cannot hold for a leg of this size at 2 rad/s (a path of 3.4 m per crank turn at the
  # least); the walking speed (stride / (duty factor x T)) depends on the stance rule.
  - {name: 1.08 m/s as the toe's minimum speed, metric: foot_speed_min, drivers: {L3: max}, value: 1.08, tolerance: "10%"}
  - {name: 1.08 m/s as the toe's maximum speed, metric: foot_speed_max, drivers: {L3: max}, value: 1.08, tolerance: "10%"}
  - {name: 1.08 m/s as the walking speed, metric: walking_speed, drivers: {L3: max}, value: 1.08, tolerance: "10%"}
