# What mechanisms/horse_leg.yaml is fitted to: the paper's Table 2, duty factors and depths, and its
# qualitative findings, with the free link lengths and L3 levels of the reconstruction. Reproduce it:
#
#   .venv/bin/horseleg fit mechanisms/horse_leg.yaml --targets mechanisms/targets/horse_leg.targets.yaml \
#       -o X.yaml
#   .venv/bin/horseleg check mechanisms/horse_leg.yaml --targets mechanisms/targets/horse_leg.targets.yaml
#
# X.yaml comes back as the shipped file: its numbers are this fit's fixed point (a refit takes about
# 9 s; how the fit was started, and what it changed, is in docs/horse_leg_model.md, section 4).
# `check` fails (exit 9) on purpose: the depths, the duty factors and three of the findings (the
# acceleration peak and the torque signs) are missed, by the amounts docs/horse_leg_model.md gives.
#
# Priorities, as weights of the squared residuals (a residual is 1 at the tolerance):
#   1. Table 2: every range end within 5 deg, weight 4 (a row at its tolerance costs 4);
#   2. the qualitative findings at L3 = avg, weight 1 each (one-sided: a finding that holds by its
#      `scale` costs nothing);
#   3. the depths below O2 (10 %) and the duty factors (0.03), weight 1 each.
# Hard constraints: the leg assembles and turns fully at min, avg and max, and stays off toggles.
schema_version: 1
run: {dt: 0.01, t_end: 3.2}  # one crank period (pi s) and a little: 320 samples a run, 0.6 deg of crank a step

parameters:  # --set paths of horse_leg.yaml, in metres
  # the 3-bar O1-A-B-O2 and the upper triangle B-C-O2: they alone set beta1 and beta3 (stage `upper`)
  bodies.crank.length: [0.018, 0.032]
  bodies.coupler.length: [0.13, 0.20]
  drivers.L3.levels.min: [0.07, 0.12]
  drivers.L3.levels.max: [0.14, 0.19]
  bodies.rocker.length: [0.05, 0.20]
  bodies.hip_link.length: [0.05, 0.22]
  # the rest of the leg (stage `lower`). avg lies between 15 % and 85 % of the way from min to max:
  # with min and max fixed by stage `upper`, these are those bounds in metres.
  drivers.L3.levels.avg: [0.1057036, 0.1549156]
  bodies.link_AD.length: [0.03, 0.35]
  bodies.link_DC.length: [0.03, 0.35]
  bodies.tibia.lengths.0: [0.12516, 0.36]  # O2-F, at least 1.05 x the rocker O2-C: the long side (2Plsls)
  bodies.link_DF.length: [0.03, 0.45]
  bodies.tibia.lengths.1: [0.05, 0.40]  # F-I
  bodies.tibia.lengths.2: [0.01, 0.40]  # I-O2
  bodies.cannon.length: [0.02, 0.21]  # F-J, at most ~0.9 x F-I: I-F is the long side (2Plsls)
  bodies.cord_CJ.length: [0.03, 0.60]
  bodies.hoof.lengths.1: [0.02, 0.45]  # H-G
  bodies.hoof.lengths.2: [0.02, 0.45]  # G-J
  # both parallelograms stay exact: the opposite sides are tied
  bodies.cord_FE.length: {same_as: bodies.rocker.length}
  bodies.cord_EC.length: {same_as: bodies.tibia.lengths.0}
  bodies.hoof.lengths.0: {same_as: bodies.tibia.lengths.1}
  bodies.cord_HI.length: {same_as: bodies.cannon.length}

constraints:
  drivers: {L3: [min, avg, max]}
  conditioning: 1.0e-4  # the shipped leg's smallest is ~7e-4, its median ~1.3e-3 (a toggle is 0)

# No compass search (compass_steps: 0): with it these targets go on from the shipped design to cost
# 248.4 in 20 batches and 235.6 in 400 (15 min), by flattening the duty factors' and depths' rise
# with L3 in exchange for the stance torque; the shipped design keeps the paper's L3 effect on the
# duty factor (docs/horse_leg_model.md, section 4).
search: {method: local, polish_iterations: 40, compass_steps: 0}

stages:
  - name: upper  # least squares on the 3-bar and the upper triangle against the rows they fix
    parameters: [bodies.crank.length, bodies.coupler.length, drivers.L3.levels.min, drivers.L3.levels.max,
                 bodies.rocker.length, bodies.hip_link.length]
    targets: [three_bar.beta@min, three_bar.beta@max, five_bar.beta@min, five_bar.beta@max]
  - name: lower  # the 5R loop, the tibia drive, the lower leg, the hoof and the avg level against everything
    parameters: [drivers.L3.levels.avg, bodies.link_AD.length, bodies.link_DC.length, bodies.tibia.lengths.0,
                 bodies.link_DF.length, bodies.tibia.lengths.1, bodies.tibia.lengths.2, bodies.cannon.length,
                 bodies.cord_CJ.length, bodies.hoof.lengths.1, bodies.hoof.lengths.2]

