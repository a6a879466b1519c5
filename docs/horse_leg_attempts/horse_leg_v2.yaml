# yaml-language-server: $schema=../horseleg.schema.json
#
# The horse hind-limb linkage of the paper "A Proposal of the Kinematic Model of the Horse Leg
# Musculoskeletal System by Using Closed Linkages" (Figs. 1-2c, Tables 1-2), RECONSTRUCTED (v2).
# The paper publishes no link lengths: every number below was fitted by
#   .venv/bin/python tools/reconstruct_horse_leg.py      (writes this file; --check re-scores it)
# to the paper's Table 2 angle ranges, qualitative findings, duty factors and depths.
# docs/horse_leg_model.md gives the topology, the assumptions and every target beside what this
# geometry achieves (misses included). Do not hand-edit the numbers: rerun the script.
#
# Units: metres, degrees, kilograms.
# Topology: 14 moving bodies + ground, 20 pairwise pins (a pin joining k bodies counts k - 1):
#   mobility 3*14 - 2*20 = 2, taken by the two drivers (crank at O1, distance driver L3 = |B - O2|).
#   crank O1-A; 3-bar coupler A-B; upper triangle B-C-O2 (hip_link B-C, rocker O2-C; L3 is its
#   third side, so at a fixed L3 it is rigid: beta_3 = beta_1 - const(L3), as in Table 2);
#   5R loop O1-A-D-C-O2 (link_AD, link_DC); parallelogram 1 O2-F-E-C (tibia O2-F, cord_FE,
#   cord_EC, rocker C-O2), F placed by the tibia and link_DF; parallelogram 2 I-F-J-H (I-F on
#   the tibia; cannon F-J, hoof side J-H, cord_HI), J placed by the cannon and the cannon
#   drive cord K-J from the point K on the link_DC (v2: in v1 the cord ran from the pin C);
#   hoof triangle J-H-G with the toe G.
# Reference pose (the coordinates below): crank angle 0 (A on +x of O1), L3 at its avg level.
# Every body gives its length(s), so the coordinates only pick the assembly branch.
# Both parallelograms are exact: cord_FE = rocker, cord_EC = tibia O2-F, hoof J-H = F-I, cord_HI = cannon.
#
# Mass model (an assumption, used only for torques): uniform slender bars with a linear density
# per anatomical segment, kg/m; a triangle is the rigid union of its three bars:
#   drive    0.50 kg/m
#   thigh    1.50 kg/m
#   shank    0.45 kg/m
#   tendon   0.05 kg/m
#   cannon   0.20 kg/m
#   hoof     0.30 kg/m
# (proximal limb heavy, distal limb light, tendons ~1/10 of bone, as in the horse hind limb,
#  scaled to this ~0.3 m model; fixed before the fit, not tuned; see docs/horse_leg_model.md).
schema_version: 1
name: horse_leg
description: Horse hind-limb closed linkage with the L3 relative distance driver (reconstructed, v2)
units: {length: m, angle: deg, mass: kg}

points:  # reference pose: crank angle 0, L3 = avg
  O1: [0, 0]  # crank axle (ground)
  O2: [-0.12, -0.15]  # second ground pivot (paper: (-0.12, -0.15) m)
  A: [0.0248917865769, 0]  # crank pin
  B: [-0.132058709332, -0.042771147267]  # coupler end; L3 = |B - O2|
  C: [-0.0229349985872, -0.0808086786588]  # apex of the upper triangle B-C-O2; parallelogram-1 vertex
  D: [0.135327396977, -0.160279889574]  # 5R-loop pin (link_AD, link_DC, link_DF)
  E: [0.125395658499, -0.171805004189]  # parallelogram-1 vertex opposite O2
  F: [0.0283306570866, -0.24099632553]  # hock: tibia end, shared vertex of both parallelograms
  I: [-0.205111447835, -0.151999224263]  # parallelogram-2 vertex, carried by tibia
  J: [0.10618423768, -0.170869084147]  # fetlock: cannon end, hoof vertex
  H: [-0.127257867242, -0.0818719828806]  # hoof vertex (parallelogram 2)
  G: [0.0321554528835, -0.337096506558]  # toe (end effector)
  K: [-0.234757150362, -0.228756887223]  # anchor of the cannon drive cord K-J, on link_DC

ground: [O1, O2]

