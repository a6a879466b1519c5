"""Reconstruct the horse hind-limb linkage of the paper and write ``mechanisms/horse_leg.yaml``.

Run ``.venv/bin/python tools/reconstruct_horse_leg.py`` to refit and rewrite the YAML, or add
``--check`` to only score the YAML as shipped (lengths, offsets and branches read back from it).

What the script ASSUMES (the paper publishes no link lengths; docs/horse_leg_model.md has the why):

* Topology (14 moving bodies, 20 pairwise pins, mobility 3*14 - 2*20 = 2 before the drivers):
    crank O1-A; 3-bar coupler A-B; L3 = |B - O2| (distance driver, not a body);
    upper triangle B-C-O2: bars B-C and O2-C ("rocker", rigid with L3 at a fixed L3 length);
    5R loop O1-A-D-C-O2: bars A-D and D-C (D is driven by the crank and by the rocker);
    parallelogram 1 O2-F-E-C: tibia O2-F (carries I), F-E, E-C, and the rocker C-O2; F is placed
      by the tibia and the bar D-F;
    parallelogram 2 I-F-J-H: tibia side I-F, bar F-J, hoof side J-H, bar H-I; J is placed by the
      bar F-J and the bar C-J;
    hoof triangle J-H-G, toe G.
  Both parallelograms are exact (opposite sides equal), non-crossed, long sides O2-F / E-C and
  I-F / J-H. The Table 2 angles are: 3-bar beta = [O2,B]; 5-bar beta = [O2,C]; parallelogram
  interior angles at a vertex and its opposite vertex; foot alpha/beta = absolute directions of two
  hoof sides. Crank angle theta = omega t, omega = 2 rad/s, crank pin A on +x of O1 at t = 0.
* Each pin is solved dyad by dyad as a circle-circle intersection with a fixed branch sign, which
  is the whole position problem (the mechanism is a chain of dyads once the crank angle and L3 are
  given), vectorised over crank angles, L3 values and the optimiser's population.
* Mass model (only for the torque-sign check): uniform slender bars with a linear density per
  anatomical segment (DENSITY below); a triangle is the rigid union of its three bars.
  Crank torque by the energy method tau = d(T + V)/d(theta) (L3 is constant within a run, so the
  distance driver does no work).
* Gait metrics over one crank period T = pi s; stance when y_toe <= min y_toe + 2 % of the step
  height (the project default, the same rule for every run); depth = y_O2 - min y_toe.

What it MINIMISES (scipy.optimize.differential_evolution, fixed seed, then a Nelder-Mead polish):
  sum of squared residuals, each divided by its issue-4 tolerance (5 deg for Table 2 ranges,
  10 % for depths, 0.03 for duty factors), Table 2 weighted x4 and with a steep extra penalty outside
  +-5 deg, + penalties for: a dyad that fails to assemble or comes within ~12 deg of a singular
  (flat) configuration at any L3 in [min, max] (9 values) and any crank angle; the qualitative
  findings at the avg level (toe speed rising into touchdown and falling after it, |acceleration|
  peaking in the last quarter period before touchdown, crank torque positive in swing and negative
  in stance); step height and depth not increasing with L3; another joint dipping below the toe
  at stance. The duty factor in the objective is a smoothed one (sigmoid of the tolerance test);
  reports use the exact interpolated one.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import differential_evolution, minimize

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
ANGLE_CANDIDATES = {
    "parallelogram_1": [  # (alpha, beta) : interior angle at a vertex and at its opposite vertex
        (("C", "O2", "F"), ("F", "E", "C")), (("F", "O2", "C"), ("C", "E", "F")),
        (("O2", "F", "E"), ("E", "C", "O2")), (("E", "F", "O2"), ("O2", "C", "E")),
    ],
    "parallelogram_2": [
        (("I", "F", "J"), ("J", "H", "I")), (("J", "F", "I"), ("I", "H", "J")),
        (("F", "I", "H"), ("H", "J", "F")), (("H", "I", "F"), ("F", "J", "H")),
    ],
    "foot": [(a, b) for a in (("J", "H"), ("H", "J")) for b in (("J", "G"), ("G", "J"), ("H", "G"), ("G", "H"))],
}


def angle_series(pts, spec):
    P = {k: v for k, v in pts.items()}
    get = lambda n: P[n] if n in P else np.broadcast_to(O2 if n == "O2" else O1, P["A"].shape)  # noqa: E731
    if len(spec) == 2:
        return ang(get(spec[1]) - get(spec[0]))
    return ang3(get(spec[0]), get(spec[1]), get(spec[2]))


def table2_ranges(pts, levels_idx, defs):
    """{(loop, 'alpha'|'beta'): {level: (lo, hi) arrays (S,)}} for the given definitions."""
    out = {}
    specs = {
        ("three_bar", "beta"): ("O2", "B"),
        ("five_bar", "beta"): ("O2", "C"),
        ("parallelogram_1", "alpha"): defs["parallelogram_1"][0],
        ("parallelogram_1", "beta"): defs["parallelogram_1"][1],
        ("parallelogram_2", "alpha"): defs["parallelogram_2"][0],
        ("parallelogram_2", "beta"): defs["parallelogram_2"][1],
        ("foot", "alpha"): defs["foot"][0],
        ("foot", "beta"): defs["foot"][1],
    }
    for key, spec in specs.items():
        a = angle_series(pts, spec)
        out[key] = {lev: rng_deg(a[:, li]) for lev, li in levels_idx.items()}
    return out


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


def periodic_diff(f, dth):
    return (np.roll(f, -1, axis=-2 if f.ndim >= 2 and f.shape[-1] == 2 else -1)
            - np.roll(f, 1, axis=-2 if f.ndim >= 2 and f.shape[-1] == 2 else -1)) / (2 * dth)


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
        com = sum(mk[..., None] * mid for mk, mid in zip(ms, mids)) / m[..., None]
        J = sum(mk * Lk**2 / 12 + mk * np.sum((mid - com) ** 2, -1) for mk, Lk, mid in zip(ms, Ls, mids))
        phi = np.unwrap(ang(verts[1] - verts[0]), axis=-1)
        vc = d_theta(com, dth, axis=-2) * OMEGA
        wphi = d_theta(phi, dth, axis=-1) * OMEGA
        T = T + 0.5 * m * np.sum(vc**2, -1) + 0.5 * J * wphi**2
        V = V + m * GRAVITY * com[..., 1]
    return d_theta(T + V, dth, axis=-1)


# ---------------------------------------------------------------------------- evaluation
LEVELS = ("min", "avg", "max")


def l3_grid(g, n_dense):
    """(S, L) L3 values: min, avg, max, then n_dense interior points for the feasibility check."""
    lo, hi, av = g["L3min"], g["L3max"], g["L3avg"]
    cols = [lo, av, hi]
    for k in range(n_dense):
        f = (k + 0.5) / n_dense
        cols.append(lo + f * (hi - lo))
    return np.stack(cols, axis=-1)


def events(y, dth):
    """Touchdown index (start of the longest stance interval), stance mask; rows of y (..., N)."""
    ymin, ymax = y.min(-1, keepdims=True), y.max(-1, keepdims=True)
    stance = y <= ymin + TOL_PCT / 100.0 * (ymax - ymin)
    return stance


W = dict(t2=1.0, depth=1.0, duty=1.0, height=1.0, dip=1.0, qual=1.0)  # objective weights
ALL_DYADS = ("B", "C", "D", "F", "J")
ALL_LOOPS = ("parallelogram_1", "parallelogram_2", "foot")


def evaluate(x, branches, defs, n_theta=240, n_dense=6, detail=False, gait=True, dyads=ALL_DYADS,
             loops=ALL_LOOPS):
    """Cost per population member (S,) and, with detail, a dict of metrics for member 0."""
    x = np.atleast_2d(np.asarray(x, float).T).T if np.ndim(x) == 1 else np.asarray(x, float)
    if x.ndim == 1:
        x = x[:, None]
    S = x.shape[1]
    g = derived(x)
    theta = np.linspace(0, 2 * np.pi, n_theta, endpoint=False)
    dth = theta[1] - theta[0]
    L3 = l3_grid(g, n_dense)
    with np.errstate(all="ignore"):
        pts, margins, h2s = solve(x, theta, L3, branches)
    margin = np.minimum.reduce([margins[k] for k in dyads])
    h2min = np.minimum.reduce([h2s[k] for k in dyads])
    cost = np.zeros(S)
    # feasibility (all levels incl. dense)
    scale = (x[IDX["O2C"]] + x[IDX["AB"]])[:, None, None]
    bad = np.maximum(-h2min / scale**2, 0).max(axis=(1, 2))
    mg = np.nan_to_num(margin, nan=0.0).min(axis=(1, 2))
    cost += 1e4 * bad + 200.0 * np.maximum(0.2 - mg, 0) ** 2 * 100
    # parallelogram flatness margins
    q1 = np.sin(ang3(pts["C"], np.broadcast_to(O2, pts["C"].shape), pts["F"]))
    q2 = np.sin(ang3(pts["I"], pts["F"], pts["J"]))
    pm = np.abs(q1).min(axis=(1, 2))
    if "J" in dyads:
        pm = np.minimum(pm, np.abs(q2).min(axis=(1, 2)))
    cost += 2e4 * np.maximum(0.2 - np.nan_to_num(pm, nan=0.0), 0) ** 2
    # Table 2 (for loops with several candidate angle definitions, the best one per member)
    t2 = np.zeros(S)
    t2_out = {}
    fixed = {("three_bar", "beta"): ("O2", "B"), ("five_bar", "beta"): ("O2", "C")}
    pts3 = {k: v[:, :3] for k, v in pts.items()}
    for key, spec in fixed.items():
        c_, out_ = _t2_cost(angle_series(pts3, spec), TABLE2[key])
        t2 += c_
        t2_out[key] = out_
    chosen = {}
    for loop in loops:
        cands = ANGLE_CANDIDATES[loop] if defs is None else [defs[loop]]
        best, best_i, outs = None, None, []
        for i, (sa, sb) in enumerate(cands):
            ca, oa = _t2_cost(angle_series(pts3, sa), TABLE2[(loop, "alpha")])
            cb, ob = _t2_cost(angle_series(pts3, sb), TABLE2[(loop, "beta")])
            c_ = ca + cb
            outs.append((oa, ob))
            if best is None:
                best, best_i = c_, np.zeros(S, int)
            else:
                better = c_ < best
                best = np.where(better, c_, best)
                best_i = np.where(better, i, best_i)
        t2 += best
        chosen[loop] = best_i
        t2_out[(loop, "alpha")] = {lev: tuple(np.choose(best_i, [o[0][lev][j] for o in outs]) for j in (0, 1))
                                   for lev in TABLE2[(loop, "alpha")]}
        t2_out[(loop, "beta")] = {lev: tuple(np.choose(best_i, [o[1][lev][j] for o in outs]) for j in (0, 1))
                                  for lev in TABLE2[(loop, "beta")]}
    cost += W["t2"] * t2
    if not gait and not detail:
        return np.nan_to_num(cost, nan=1e9, posinf=1e9)
    # gait at the three levels
    y = pts["G"][..., 1][:, :3]  # (S, 3, N)
    depth = O2[1] - y.min(-1)
    height = y.max(-1) - y.min(-1)
    duty_s = duty_smooth(y)
    for k in range(3):
        e_d = np.nan_to_num((depth[:, k] - DEPTH[k]) / (0.1 * DEPTH[k]), nan=50.0)
        e_f = np.nan_to_num((duty_s[:, k] - DUTY[k]) / 0.03, nan=50.0)
        cost += W["depth"] * np.minimum(e_d**2, 2500) + W["duty"] * np.minimum(e_f**2, 2500)
    # monotone step height / depth (a qualitative finding: strictly increasing, by >= 2 mm a step)
    for arr in (height, depth):
        cost += W["height"] * 50.0 * (np.maximum(arr[:, 0] - arr[:, 1] + 0.002, 0)
                                      + np.maximum(arr[:, 1] - arr[:, 2] + 0.002, 0)) / 0.01
    # other joints must not dip below the toe at the stance instant
    ylow = y.min(-1)
    for n in ("H", "J", "I", "F", "E", "D", "C"):
        dip = np.maximum(ylow + 0.005 - pts[n][..., 1][:, :3].min(-1), 0).sum(-1)
        cost += W["dip"] * 1e3 * np.nan_to_num(dip, nan=1.0)
    # qualitative at avg
    qual = qualitative(pts, dth, lev=1)
    cost += W["qual"] * 30.0 * qual["penalty"]
    cost = np.nan_to_num(cost, nan=1e9, posinf=1e9)
    if not detail:
        return cost
    return cost, dict(chosen=chosen, pts=pts, theta=theta, L3=L3, depth=depth, height=height, duty_s=duty_s,
                      duty=duty_exact(y), t2=t2_out, margin=mg, qual=qual, g=g)


def _t2_cost(a, targets):
    """Cost of an angle series (S, L, N) against {level: (lo, hi)}; returns (cost (S,), ranges)."""
    lv = {"min": 0, "avg": 1, "max": 2}
    c = 0.0
    out = {}
    for lev, (tlo, thi) in targets.items():
        lo, hi = rng_deg(a[:, lv[lev]])
        out[lev] = (lo, hi)
        for val, tgt in ((lo, tlo), (hi, thi)):
            e = np.nan_to_num((val - tgt) / 5.0, nan=20.0)
            e = np.minimum(np.abs(e), 20.0)
            c = c + 4.0 * e**2 + 50.0 * np.maximum(e - 0.9, 0) ** 2
    return c, out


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


# ------------------------------------------------------------------------------------ fitting
BRANCHES_UPPER = dict(B=-1, C=+1)  # B left of O2 ... fixed by Table 2's beta_1 / beta_3 (see docs)
STAGE1 = ["r", "AB", "L3min", "L3max", "O2C", "BC"]


def fit_stage1():
    """The 3-bar (crank, coupler, L3 min/max) and the upper triangle (B-C, O2-C) alone fix the
    Table 2 rows beta_1 = [O2,B] and beta_3 = [O2,C]; fit them first (least squares, degrees)."""
    from scipy.optimize import least_squares

    theta = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    base = np.array([0.5 * (lo + hi) for lo, hi in BOUNDS])
    ii = [IDX[n] for n in STAGE1]
    br = dict(BRANCHES_UPPER, D=1, F=1, J=1)

    def resid(z):
        x = base.copy()
        x[ii] = z
        g = derived(x[:, None])
        L3 = np.stack([g["L3min"], g["L3max"]], -1)
        with np.errstate(all="ignore"):
            pts, _, h2 = solve(x[:, None], theta, L3, br)
        out = []
        for key, spec in ((("three_bar", "beta"), ("O2", "B")), (("five_bar", "beta"), ("O2", "C"))):
            a = angle_series(pts, spec)
            for li, lev in enumerate(("min", "max")):
                lo, hi = rng_deg(a[:, li])
                out += [lo[0] - TABLE2[key][lev][0], hi[0] - TABLE2[key][lev][1]]
        return np.nan_to_num(np.array(out), nan=100.0)

    z0 = np.array([0.0246, 0.1627, 0.095, 0.165, 0.12, 0.115])
    lb = [BOUNDS[i][0] for i in ii]
    ub = [BOUNDS[i][1] for i in ii]
    sol = least_squares(resid, z0, bounds=(lb, ub), x_scale=0.01)
    return dict(zip(STAGE1, sol.x)), resid(sol.x)


def make_objective(fixed, branches, defs, free, **kw):
    base = np.array([0.5 * (lo + hi) for lo, hi in BOUNDS])
    for n, v in fixed.items():
        base[IDX[n]] = v
    fi = [IDX[n] for n in free]

    def full(Z):
        Z = np.asarray(Z, float)
        if Z.ndim == 1:
            Z = Z[:, None]
        X = np.repeat(base[:, None], Z.shape[1], axis=1)
        X[fi] = Z
        return X

    def f(Z):
        c = evaluate(full(Z), branches, defs, **kw)
        return c if np.ndim(Z) > 1 else float(c[0])

    return f, full


BRANCHES = dict(BRANCHES_UPPER, D=+1, F=-1, J=-1)  # D, F, J: the best of the 8 combinations (docs)
STAGE2 = ["AD", "CD", "tib_ratio", "DF"]
STAGE3 = ["iu", "iv", "fj_ratio", "CJ", "gu", "gv", "avg_frac"]


def _de(f, names, seed, maxiter, popsize, init="sobol"):
    bounds = [BOUNDS[IDX[n]] for n in names]
    return differential_evolution(f, bounds, vectorized=True, updating="deferred", seed=seed, maxiter=maxiter,
                                  popsize=popsize, tol=0, polish=False, init=init)


def fit(log=print, quick=False):
    """The whole deterministic fit; returns (x, defs)."""
    t0 = time.time()
    k = 0.5 if quick else 1.0
    fx, res = fit_stage1()
    log(f"stage 1 (3-bar + upper triangle, least squares): max |beta_1/beta_3 error| = {np.abs(res).max():.2f} deg"
        f"  [{time.time() - t0:.0f} s]")
    # stage 2: the 5R loop and the tibia drive, against the parallelogram-1 rows of Table 2
    f2, full2 = make_objective(fx, BRANCHES, None, STAGE2, n_theta=120, n_dense=3, gait=False,
                               dyads=("B", "C", "D", "F"), loops=("parallelogram_1",))
    r2 = _de(f2, STAGE2, seed=1, maxiter=int(100 * k), popsize=25)
    fx2 = dict(fx, **dict(zip(STAGE2, r2.x)))
    log(f"stage 2 (5R + tibia drive, DE): cost {r2.fun:.3f}  [{time.time() - t0:.0f} s]")
    # stage 3: parallelogram 2, hoof, toe and the avg level, full objective
    f3, full3 = make_objective(fx2, BRANCHES, None, STAGE3, n_theta=180, n_dense=3)
    r3 = _de(f3, STAGE3, seed=2, maxiter=int(150 * k), popsize=20)
    log(f"stage 3 (parallelogram 2 + hoof + toe, DE): cost {r3.fun:.3f}  [{time.time() - t0:.0f} s]")
    # stage 4: everything but stage 1 together, started around stage 2 + 3
    free = STAGE2 + STAGE3
    x0 = np.array([fx2[n] for n in STAGE2] + list(r3.x))
    lb = np.array([BOUNDS[IDX[n]][0] for n in free])
    ub = np.array([BOUNDS[IDX[n]][1] for n in free])
    rng = np.random.default_rng(3)
    npop = 15 * len(free)
    init = np.clip(x0 + rng.normal(0, 0.03, (npop, len(free))) * (ub - lb), lb, ub)
    init[0] = x0
    f4, full4 = make_objective(fx, BRANCHES, None, free, n_theta=180, n_dense=3)
    r4 = _de(f4, free, seed=4, maxiter=int(200 * k), popsize=15, init=init)
    log(f"stage 4 (all but stage 1, DE): cost {r4.fun:.3f}  [{time.time() - t0:.0f} s]")
    # polish on a finer grid
    f5, full5 = make_objective(fx, BRANCHES, None, free, n_theta=360, n_dense=6)
    r5 = minimize(lambda z: f5(np.clip(z, lb, ub)), r4.x, method="Nelder-Mead",
                  options=dict(maxiter=int(3000 * k), xatol=1e-7, fatol=1e-6, adaptive=True))
    z = np.clip(r5.x, lb, ub)
    log(f"polish (Nelder-Mead, 360 crank angles): cost {f5(z):.3f}  [{time.time() - t0:.0f} s]")
    x = full5(z)[:, 0]
    _, d = evaluate(x[:, None], BRANCHES, None, n_theta=360, n_dense=6, detail=True)
    defs = {loop: ANGLE_CANDIDATES[loop][int(d["chosen"][loop][0])] for loop in ALL_LOOPS}
    return x, defs
