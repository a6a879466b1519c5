"""The horse-leg reconstruction's own closed-form solver: an independent check of
``mechanisms/horse_leg.yaml`` and a bound on the depths any lower leg can reach.

    .venv/bin/python tools/reconstruct_horse_leg.py [--yaml FILE] [--json OUT]      # score the file (< 1 s)
    .venv/bin/python tools/reconstruct_horse_leg.py --depth-bound [--json OUT]      # the depth bound (~10 s)

The file itself is fitted by the product, not here:

    .venv/bin/horseleg fit mechanisms/horse_leg.yaml --targets mechanisms/targets/horse_leg.targets.yaml -o X.yaml

(docs/horse_leg_model.md, section 4). What is left here is what only this topology has:

* Topology (14 moving bodies, 20 pairwise pins, mobility 3*14 - 2*20 = 2 before the drivers):
    crank O1-A; 3-bar coupler A-B; L3 = |B - O2| (distance driver, not a body);
    upper triangle B-C-O2: bars B-C and O2-C ("rocker", rigid with L3 at a fixed L3 length);
    5R loop O1-A-D-C-O2: bars A-D and D-C (D is driven by the crank and by the rocker);
    parallelogram 1 O2-F-E-C: tibia O2-F (carries I), F-E, E-C, and the rocker C-O2; F is placed
      by the tibia and the bar D-F;
    parallelogram 2 I-F-J-H: tibia side I-F, bar F-J, hoof side J-H, bar H-I; J is placed by the
      bar F-J and the bar C-J;
    hoof triangle J-H-G, toe G.
  With the crank angle and L3 given, every pin is a circle-circle intersection on a fixed branch
  (the signs are read from the file's reference pose), so ``solve`` is the whole position problem,
  vectorised over crank angles, L3 values and parameter vectors. ``read_yaml`` turns the file into
  this solver's parameters (lengths, ratios, the vertices I and G in their bodies' frames).
* ``report``: every figure of the paper at 3600 crank angles and 44 L3 values, computed without the
  product's solver (tests hold the file's `expect:` pins and the product's runs to it).
* The crank torque by the energy method, tau = d(T + V)/d(theta), with the file's mass model
  (uniform slender bars, a linear density per anatomical segment, DENSITY below; a triangle is the
  rigid union of its bars); L3 is constant within a run, so the distance driver does no work.
* ``depth_bound``: how close any lower leg can come to the paper's depths, given the angle histories
  Table 2 imposes (docs/horse_leg_model.md, section 6).
* Gait metrics over one crank period T = pi s; stance when y_toe <= min y_toe + 2 % of the step
  height (the file's rule); depth = y_O2 - min y_toe.

tools/horse_leg_screens.py and tools/design_horse_leg_gait.py build on these functions.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

ROOT = Path(__file__).resolve().parent.parent
YAML_PATH = ROOT / "mechanisms" / "horse_leg.yaml"

O1 = np.array([0.0, 0.0])
O2 = np.array([-0.12, -0.15])
OMEGA = 2.0  # rad/s
PERIOD = 2 * math.pi / OMEGA
GRAVITY = 9.81
TOL_PCT = 2.0  # ground tolerance, % of step height

# ---------------------------------------------------------------- targets (issue 4, paper Table 2)
DUTY = (0.1782, 0.227, 0.3267)  # min, avg, max L3
DEPTH = (0.073, 0.1924, 0.281)  # y_O2 - min y_toe, m
TABLE2 = {  # (loop, angle) -> {level: (lo, hi)} in degrees
    ("three_bar", "beta"): {"min": (94.0, 124.0), "max": (96.0, 114.0)},
    ("parallelogram_1", "alpha"): {"min": (51.6, 141.0), "max": (35.9, 86.7)},
    ("parallelogram_1", "beta"): {"min": (50.8, 139.0), "max": (35.0, 86.0)},
    ("five_bar", "beta"): {"min": (29.5, 60.3), "max": (51.5, 69.9)},
    ("parallelogram_2", "alpha"): {"min": (51.1, 145.0), "max": (34.5, 87.6)},
    ("parallelogram_2", "beta"): {"min": (49.7, 140.0), "max": (33.1, 85.7)},
    ("foot", "alpha"): {"min": (107.4, 169.7)},
    ("foot", "beta"): {"min": (7.0, 69.33)},
}



# ----------------------------------------------------------------------------- parameters
# name, lower, upper. Lengths in m. "tib_ratio" = |O2F| / |O2C| (> 1: O2-F is the long side);
# (iu, iv) = I - F in the tibia frame (x along O2->F) in units of |O2F|; "fj_ratio" = |FJ| / |IF|
# (< 1: I-F is the long side); (gu, gv) = G - J in the hoof frame (x along J->H), m.
PARAMS = [
    ("r", 0.018, 0.032),
    ("AB", 0.13, 0.20),
    ("L3min", 0.07, 0.12),
    ("L3max", 0.14, 0.19),
    ("avg_frac", 0.15, 0.85),
    ("O2C", 0.05, 0.20),
    ("BC", 0.05, 0.22),
    ("AD", 0.03, 0.35),
    ("CD", 0.03, 0.35),
    ("tib_ratio", 1.05, 3.0),
    ("DF", 0.03, 0.45),
    ("iu", -1.5, 1.5),
    ("iv", -0.6, 0.6),
    ("fj_ratio", 0.1, 0.95),
    ("CJ", 0.03, 0.6),
    ("gu", -0.3, 0.3),
    ("gv", -0.3, 0.3),
]
PNAMES = [p[0] for p in PARAMS]
BOUNDS = [(lo, hi) for _, lo, hi in PARAMS]
IDX = {n: i for i, n in enumerate(PNAMES)}

# Linear density per anatomical segment, kg/m (see docs/horse_leg_model.md, "Mass model").
DENSITY = {
    "drive": 0.5,  # crank and 3-bar coupler: the motor side, not anatomy
    "thigh": 1.5,  # upper triangle and 5R bars: the massive proximal limb (femur + thigh muscles)
    "shank": 0.45,  # tibia and its driving bar D-F (gaskin)
    "tendon": 0.05,  # reciprocal-apparatus cords F-E, E-C, H-I and the flexor cord C-J
    "cannon": 0.2,  # F-J (metatarsus)
    "hoof": 0.3,  # pastern + hoof triangle J-H-G
}


# ------------------------------------------------------------------------------- geometry
def perp(v):
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


def cci(P1, r1, P2, r2, s):
    """Circle-circle intersection: the point X with |X-P1| = r1, |X-P2| = r2, on side s (+1: left
    of P1->P2). Returns (X, h2, sin_gamma): h2 < 0 means no assembly; sin_gamma = sine of the angle
    between X->P1 and X->P2 (0 = singular dyad)."""
    d_vec = P2 - P1
    d2 = d_vec[..., 0] ** 2 + d_vec[..., 1] ** 2
    d = np.sqrt(d2)
    a = (r1**2 - r2**2 + d2) / (2 * d)
    h2 = r1**2 - a**2
    h = np.sqrt(np.maximum(h2, 0.0))
    u = d_vec / d[..., None]
    X = P1 + a[..., None] * u + (s * h)[..., None] * perp(u)
    sin_g = d * h / (r1 * r2)
    return X, h2, sin_g


def derived(x):
    """Parameter vector(s) -> dict of lengths; x has shape (n_params, ...) ."""
    g = {n: x[i] for i, n in enumerate(PNAMES)}
    g["L3avg"] = g["L3min"] + g["avg_frac"] * (g["L3max"] - g["L3min"])
    g["O2F"] = g["tib_ratio"] * g["O2C"]
    g["FE"] = g["O2C"]  # parallelogram 1 is exact
    g["CE"] = g["O2F"]
    g["IF"] = g["O2F"] * np.hypot(g["iu"], g["iv"])
    g["FJ"] = g["fj_ratio"] * g["IF"]
    g["JH"] = g["IF"]  # parallelogram 2 is exact
    g["HI"] = g["FJ"]
    return g


def solve(x, theta, L3, branches):
    """Positions of every point. x: (n_params, S) ; theta: (N,) ; L3: (S, L).
    Returns dict name -> (S, L, N, 2) and the dyad quality arrays."""
    g = derived(x)
    sh = lambda v: np.asarray(v, float)[:, None, None]  # noqa: E731  (S,) -> (S,1,1)
    r = sh(g["r"])
    S, L = L3.shape
    N = theta.size
    shape = (S, L, N)
    c, s_ = np.cos(theta), np.sin(theta)
    A = np.broadcast_to(np.stack([r * c, r * s_], axis=-1), shape + (2,))
    O2b = np.broadcast_to(O2, shape + (2,))
    L3b = np.broadcast_to(L3[:, :, None], shape)
    q = {}
    B, q["B"], m_B = cci(A, np.broadcast_to(sh(g["AB"]), shape), O2b, L3b, branches["B"])
    C, q["C"], m_C = cci(B, np.broadcast_to(sh(g["BC"]), shape), O2b, np.broadcast_to(sh(g["O2C"]), shape),
                         branches["C"])
    D, q["D"], m_D = cci(A, np.broadcast_to(sh(g["AD"]), shape), C, np.broadcast_to(sh(g["CD"]), shape),
                         branches["D"])
    F, q["F"], m_F = cci(O2b, np.broadcast_to(sh(g["O2F"]), shape), D, np.broadcast_to(sh(g["DF"]), shape),
                         branches["F"])
    E = F + (C - O2b)
    ex = (F - O2b) / sh(g["O2F"])[..., None]
    ey = perp(ex)
    IFv = sh(g["O2F"]) * 1.0
    I = F + (IFv * sh(g["iu"]))[..., None] * ex + (IFv * sh(g["iv"]))[..., None] * ey
    J, q["J"], m_J = cci(F, np.broadcast_to(sh(g["FJ"]), shape), C, np.broadcast_to(sh(g["CJ"]), shape),
                         branches["J"])
    H = J + (I - F)
    fx = (H - J) / sh(g["JH"])[..., None]
    fy = perp(fx)
    G = J + sh(g["gu"])[..., None] * fx + sh(g["gv"])[..., None] * fy
    pts = dict(A=A, B=B, C=C, D=D, E=E, F=F, G=G, H=H, I=I, J=J)
    margins = dict(B=m_B, C=m_C, D=m_D, F=m_F, J=m_J)
    return pts, margins, q


# -------------------------------------------------------------------------------- angles
def ang(v):
    return np.arctan2(v[..., 1], v[..., 0])


def ang3(P, Q, R):
    """Signed angle at Q from Q->P to Q->R (ccw positive), in (-pi, pi]."""
    u, v = P - Q, R - Q
    return np.arctan2(u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0], u[..., 0] * v[..., 0] + u[..., 1] * v[..., 1])


def rng_deg(a):
    """(lo, hi) of an angle series over the last axis: unwrapped, lo shifted into [0, 360)."""
    u = np.degrees(np.unwrap(a, axis=-1))
    lo, hi = u.min(-1), u.max(-1)
    sh = 360.0 * np.floor(lo / 360.0)
    return lo - sh, hi - sh


# The loop angle definitions (point names as in the YAML). For each parallelogram all vertex
# choices are candidates; the fit keeps the best one (DEFS below, fixed after exploration).
def angle_series(pts, spec):
    P = {k: v for k, v in pts.items()}
    get = lambda n: P[n] if n in P else np.broadcast_to(O2 if n == "O2" else O1, P["A"].shape)  # noqa: E731
    if len(spec) == 2:
        return ang(get(spec[1]) - get(spec[0]))
    return ang3(get(spec[0]), get(spec[1]), get(spec[2]))


# -------------------------------------------------------------------------------- gait
def duty_exact(y, tol_pct=TOL_PCT):
    """Exact duty factor of a periodic sampled path (linear interpolation), per row of y (..., N)."""
    ymin, ymax = y.min(-1, keepdims=True), y.max(-1, keepdims=True)
    f = y - (ymin + tol_pct / 100.0 * (ymax - ymin))
    a, b = f, np.roll(f, -1, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        u = a / (a - b)
    frac = np.where((a <= 0) & (b <= 0), 1.0, np.where((a <= 0) & (b > 0), u, np.where((a > 0) & (b <= 0), 1 - u, 0.0)))
    return frac.mean(-1)


def duty_smooth(y, tol_pct=TOL_PCT):
    ymin, ymax = y.min(-1, keepdims=True), y.max(-1, keepdims=True)
    tol = tol_pct / 100.0 * (ymax - ymin)
    z = (ymin + tol - y) / (0.25 * tol + 1e-9)
    return (1.0 / (1.0 + np.exp(-np.clip(z, -50, 50)))).mean(-1)


def d_theta(f, dth, axis):
    return (np.roll(f, -1, axis=axis) - np.roll(f, 1, axis=axis)) / (2 * dth)


# --------------------------------------------------------------------------- bodies & mass
# body name -> (type, points, segment). Order = YAML order.
BODIES = [
    ("crank", "bar", ("O1", "A"), "drive"),
    ("coupler", "bar", ("A", "B"), "drive"),
    ("hip_link", "bar", ("B", "C"), "thigh"),
    ("rocker", "bar", ("O2", "C"), "thigh"),
    ("link_AD", "bar", ("A", "D"), "thigh"),
    ("link_DC", "bar", ("D", "C"), "thigh"),
    ("tibia", "triangle", ("O2", "F", "I"), "shank"),
    ("link_DF", "bar", ("D", "F"), "shank"),
    ("cord_FE", "bar", ("F", "E"), "tendon"),
    ("cord_EC", "bar", ("E", "C"), "tendon"),
    ("cannon", "bar", ("F", "J"), "cannon"),
    ("cord_CJ", "bar", ("C", "J"), "tendon"),
    ("hoof", "triangle", ("J", "H", "G"), "hoof"),
    ("cord_HI", "bar", ("H", "I"), "tendon"),
]


def energy_torque(pts, dth, density=DENSITY):
    """Crank torque tau(theta) = d(T+V)/dtheta for each (S, L) row; pts arrays (S, L, N, 2)."""
    P = dict(pts)
    shape = P["A"].shape
    P["O1"] = np.broadcast_to(O1, shape)
    P["O2"] = np.broadcast_to(O2, shape)
    T = np.zeros(shape[:-1])
    V = np.zeros(shape[:-1])
    for _, kind, names, seg in BODIES:
        rho = density[seg]
        verts = [P[n] for n in names]
        sides = [(verts[k], verts[(k + 1) % len(verts)]) for k in range(len(verts) if kind == "triangle" else 1)]
        ms, mids, Ls = [], [], []
        for p, q_ in sides:
            Lk = np.linalg.norm(q_ - p, axis=-1)
            ms.append(rho * Lk)
            mids.append(0.5 * (p + q_))
            Ls.append(Lk)
        m = sum(ms)
        com = sum(mk[..., None] * mid for mk, mid in zip(ms, mids, strict=True)) / m[..., None]
        J = sum(mk * Lk**2 / 12 + mk * np.sum((mid - com) ** 2, -1) for mk, Lk, mid in zip(ms, Ls, mids, strict=True))
        phi = ang(verts[1] - verts[0])
        vc = d_theta(com, dth, axis=-2) * OMEGA
        dphi = np.angle(np.exp(1j * (np.roll(phi, -1, axis=-1) - np.roll(phi, 1, axis=-1))))  # wrapped
        wphi = dphi / (2 * dth) * OMEGA
        T = T + 0.5 * m * np.sum(vc**2, -1) + 0.5 * J * wphi**2
        V = V + m * GRAVITY * com[..., 1]
    return d_theta(T + V, dth, axis=-1)



# ---------------------------------------------------------------------------- gait events
LEVELS = ("min", "avg", "max")


def events(y, dth):
    """Touchdown index (start of the longest stance interval), stance mask; rows of y (..., N)."""
    ymin, ymax = y.min(-1, keepdims=True), y.max(-1, keepdims=True)
    stance = y <= ymin + TOL_PCT / 100.0 * (ymax - ymin)
    return stance


ALL_DYADS = ("B", "C", "D", "F", "J")
ALL_LOOPS = ("parallelogram_1", "parallelogram_2", "foot")
# The branch of each dyad: the side of the new point from P1 -> P2 (read from the file; see read_yaml)
BRANCHES = dict(B=-1, C=+1, D=+1, F=-1, J=-1)


def qualitative(pts, dth, lev=1, density=DENSITY):
    """Qualitative findings at one level for every member: returns dict of arrays (S,)."""
    G = pts["G"][:, lev]  # (S, N, 2)
    y = G[..., 1]
    N = y.shape[-1]
    v = d_theta(G, dth, axis=-2) * OMEGA
    a = d_theta(v, dth, axis=-2) * OMEGA
    sp = np.linalg.norm(v, axis=-1)
    ac = np.linalg.norm(a, axis=-1)
    stance = events(y, dth)
    # touchdown / lift-off of the stance interval that holds the lowest sample
    S = y.shape[0]
    kmin = np.argmin(y, axis=-1)
    idx = (kmin[:, None] + np.arange(N)[None, :]) % N
    r = np.take_along_axis(stance, idx, axis=-1)  # r[:, 0] is the lowest sample (in stance)
    after = np.argmax(~r, axis=-1)  # first swing sample after the minimum
    before = np.argmax(~r[:, ::-1], axis=-1)  # swing samples counted back from the end
    lo_ = (kmin + after) % N
    td = (kmin - before) % N
    ix = np.arange(S)
    n10 = max(int(round(0.10 * N)), 1)
    n05 = max(int(round(0.05 * N)), 1)
    n25 = max(int(round(0.25 * N)), 1)
    v_td = sp[ix, td]
    v_before = sp[ix, (td - n10) % N]
    v_after = sp[ix, (td + n05) % N]
    rise = (v_td - v_before) / (sp.mean(-1) + 1e-9)
    drop = (v_td - v_after) / (sp.mean(-1) + 1e-9)
    kmax = np.argmax(ac, axis=-1)
    lead = (td - kmax) % N  # samples from the peak to touchdown
    acc_ok = lead <= n25
    acc_miss = np.where(acc_ok, 0.0, np.minimum(np.abs(lead - n25 / 2), N - np.abs(lead - n25 / 2)) / N)
    one = {k: v[:, lev:lev + 1] for k, v in pts.items()}
    tau = energy_torque(one, dth, density)[:, 0]
    swing = ~stance
    tau_sw = np.where(swing, tau, 0).sum(-1) / np.maximum(swing.sum(-1), 1)
    tau_st = np.where(stance, tau, 0).sum(-1) / np.maximum(stance.sum(-1), 1)
    frac_sw = np.where(swing, tau > 0, False).sum(-1) / np.maximum(swing.sum(-1), 1)
    frac_st = np.where(stance, tau < 0, False).sum(-1) / np.maximum(stance.sum(-1), 1)
    tscale = np.abs(tau).max(-1) + 1e-9
    pen = (np.maximum(0.05 - rise, 0) ** 2 * 10 + np.maximum(0.05 - drop, 0) ** 2 * 10 + acc_miss * 4
           + np.maximum(0.9 - frac_st, 0) ** 2 * 4 + np.maximum(0.8 - frac_sw, 0) ** 2 * 4
           + np.maximum(tau_st / tscale + 0.05, 0) ** 2 * 10 + np.maximum(-tau_sw / tscale + 0.05, 0) ** 2 * 10)
    return dict(penalty=np.nan_to_num(pen, nan=10.0), rise=rise, drop=drop, acc_before=lead / N,
                acc_ok=acc_ok, tau_sw=tau_sw, tau_st=tau_st, frac_sw=frac_sw, frac_st=frac_st, td=td,
                lo=lo_, speed=sp, acc=ac, tau=tau, stance=stance)


# ------------------------------------------------------------------------------------ report
N_REPORT = 3600  # crank angles per cycle in the report (0.1 deg)


def report(x, defs, n_theta=N_REPORT, n_dense=41):
    """Every target of issue 4 at full resolution. Returns a nested dict of plain floats."""
    x = np.asarray(x, float)
    X = x[:, None]
    g = {k: float(np.asarray(v).ravel()[0]) for k, v in derived(X).items()}
    theta = np.linspace(0, 2 * np.pi, n_theta, endpoint=False)
    dth = theta[1] - theta[0]
    lv = [g["L3min"], g["L3avg"], g["L3max"]]
    dense = list(np.linspace(g["L3min"], g["L3max"], n_dense))
    L3 = np.array([lv + dense])
    pts, margins, h2s = solve(X, theta, L3, BRANCHES)
    out = {"lengths": g, "levels": dict(zip(LEVELS, lv, strict=True))}
    # assembly / full turn / singularity over the dense L3 set
    h2 = min(float(np.min(h2s[k])) for k in ALL_DYADS)
    mg = {k: float(np.degrees(np.arcsin(np.clip(np.min(margins[k]), 0, 1)))) for k in ALL_DYADS}
    q1 = np.degrees(np.abs(ang3(pts["C"], np.broadcast_to(O2, pts["C"].shape), pts["F"])))
    q2 = np.degrees(np.abs(ang3(pts["I"], pts["F"], pts["J"])))
    out["assembly"] = {
        "every_dyad_closes": bool(h2 > 0), "n_L3_values": len(lv) + n_dense, "n_crank_angles": n_theta,
        "min_dyad_angle_deg": mg,
        "parallelogram_1_interior_deg": [float(q1.min()), float(q1.max())],
        "parallelogram_2_interior_deg": [float(q2.min()), float(q2.max())],
    }
    # Table 2
    specs = {("three_bar", "alpha"): ("O1", "A"), ("three_bar", "beta"): ("O2", "B"),
             ("five_bar", "alpha"): ("O1", "A"), ("five_bar", "beta"): ("O2", "C")}
    for loop in ALL_LOOPS:
        specs[(loop, "alpha")], specs[(loop, "beta")] = defs[loop]
    t2 = {}
    for (loop, which), spec in specs.items():
        a = angle_series(pts, spec)[0]
        t2[f"{loop}.{which}"] = {}
        for li, lev in enumerate(LEVELS):
            u = np.degrees(np.unwrap(a[li]))
            lo, hi = float(u.min()), float(u.max())
            if hi - lo > 359.0:
                lo, hi = 0.0, 360.0
            else:
                sh = 360.0 * math.floor(lo / 360.0)
                lo, hi = lo - sh, hi - sh
            tgt = TABLE2.get((loop, which), {}).get(lev)
            t2[f"{loop}.{which}"][lev] = {"range": [lo, hi], "target": list(tgt) if tgt else None,
                                          "error": [lo - tgt[0], hi - tgt[1]] if tgt else None}
    out["table2"] = t2
    out["angle_specs"] = {f"{k[0]}.{k[1]}": list(v) for k, v in specs.items()}
    # gait and qualitative at each level, dense monotonicity
    y = pts["G"][0, :, :, 1]
    depth = O2[1] - y.min(-1)
    height = y.max(-1) - y.min(-1)
    stride = np.ptp(pts["G"][0, :, :, 0], axis=-1)
    duty = duty_exact(y)
    out["gait"] = {lev: {"depth": float(depth[i]), "step_height": float(height[i]), "stride": float(stride[i]),
                         "duty_factor": float(duty[i]), "ground_tolerance": float(TOL_PCT / 100 * height[i])}
                   for i, lev in enumerate(LEVELS)}
    dd, hh = depth[3:], height[3:]
    out["monotone"] = {"depth_levels": bool(depth[0] < depth[1] < depth[2]),
                       "step_height_levels": bool(height[0] < height[1] < height[2]),
                       "depth_dense": bool(np.all(np.diff(dd) > 0)), "step_height_dense": bool(np.all(np.diff(hh) > 0))}
    ylow = y.min(-1)
    others = {n: float(np.min(pts[n][0, :, :, 1].min(-1) - ylow)) for n in "ABCDEFHIJ"}
    out["toe_is_lowest"] = {"clearance_of_other_joints_m": others, "ok": bool(min(others.values()) > 0)}
    qual = {}
    for i, lev in enumerate(LEVELS):
        q = qualitative({k: v[:, :3] for k, v in pts.items()}, dth, lev=i)
        qual[lev] = {
            "speed_rises_into_touchdown": bool(q["rise"][0] > 0), "rise_rel": float(q["rise"][0]),
            "speed_drops_after_touchdown": bool(q["drop"][0] > 0), "drop_rel": float(q["drop"][0]),
            "accel_peak_before_touchdown_T": float(q["acc_before"][0]),
            "accel_peak_in_last_quarter_before_touchdown": bool(q["acc_ok"][0]),
            "torque_mean_swing_Nm": float(q["tau_sw"][0]), "torque_mean_stance_Nm": float(q["tau_st"][0]),
            "swing_fraction_torque_positive": float(q["frac_sw"][0]),
            "stance_fraction_torque_negative": float(q["frac_st"][0]),
            "speed_min": float(q["speed"][0].min()), "speed_max": float(q["speed"][0].max()),
            "accel_max": float(q["acc"][0].max()),
        }
    out["qualitative"] = qual
    # cross-check with the project's gait module when it exists (not used by the fit)
    try:
        from horseleg_cli.analysis.gait import GroundRule, gait_metrics

        t = np.append(theta, 2 * np.pi) / OMEGA  # close the period: the window is [t_end - T, t_end)
        chk = {}
        for i, lev in enumerate(LEVELS):
            G = np.vstack([pts["G"][0, i], pts["G"][0, i, :1]])
            m = gait_metrics(t, G, period=PERIOD, rule=GroundRule(percent=TOL_PCT), reference_y=O2[1])
            chk[lev] = {"duty_factor": m.duty_factor, "depth_below_pivot": m.depth_below_pivot,
                        "step_height": m.step_height}
        out["gait_module_check"] = chk
    except Exception as exc:  # pragma: no cover - optional
        out["gait_module_check"] = f"unavailable: {exc}"
    out["_pts_ref"] = {k: v[0, 1, 0] for k, v in pts.items()}  # reference pose: crank 0, L3 avg
    return out


def level_points(x, n_theta, branches=None):
    """Every point at the min, avg and max L3 levels over one crank turn of n_theta angles, for one
    parameter vector: (theta (N,), L3 (1, 3), points name -> (1, 3, N, 2))."""
    X = np.asarray(x, float)[:, None]
    g = derived(X)
    theta = np.linspace(0, 2 * np.pi, n_theta, endpoint=False)
    L3 = np.array([[float(g["L3min"][0]), float(g["L3avg"][0]), float(g["L3max"][0])]])
    with np.errstate(all="ignore"):
        pts, _, _ = solve(X, theta, L3, BRANCHES if branches is None else branches)
    return theta, L3, pts


DEPTH_BOUND_MAX_LENGTH = 0.5  # m: every lower-leg vector in the bound is at most this long (the model is ~0.3 m)


def depth_bound(x, n_theta=360, n_samples=40000, seed=0):
    """How close can ANY lower leg come to the paper's three depths, given the angle histories that
    this geometry's Table 2 rows impose?

    Table 2 fixes how the lower leg turns, not how long it is: the tibia angle follows from the
    rocker (5R beta_3) and the parallelogram-1 interior angle, the cannon angle from the tibia and
    the parallelogram-2 interior angle, and the hoof is parallel-guided by the tibia. So
    toe - O2 = R(phi_tibia) w + R(phi_cannon) v for two constant vectors w (tibia + hoof, in the
    tibia frame) and v (cannon, in the cannon frame), whatever the link lengths. We take the angle
    histories of this geometry at the three L3 levels and minimise the worst relative depth error
    over w and v, each at most DEPTH_BOUND_MAX_LENGTH long:

    * ``relaxed``: w and v free (the toe may even sit above the hock);
    * ``physical``: w = (|O2F|, 0) + g with |O2F| >= |O2C| (O2-F is the long side, 'lsls') and neither
      the hock F nor the fetlock J ever below the toe's lowest point (the toe is what touches the
      ground; the same test as the report's "toe is the lowest joint");
    * ``*_min_max``: the same over the min and max levels only, so the bound does not depend on
      where the avg level was put.

    Random search (fixed seed) and a Nelder-Mead polish of the ten best samples. The shipped toe is
    one member of the relaxed family, so its own error can never be below the relaxed bound (a
    test holds the script to that)."""
    g = derived(np.asarray(x, float)[:, None])
    theta, L3, pts = level_points(x, n_theta)
    pt = ang(pts["F"] - O2)[0]  # (3 levels, N) tibia O2->F
    pc = ang(pts["J"] - pts["F"])[0]  # cannon F->J
    target = np.array(DEPTH)
    a_min = float(g["O2C"][0])
    cap = DEPTH_BOUND_MAX_LENGTH

    def rot_y(vx, vy, phi):  # y component of R(phi) (vx, vy)
        return vx[..., None, None] * np.sin(phi) + vy[..., None, None] * np.cos(phi)

    def cost(z, physical, levels=(0, 1, 2)):
        """z (..., 5) = (a, vx, vy, gx, gy): tibia length, cannon vector, toe offset (tibia frame)."""
        a, vx, vy, gx, gy = (z[..., k] for k in range(5))
        zero = np.zeros_like(a)
        y_hock = rot_y(a, zero, pt)
        y_fetlock = y_hock + rot_y(vx, vy, pc)
        y_toe = y_fetlock + rot_y(gx, gy, pt)
        depth = -y_toe.min(-1)
        c = np.abs(depth / target - 1)[..., list(levels)].max(-1)
        lens = np.stack([np.abs(a), np.hypot(vx, vy), np.hypot(gx, gy)], -1)
        c = c + 10 * np.maximum(lens - cap, 0).sum(-1)
        if physical:
            ground = y_toe.min(-1)  # the toe's lowest point is the ground line of that level
            below = np.maximum(ground - np.minimum(y_hock, y_fetlock).min(-1), 0).max(-1)
            c = c + 10 * np.maximum(a_min - a, 0) + 10 * below
        return c, depth

    rng = np.random.default_rng(seed)
    out = {"max_length_m": cap, "n_crank_angles": n_theta, "levels_m": L3[0].tolist()}
    for name, physical, levels in (("relaxed", False, (0, 1, 2)), ("physical", True, (0, 1, 2)),
                                   ("relaxed_min_max", False, (0, 2)), ("physical_min_max", True, (0, 2))):
        Z = rng.uniform(-cap, cap, (n_samples, 5)) / math.sqrt(2)
        Z[:, 0] = rng.uniform(a_min if physical else 0.0, cap, n_samples)
        c = np.concatenate([cost(Z[i:i + 4000], physical, levels)[0] for i in range(0, n_samples, 4000)])
        best = None
        for i in np.argsort(c)[:10]:
            r = minimize(lambda z, p=physical, lv=levels: float(cost(z[None], p, lv)[0][0]), Z[i], method="Nelder-Mead",
                         options=dict(xatol=1e-7, fatol=1e-8, maxiter=4000))
            if best is None or r.fun < best.fun:
                best = r
        c_best, depth = cost(best.x[None], physical, levels)
        out[name] = {"worst_relative_error": float(c_best[0]), "depths_m": [float(v) for v in depth[0]],
                     "vectors_m": [float(v) for v in best.x]}
    return out


def print_report(rep, log=print):
    L = rep["levels"]
    log(f"L3 levels: min {L['min']:.5f}  avg {L['avg']:.5f}  max {L['max']:.5f} m")
    a = rep["assembly"]
    log(f"assembly over {a['n_L3_values']} L3 values x {a['n_crank_angles']} crank angles: every dyad closes: "
        f"{a['every_dyad_closes']}; smallest dyad angle (deg): "
        + ", ".join(f"{k} {v:.1f}" for k, v in a["min_dyad_angle_deg"].items()))
    log("Table 2 (deg)                      level  achieved          target            error")
    for key, levs in rep["table2"].items():
        for lev, r in levs.items():
            if r["target"] is None:
                continue
            log(f"  {key:32s} {lev:4s}  {r['range'][0]:6.1f}-{r['range'][1]:6.1f}   "
                f"{r['target'][0]:6.1f}-{r['target'][1]:6.1f}   {r['error'][0]:+5.1f} {r['error'][1]:+5.1f}")
    log(f"gait (stance: y <= min y + {TOL_PCT:g} % of step height; one crank period)")
    for i, lev in enumerate(LEVELS):
        gm = rep["gait"][lev]
        log(f"  {lev}: duty {gm['duty_factor']:.4f} (target {DUTY[i]}), depth {gm['depth']:.4f} m "
            f"(target {DEPTH[i]}), step height {gm['step_height']:.4f} m, stride {gm['stride']:.4f} m")
    log(f"monotone in L3: {rep['monotone']}")
    log(f"toe is the lowest joint at its lowest point: {rep['toe_is_lowest']['ok']}")
    for lev, q in rep["qualitative"].items():
        log(f"  {lev}: speed rises into touchdown {q['speed_rises_into_touchdown']}, drops after "
            f"{q['speed_drops_after_touchdown']}; |a| peak {q['accel_peak_before_touchdown_T']:.3f} T "
            "before touchdown; "
            f"torque + in {100 * q['swing_fraction_torque_positive']:.0f} % of swing, - in "
            f"{100 * q['stance_fraction_torque_negative']:.0f} % of stance")


# ------------------------------------------------------------------------------ YAML in
def read_yaml(path=YAML_PATH):
    """Parameter vector and angle definitions back from a shipped YAML (lengths, offsets, branches)."""
    import yaml

    doc = yaml.safe_load(Path(path).read_text())
    P = {k: np.array(v, float) for k, v in doc["points"].items()}
    B = doc["bodies"]
    ln = lambda b: float(B[b]["length"])  # noqa: E731
    x = np.zeros(len(PNAMES))
    lv = doc["drivers"]["L3"]["levels"]
    x[IDX["r"]] = ln("crank")
    x[IDX["AB"]] = ln("coupler")
    x[IDX["L3min"]], x[IDX["L3max"]] = lv["min"], lv["max"]
    x[IDX["avg_frac"]] = (lv["avg"] - lv["min"]) / (lv["max"] - lv["min"])
    x[IDX["O2C"]] = ln("rocker")
    x[IDX["BC"]] = ln("hip_link")
    x[IDX["AD"]] = ln("link_AD")
    x[IDX["CD"]] = ln("link_DC")
    a, b, c = B["tibia"]["lengths"]  # O2F, FI, IO2
    x[IDX["tib_ratio"]] = a / x[IDX["O2C"]]
    x[IDX["DF"]] = ln("link_DF")
    def cr(o, p, q):
        u, v = P[p] - P[o], P[q] - P[o]
        return float(u[0] * v[1] - u[1] * v[0])

    xi = (a * a + c * c - b * b) / (2 * a)
    yi = math.sqrt(max(c * c - xi * xi, 0.0)) * (1 if cr("O2", "F", "I") > 0 else -1)
    x[IDX["iu"]], x[IDX["iv"]] = (xi - a) / a, yi / a
    IF = math.hypot(xi - a, yi)
    x[IDX["fj_ratio"]] = ln("cannon") / IF
    x[IDX["CJ"]] = ln("cord_CJ")
    jh, hg, gj = B["hoof"]["lengths"]
    xg = (jh * jh + gj * gj - hg * hg) / (2 * jh)
    yg = math.sqrt(max(gj * gj - xg * xg, 0.0)) * (1 if cr("J", "H", "G") > 0 else -1)
    x[IDX["gu"]], x[IDX["gv"]] = xg, yg
    # exactness of the parallelograms as shipped
    par = {"cord_FE=rocker": ln("cord_FE") - ln("rocker"), "cord_EC=O2F": ln("cord_EC") - a,
           "hoof JH=FI": jh - b, "cord_HI=cannon": ln("cord_HI") - ln("cannon")}
    # branches from the reference coordinates (side of the new point w.r.t. P1->P2 of each dyad)
    br = {"B": np.sign(cr("A", "O2", "B")), "C": np.sign(cr("B", "O2", "C")), "D": np.sign(cr("A", "C", "D")),
          "F": np.sign(cr("O2", "D", "F")), "J": np.sign(cr("F", "C", "J"))}
    loops = doc["loops"]
    defs = {k: (tuple(loops[k]["input"]), tuple(loops[k]["output"])) for k in ALL_LOOPS}
    return x, {k: int(v) for k, v in br.items()}, defs, par, doc


def _print_depth_bound(x, json_path, t0):
    b = depth_bound(x)
    print(f"depth targets {DEPTH} m at L3 = " + ", ".join(f"{v:.4f}" for v in b["levels_m"]) + " m; lower-leg "
          f"vectors at most {b['max_length_m']} m")
    for k in ("relaxed", "physical", "relaxed_min_max", "physical_min_max"):
        r = b[k]
        print(f"  {k:16s}: best worst-case relative depth error {100 * r['worst_relative_error']:.1f} %, depths "
              + ", ".join(f"{v:.4f}" for v in r["depths_m"]) + " m")
    if json_path:
        Path(json_path).write_text(json.dumps(b, indent=1))
    print(f"[{time.time() - t0:.0f} s]")
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="score the file (the default; kept for old command lines)")
    ap.add_argument("--yaml", default=str(YAML_PATH), help="the horse-leg file to score")
    ap.add_argument("--depth-bound", action="store_true",
                    help="only print how close any lower leg can come to the paper's depths, given the angle "
                         "histories Table 2 imposes on the file's geometry (see depth_bound)")
    ap.add_argument("--json", help="also write the full report (or the bound) as JSON to this file")
    args = ap.parse_args(argv)
    t0 = time.time()
    x, br, defs, par, _ = read_yaml(args.yaml)
    BRANCHES.update(br)
    if args.depth_bound:
        return _print_depth_bound(x, args.json, t0)
    print("parallelogram exactness (m): " + ", ".join(f"{k} {v:+.1e}" for k, v in par.items()))
    rep = report(x, defs)
    print_report(rep)
    if args.json:
        rep2 = {k: v for k, v in rep.items() if not k.startswith("_")}
        Path(args.json).write_text(json.dumps(rep2, indent=1, default=float))
    print(f"[{time.time() - t0:.0f} s]")
    return 0


if __name__ == "__main__":
    sys.exit(main())