targets:
  # Table 2 (degrees; alpha = the loop's input angle, beta = its output, as horse_leg.yaml declares them)
  - {name: three_bar.alpha@min, loop: three_bar, angle: input, drivers: {L3: min}, range: [0, 360], tolerance: 5, weight: 4}
  - {name: three_bar.alpha@max, loop: three_bar, angle: input, drivers: {L3: max}, range: [0, 360], tolerance: 5, weight: 4}
  - {name: three_bar.beta@min, loop: three_bar, angle: output, drivers: {L3: min}, range: [94, 124], tolerance: 5, weight: 4}
  - {name: three_bar.beta@max, loop: three_bar, angle: output, drivers: {L3: max}, range: [96, 114], tolerance: 5, weight: 4}
  - {name: parallelogram_1.alpha@min, loop: parallelogram_1, angle: input, drivers: {L3: min}, range: [51.6, 141], tolerance: 5, weight: 4}
  - {name: parallelogram_1.alpha@max, loop: parallelogram_1, angle: input, drivers: {L3: max}, range: [35.9, 86.7], tolerance: 5, weight: 4}
  - {name: parallelogram_1.beta@min, loop: parallelogram_1, angle: output, drivers: {L3: min}, range: [50.8, 139], tolerance: 5, weight: 4}
  - {name: parallelogram_1.beta@max, loop: parallelogram_1, angle: output, drivers: {L3: max}, range: [35.0, 86.0], tolerance: 5, weight: 4}
  - {name: five_bar.alpha@min, loop: five_bar, angle: input, drivers: {L3: min}, range: [0, 360], tolerance: 5, weight: 4}
  - {name: five_bar.alpha@max, loop: five_bar, angle: input, drivers: {L3: max}, range: [0, 360], tolerance: 5, weight: 4}
  - {name: five_bar.beta@min, loop: five_bar, angle: output, drivers: {L3: min}, range: [29.5, 60.3], tolerance: 5, weight: 4}
  - {name: five_bar.beta@max, loop: five_bar, angle: output, drivers: {L3: max}, range: [51.5, 69.9], tolerance: 5, weight: 4}
  - {name: parallelogram_2.alpha@min, loop: parallelogram_2, angle: input, drivers: {L3: min}, range: [51.1, 145], tolerance: 5, weight: 4}
  - {name: parallelogram_2.alpha@max, loop: parallelogram_2, angle: input, drivers: {L3: max}, range: [34.5, 87.6], tolerance: 5, weight: 4}
  - {name: parallelogram_2.beta@min, loop: parallelogram_2, angle: output, drivers: {L3: min}, range: [49.7, 140], tolerance: 5, weight: 4}
  - {name: parallelogram_2.beta@max, loop: parallelogram_2, angle: output, drivers: {L3: max}, range: [33.1, 85.7], tolerance: 5, weight: 4}
  - {name: foot.alpha@min, loop: foot, angle: input, drivers: {L3: min}, range: [107.4, 169.7], tolerance: 5, weight: 4}
  - {name: foot.beta@min, loop: foot, angle: output, drivers: {L3: min}, range: [7.0, 69.33], tolerance: 5, weight: 4}
  # the qualitative findings at L3 = avg (definitions: docs/targets.md); T = pi s
  - {name: speed rise@avg, metric: speed_rise_before_touchdown, drivers: {L3: avg}, min: 0, scale: 0.05}
  - {name: speed drop@avg, metric: speed_drop_after_touchdown, drivers: {L3: avg}, min: 0, scale: 0.05}
  - {name: accel peak@avg, metric: t_accel_max_rel_touchdown, drivers: {L3: avg}, min: -0.785398, max: 0, scale: 0.05}  # in the last T/4 before touchdown
  - {name: torque swing@avg, metric: drivers.crank.effort_mean_swing, drivers: {L3: avg}, min: 0, scale: 0.02}
  - {name: torque stance@avg, metric: drivers.crank.effort_mean_stance, drivers: {L3: avg}, max: 0, scale: 0.02}
  # depth of the toe path below O2 and duty factor (the file's stance rule: 2 % of the step height)
  - {name: depth@min, metric: depth_below_pivot, drivers: {L3: min}, value: 0.073, tolerance: "10%"}
  - {name: depth@avg, metric: depth_below_pivot, drivers: {L3: avg}, value: 0.1924, tolerance: "10%"}
  - {name: depth@max, metric: depth_below_pivot, drivers: {L3: max}, value: 0.281, tolerance: "10%"}
  - {name: duty@min, metric: duty_factor, drivers: {L3: min}, value: 0.1782, tolerance: 0.03}
  - {name: duty@avg, metric: duty_factor, drivers: {L3: avg}, value: 0.227, tolerance: 0.03}
  - {name: duty@max, metric: duty_factor, drivers: {L3: max}, value: 0.3267, tolerance: 0.03}