bodies:
  crank: {type: bar, points: [O1, A], length: 0.0248917865769, density: 0.5}  # drive
  coupler: {type: bar, points: [A, B], length: 0.162673996707, density: 0.5}  # drive
  hip_link: {type: bar, points: [B, C], length: 0.115563134438, density: 1.5}  # thigh
  rocker: {type: bar, points: [O2, C], length: 0.11920173425, density: 1.5}  # thigh
  link_AD: {type: bar, points: [A, D], length: 0.194642408139, density: 1.5}  # thigh
  link_DC: {type: triangle, points: [D, C, K], lengths: [0.177095057001, 0.258374333865, 0.376366405762], density: 1.5}  # thigh; sides DC, CK, KD
  tibia: {type: triangle, points: [O2, F, I], lengths: [0.174018145869, 0.249831343879, 0.0851349249737], density: 0.45}  # shank; sides O2F, FI, IO2
  link_DF: {type: bar, points: [D, F], length: 0.134027778392, density: 0.45}  # shank
  cord_FE: {type: bar, points: [F, E], length: 0.11920173425, density: 0.05}  # tendon
  cord_EC: {type: bar, points: [E, C], length: 0.174018145869, density: 0.05}  # tendon
  cannon: {type: bar, points: [F, J], length: 0.104780771113, density: 0.2}  # cannon
  cord_KJ: {type: bar, points: [K, J], length: 0.345820803054, density: 0.05}  # tendon
  hoof: {type: triangle, points: [J, H, G], lengths: [0.249831343879, 0.300918866341, 0.181966526976], density: 0.3}  # hoof; sides JH, HG, GJ
  cord_HI: {type: bar, points: [H, I], length: 0.104780771113, density: 0.05}  # tendon

joints:  # a revolute joint's point is its name
  O1: {type: revolute, bodies: [ground, crank]}
  O2: {type: revolute, bodies: [ground, rocker, tibia]}
  A: {type: revolute, bodies: [crank, coupler, link_AD]}
  B: {type: revolute, bodies: [coupler, hip_link]}
  C: {type: revolute, bodies: [hip_link, rocker, link_DC, cord_EC]}
  D: {type: revolute, bodies: [link_AD, link_DC, link_DF]}
  E: {type: revolute, bodies: [cord_FE, cord_EC]}
  F: {type: revolute, bodies: [tibia, link_DF, cord_FE, cannon]}
  I: {type: revolute, bodies: [tibia, cord_HI]}
  J: {type: revolute, bodies: [cannon, cord_KJ, hoof]}
  H: {type: revolute, bodies: [hoof, cord_HI]}
  K: {type: revolute, bodies: [link_DC, cord_KJ]}
  # 20 pairwise pins: 3*14 - 2*20 = 2

drivers:
  crank:
    type: rotational
    axle: O1
    pin: A
    function: {type: linear, value: 0.0, rate: 114.59155902616465}  # 2 rad/s in deg/s
  L3:  # the paper's relative distance driver between B and the ground pivot O2
    type: distance
    points: [B, O2]
    levels: {min: 0.0951582761734, avg: 0.107904769724, max: 0.165460990836}
    level: avg
    # min and max are fitted to the 3-bar rocker ranges of Table 2 (beta_1 = [O2, B]: 94-124 deg at
    # min, 96-114 deg at max). avg is NOT the midpoint: it is a fitted fraction 0.181
    # of the way from min to max, chosen by the fit for the avg-level duty factor and depth.

end_effector: G
reference_point: O2

loops:  # Table 2 of the paper; [P, Q] = ccw angle of P->Q from +x, [P, Q, R] = angle at Q from Q->P to Q->R
  three_bar: {joints: [O1, A, B, O2], input: [O1, A], output: [O2, B]}  # B-O2 is the L3 driver
  # D is not on this loop here: D is the 5R pin off the rocker C-O2, so the paper's five-point
  # O2-F-E-C-D-O2 is the four-bar O2-F-E-C closed by the rocker (see docs).
  parallelogram_1: {joints: [O2, F, E, C], input: [E, F, O2], output: [O2, C, E]}
  five_bar: {joints: [O1, A, D, C, O2], input: [O1, A], output: [O2, C]}
  parallelogram_2: {joints: [I, F, J, H], input: [J, F, I], output: [I, H, J]}
  foot: {joints: [J, H, G], input: [J, H], output: [G, J]}  # rigid: alpha - beta constant

analysis:  # the paper's Table 1
  type: kinematic
  t_end: 4.0
  dt: 0.001
  integrator: euler
  baumgarte: {alpha: 15.0}  # beta defaults to sqrt(2 alpha)

gait:
  ground_tolerance: "2%"  # stance: toe y <= min y + 2 % of the step height, the same rule for every run

# Fit summary (tools/reconstruct_horse_leg.py; target in brackets):
#   min: duty 0.056 [0.1782], depth below O2 0.194 m [0.073], step height 0.0500 m
#   avg: duty 0.063 [0.227], depth below O2 0.193 m [0.1924], step height 0.0542 m
#   max: duty 0.109 [0.3267], depth below O2 0.178 m [0.281], step height 0.0689 m
# Depth increases with L3 (dense): False; step height increases with L3 (dense): True.
# Toe is the lowest joint: True.
# Misses are explained in docs/horse_leg_model.md.
