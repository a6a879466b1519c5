"""Design the leg-shaped horse hind-limb reconstruction, ``mechanisms/horse_leg_gait.yaml``.

    .venv/bin/python tools/design_horse_leg_gait.py                  # the product's numbers for the shipped file
    .venv/bin/python tools/design_horse_leg_gait.py --figures DIR    # also the doc's figures (horseleg plot)
    nice -n 19 .venv/bin/python tools/design_horse_leg_gait.py --search   # rerun the global search (one core)

The topology is Jansen's linkage with the paper's distance driver L3 in place of his bar b (fixed
pivot to the upper triangle), the crank at the hip O1 and his fixed pivot at the stifle O2, plus the
hind limb's reciprocal apparatus and hoof (docs/horse_leg_gait.md):

    A = O1 + r (cos t, sin t)                 crank pin
    B = dyad(A, |AB|; O2, L3)                 pelvis end of L3 (Jansen's upper joint)
    C = dyad(B, |BC|; O2, |O2C|)              femur lever apex (Jansen's top apex)
    F = dyad(A, |AF|; O2, |O2F|)              hock (Jansen's lower joint): hamstring A-F, tibia O2-F
    E = F + (C - O2)                          parallelogram 1 (exact): tendon C-E parallel to the tibia
    J = rigid on the cannon F-E-J             fetlock (Jansen's foot)
    I = rigid on the tibia O2-F-I             origin of the flexor cord
    H = dyad(J, |JH|; I, |IH|)                pastern end: four-bar I-F-J-H
    D = dyad(E, |ED|; H, |HD|)                hoof heel: digital extensor cord E-D, four-bar E-J-H-D
    G = rigid on the hoof H-D-G               toe

Priorities, in this order: (1) the look of a hind limb, as HARD constraints at every crank angle and
every L3 of a grid over [min, max] (`violations`); (2) the paper's gait findings and a real stride
(`soft_cost`), with the product's own definitions of the findings (docs/targets.md); (3) Table 2, at
a small weight. A member that breaks a hard constraint costs 1e6 + 1e3 * violation, so it never
beats a feasible one. The circle-circle intersection, angle helpers, duty factor and the energy
method torque tau = d(T + V)/d(theta) are imported from tools/reconstruct_horse_leg.py.

The search is scipy's differential evolution, seeded, vectorised, serial: one screen per branch of
the moving dyads H and D, then a refinement of the best (`SEARCH_STEPS`). The final polish is the
product's own `horseleg fit` with mechanisms/targets/horse_leg_gait.targets.yaml. With no option the
script runs the product (horseleg sweep --l3 min,avg,max --analysis inverse, summary --json) on the
YAML and prints the numbers of the doc.
"""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("_reconstruct_horse_leg", ROOT / "tools" / "reconstruct_horse_leg.py")
R = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(R)

O1, O2 = R.O1, R.O2
OMEGA, PERIOD, TOL_PCT = R.OMEGA, R.PERIOD, R.TOL_PCT
DEPTH, DUTY, LEVELS = R.DEPTH, R.DUTY, R.LEVELS
cci, ang, ang3, perp = R.cci, R.ang, R.ang3, R.perp

# name, low, high (m unless marked). (ju, jv): J - F in the frame of F->E (unit), m; (iu, iv): I - O2
# in the frame of O2->F; (gu, gv): G - H in the frame of H->D.
PARAMS = [
    ("r", 0.02, 0.07), ("AB", 0.08, 0.35), ("L3min", 0.06, 0.20), ("dL3", 0.02, 0.12), ("avg_frac", 0.3, 0.7),
    ("BC", 0.04, 0.30), ("O2C", 0.04, 0.14), ("ku", -0.5, 1.2), ("kv", -0.6, 0.6), ("AF", 0.10, 0.45),
    ("O2F", 0.06, 0.30),
    ("ju", -0.20, 0.20), ("jv", 0.10, 0.35), ("iu", 0.0, 0.30), ("iv", -0.10, 0.10),
    ("JH", 0.02, 0.12), ("IH", 0.05, 0.45), ("ED", 0.05, 0.45), ("HD", 0.02, 0.10),
    ("gu", -0.15, 0.15), ("gv", -0.15, 0.15),
]
PNAMES = [p[0] for p in PARAMS]
BOUNDS = [(lo, hi) for _, lo, hi in PARAMS]
# assembly branch of each moving dyad: +1 = the new point left of P1->P2
BRANCHES = dict(B=-1, C=-1, F=+1, H=+1, D=+1)
DYADS = ("B", "C", "F", "H", "D")
POINTS = ("O1", "O2", "A", "B", "C", "D", "E", "F", "G", "H", "I", "J", "K")

# body name, kind, points, segment (mass model). YAML order.
BODIES = [
    ("crank", "bar", ("O1", "A"), "drive"),
    ("coupler", "bar", ("A", "B"), "drive"),  # Jansen's j
    ("link_BC", "bar", ("B", "C"), "thigh"),  # Jansen's e
    ("femur_lever", "bar", ("O2", "C"), "thigh"),  # Jansen's d
    ("hamstring", "bar", ("A", "F"), "thigh"),  # Jansen's k
    ("tibia", "triangle", ("O2", "F", "I"), "shank"),  # Jansen's c, with the cord's origin I
    ("tendon_CE", "bar", ("C", "E"), "tendon"),  # Jansen's f: peroneus tertius
    ("cannon", "triangle", ("F", "E", "J"), "cannon"),  # Jansen's lower triangle
    ("cord_IH", "bar", ("I", "H"), "tendon"),
    ("pastern", "bar", ("J", "H"), "hoof"),
    ("cord_ED", "bar", ("E", "D"), "tendon"),
    ("hoof_HD", "bar", ("H", "D"), "hoof"),
    ("hoof_DG", "bar", ("D", "G"), "hoof"),
    ("hoof_GH", "bar", ("G", "H"), "hoof"),
]


def derived(x):
    g = {n: x[i] for i, n in enumerate(PNAMES)}
    g["L3max"] = g["L3min"] + g["dL3"]
    g["L3avg"] = g["L3min"] + g["avg_frac"] * g["dL3"]
    return g


def l3_grid(g, n_dense):
    cols = [g["L3min"], g["L3avg"], g["L3max"]]
    cols += [g["L3min"] + (k + 0.5) / n_dense * g["dL3"] for k in range(n_dense)]
    return np.stack(cols, -1)


def _frame(P, Q):
    e = Q - P
    e = e / np.linalg.norm(e, axis=-1, keepdims=True)
    return e, perp(e)


def solve(x, theta, L3, branches=BRANCHES):
    """Every point, (S, L, N, 2), for parameters x (n, S), crank angles theta (N,), L3 values (S, L).
    Also the dyads' h^2 (< 0: no assembly) and sin of the angle at their new point."""
    g = derived(np.asarray(x, float))
    S, L = L3.shape
    shape = (S, L, theta.size)

    def v(name):
        return np.broadcast_to(np.asarray(g[name], float)[:, None, None], shape)

    def c(name):
        return v(name)[..., None]

    o1 = np.broadcast_to(O1, shape + (2,))
    o2 = np.broadcast_to(O2, shape + (2,))
    P, h2, mg = {"O1": o1, "O2": o2}, {}, {}
    P["A"] = np.stack([v("r") * np.cos(theta), v("r") * np.sin(theta)], -1)
    L3b = np.broadcast_to(L3[:, :, None], shape)
    P["B"], h2["B"], mg["B"] = cci(P["A"], v("AB"), o2, L3b, branches["B"])
    P["C"], h2["C"], mg["C"] = cci(P["B"], v("BC"), o2, v("O2C"), branches["C"])
    e, n = _frame(P["A"], P["B"])
    ab = np.linalg.norm(P["B"] - P["A"], axis=-1, keepdims=True)
    P["K"] = P["A"] + c("ku") * ab * e + c("kv") * ab * n
    P["F"], h2["F"], mg["F"] = cci(P["K"], v("AF"), o2, v("O2F"), branches["F"])
    P["E"] = P["F"] + (P["C"] - o2)
    e, n = _frame(P["F"], P["E"])
    P["J"] = P["F"] + c("ju") * e + c("jv") * n
    e, n = _frame(o2, P["F"])
    P["I"] = o2 + c("iu") * e + c("iv") * n
    P["H"], h2["H"], mg["H"] = cci(P["J"], v("JH"), P["I"], v("IH"), branches["H"])
    P["D"], h2["D"], mg["D"] = cci(P["E"], v("ED"), P["H"], v("HD"), branches["D"])
    e, n = _frame(P["H"], P["D"])
    P["G"] = P["H"] + c("gu") * e + c("gv") * n
    return P, h2, mg


# ------------------------------------------------------------------------------ constraints
SIN_MIN = 0.25  # moving dyads stay >= asin(0.25) = 14.5 deg from flat
TOP_Y = 0.05  # m: no joint above this (nothing far above the hip O1 = (0, 0))
MARGIN = dict(hock=0.02, fetlock=0.03, toe=0.01, ground=0.01, hoof=0.02)
CANNON_MAX_DEG, CANNON_STANCE_DEG = 60.0, 45.0
DEPTH_GAIN_MIN = 0.03  # m: the least growth of the depth below O2 from min to max L3 (hard)


def hinge(v):
    return np.maximum(np.nan_to_num(v, nan=1.0), 0.0)


def stance_mask(y):
    ymin, ymax = y.min(-1, keepdims=True), y.max(-1, keepdims=True)
    return y <= ymin + TOL_PCT / 100.0 * (ymax - ymin)


def violations(P, h2, mg, dth):
    """Hard constraints, each a non-negative array (S,), zero when met, over every crank angle and
    every L3 of the grid."""
    ax = (1, 2)
    v = {}
    v["assembly"] = sum(hinge(-h2[k] / 0.01).max(ax) for k in DYADS) * 100
    v["dyad_margin"] = sum(hinge(SIN_MIN - np.nan_to_num(mg[k], nan=0.0)).max(ax) for k in DYADS)
    # the parallelogram O2-F-E-C and the L3 triangle B-C-O2 stay off flat
    v["parallelogram"] = hinge(SIN_MIN - np.abs(np.sin(ang3(P["C"], P["O2"], P["F"])))).max(ax)
    y = {k: p[..., 1] for k, p in P.items()}
    x = {k: p[..., 0] for k, p in P.items()}
    m = MARGIN
    # a hind limb, top to bottom: hip linkage, stifle, hock, fetlock, hoof, toe
    v["top"] = sum(hinge(y[n] - TOP_Y).max(ax) for n in POINTS)
    v["order"] = (hinge(y["F"] - (O2[1] - m["hock"])).max(ax) + hinge(y["J"] - (y["F"] - m["fetlock"])).max(ax)
                  + hinge(y["G"] - (y["J"] - m["toe"])).max(ax) + hinge(O2[0] - x["F"]).max(ax)
                  + hinge(y["E"] - O2[1]).max(ax) + hinge(y["I"] - O2[1]).max(ax)
                  + sum(hinge(y[n] - (y["F"] - m["hoof"])).max(ax) for n in ("H", "D")))
    ylow = y["G"].min(-1, keepdims=True)
    v["ground"] = sum(hinge(ylow + m["ground"] - y[n]).max(ax) for n in POINTS if n != "G")
    cj = P["J"] - P["F"]
    cos_c = -cj[..., 1] / np.linalg.norm(cj, axis=-1)
    v["cannon"] = hinge(math.cos(math.radians(CANNON_MAX_DEG)) - cos_c).max(ax)
    st = stance_mask(y["G"])
    n = np.maximum(st.sum(-1), 1)
    vx = R.d_theta(x["G"], dth, axis=-1)
    v["stance_backward"] = hinge((np.where(st, vx <= 0, False).sum(-1) / n) - 0.05).max(-1)
    v["cannon_stance"] = hinge(np.where(st, math.cos(math.radians(CANNON_STANCE_DEG)) - cos_c, -1)).max(ax)
    v["toe_forward"] = hinge(np.where(st, x["G"] - x["J"] + 0.005, -1)).max(ax)
    # the paper's first gait finding, held as a requirement: the depth below O2 grows with L3 at every
    # step of the grid (min, the interior values, max) and by DEPTH_GAIN_MIN from min to max
    depth = O2[1] - ylow[..., 0]
    by_l3 = np.concatenate([depth[:, :1], depth[:, 3:], depth[:, 2:3]], 1)
    v["depth_growth"] = (hinge(DEPTH_GAIN_MIN - (depth[:, 2] - depth[:, 0]))
                         + hinge(-np.diff(by_l3, axis=1)).sum(-1)) * 10
    return v, st


# ------------------------------------------------------------------------------------- gait
def main_stance(st):
    """Touchdown and lift-off sample of the longest stance run of each row (circular), and its
    length; rows of st (..., N)."""
    N = st.shape[-1]
    # run length ending at each sample, over two periods (circular)
    s2 = np.concatenate([st, st], -1).astype(np.int32)
    run = np.zeros_like(s2)
    acc = np.zeros(s2.shape[:-1], np.int32)
    for k in range(2 * N):
        acc = (acc + 1) * s2[..., k]
        run[..., k] = acc
    run = np.minimum(run, N)
    end = np.argmax(run, -1)
    length = np.take_along_axis(run, end[..., None], -1)[..., 0]
    td = (end - length + 1) % N
    return td, (end % N), length


def findings(P, st, dth, lev):
    """The paper's findings at one level, with the product's definitions (docs/targets.md), for
    every member: speed rise over the last 20 % of the swing and drop over the first 20 % of the
    stance (m/s^2), the |a| peak relative to touchdown (s), the crank torque means in stance and
    swing (N m, energy method)."""
    G = P["G"][:, lev]
    N = G.shape[-2]
    dt = dth / OMEGA
    vel = R.d_theta(G, dth, axis=-2) * OMEGA
    acc = R.d_theta(vel, dth, axis=-2) * OMEGA
    sp = np.linalg.norm(vel, axis=-1)
    ac = np.linalg.norm(acc, axis=-1)
    s = st[:, lev]
    td, _, n_st = main_stance(s)
    n_sw = N - n_st
    S = G.shape[0]
    ix = np.arange(S)
    k_sw = np.maximum(np.rint(0.2 * n_sw).astype(int), 1)
    k_st = np.maximum(np.rint(0.2 * n_st).astype(int), 1)
    rise = (sp[ix, td] - sp[ix, (td - k_sw) % N]) / (k_sw * dt)
    drop = (sp[ix, td] - sp[ix, (td + k_st) % N]) / (k_st * dt)
    kmax = np.argmax(ac, -1)
    rel = ((kmax - td + N // 2) % N - N // 2) * dt  # nearest touchdown, in [-T/2, T/2)
    one = {k: q[:, lev:lev + 1] for k, q in P.items() if k not in ("O1", "O2")}
    tau = R.energy_torque(one, dth)[:, 0]
    n_s = np.maximum(s.sum(-1), 1)
    n_w = np.maximum((~s).sum(-1), 1)
    tau_st = np.where(s, tau, 0).sum(-1) / n_s
    tau_sw = np.where(~s, tau, 0).sum(-1) / n_w
    return dict(rise=rise, drop=drop, acc_rel=rel, tau_st=tau_st, tau_sw=tau_sw, tau_scale=np.abs(tau).max(-1),
                speed_mean=sp.mean(-1), td=td, n_st=n_st)


W = dict(depth=1.0, duty=3.0, mono=1.0, find=1.0, single=1.0, t2=0.002, stride=1.0, lift=1.0, gain=1.0)
STRIDE_MIN, LIFT_MIN = 0.15, 0.04  # m: a real walking loop
DEPTH_TOL = 0.03  # m
DEPTH_GAIN = 0.08  # m, min to max: the depth must grow (the paper's grows by 0.208 m)


def soft_cost(P, st, dth, w=W):
    """Priority 2 (gait findings and a real stride) and 3 (Table 2), squared residuals in tolerance units."""
    y = P["G"][..., 1]
    depth = O2[1] - y.min(-1)
    duty = R.duty_smooth(y)
    parts = {}
    parts["depth"] = sum(((depth[:, k] - DEPTH[k]) / DEPTH_TOL) ** 2 for k in range(3))
    parts["duty"] = sum(((duty[:, k] - DUTY[k]) / 0.03) ** 2 for k in range(3))
    order = lambda a: np.concatenate([a[:, :1], a[:, 3:], a[:, 2:3]], 1)  # noqa: E731  (by L3)
    parts["mono"] = ((hinge(-np.diff(order(depth), axis=1) + 0.005).sum(-1) / 0.01) ** 2
                     + (hinge(-np.diff(order(duty), axis=1) + 0.005).sum(-1) / 0.01) ** 2)
    edges = (st != np.roll(st, 1, axis=-1)).sum(-1)
    parts["single"] = hinge(edges[:, :3] - 2).sum(-1) * 2.0
    stride = np.ptp(P["G"][..., 0], axis=-1)[:, :3]
    lift = np.ptp(y, axis=-1)[:, :3]
    parts["stride"] = ((hinge(STRIDE_MIN - stride) / 0.02) ** 2).sum(-1)
    parts["lift"] = ((hinge(LIFT_MIN - lift) / 0.01) ** 2).sum(-1)
    parts["gain"] = (hinge(DEPTH_GAIN - (depth[:, 2] - depth[:, 0])) / 0.02) ** 2
    fp = 0.0
    find = {}
    for k in range(3):
        q = findings(P, st, dth, k)
        find[k] = q
        wk = 2.0 if k == 1 else 1.0
        a_ref = q["speed_mean"] / PERIOD + 1e-9  # m/s^2: a speed change of the mean speed per period
        tsc = q["tau_scale"] + 1e-12
        fp = fp + wk * (hinge(0.5 - q["rise"] / a_ref) ** 2 + hinge(0.5 - q["drop"] / a_ref) ** 2
                        + (hinge(q["acc_rel"] / PERIOD + 0.01) / 0.05) ** 2
                        + (hinge(-q["acc_rel"] / PERIOD - 0.25) / 0.05) ** 2
                        + (hinge(q["tau_st"] / tsc + 0.05) / 0.1) ** 2 + (hinge(-q["tau_sw"] / tsc + 0.05) / 0.1) ** 2)
    parts["find"] = fp
    parts["t2"] = table2_cost(P)
    soft = sum(w.get(k, 0.0) * parts[k]
               for k in ("depth", "duty", "mono", "find", "single", "t2", "stride", "lift", "gain"))
    parts["_depth"], parts["_duty"], parts["_find"] = depth, duty, find
    parts["_stride"], parts["_lift"] = stride, lift
    return soft, parts


# Table 2 read on this topology, as the search scores it: the three-bar and five-bar outputs as in the
# paper; parallelogram 1 at F and C; parallelogram 2 at F and H; the foot as the pastern J->H against
# the hoof G->H. (The file's `loops` read the parallelograms' interior angles, 360 deg minus these two;
# the search keeps its own reading so that --search reproduces the shipped file.)
T2_DEFS = {
    ("three_bar", "beta"): ("O2", "B"),
    ("five_bar", "beta"): ("O2", "C"),
    ("parallelogram_1", "alpha"): ("E", "F", "O2"),
    ("parallelogram_1", "beta"): ("O2", "C", "E"),
    ("parallelogram_2", "alpha"): ("J", "F", "I"),
    ("parallelogram_2", "beta"): ("I", "H", "J"),
    ("foot", "alpha"): ("J", "H"),
    ("foot", "beta"): ("G", "H"),
}


def table2_cost(P):
    """Sum of (range-end error / 5 deg)^2 over Table 2, each capped at 20^2."""
    P3 = {k: q[:, :3] for k, q in P.items()}
    lv = {"min": 0, "avg": 1, "max": 2}
    c = 0.0
    for key, spec in T2_DEFS.items():
        a = R.angle_series(P3, spec)
        for lev, tgt in R.TABLE2[key].items():
            lo, hi = R.rng_deg(a[:, lv[lev]])
            for val, t in ((lo, tgt[0]), (hi, tgt[1])):
                c = c + np.minimum(np.nan_to_num((val - t) / 5.0, nan=20.0) ** 2, 400.0)
    return c


def evaluate(x, n_theta=72, n_dense=3, detail=False, w=W, branches=BRANCHES, penalty=None):
    """Cost per member: 1e6 + 1e3 * violation when a hard constraint fails, else the soft cost.
    With `penalty`, soft cost + penalty * violation instead (an exploratory stage: it ranks a nearly
    feasible design with a good gait above a feasible one with a bad gait)."""
    x = np.asarray(x, float)
    if x.ndim == 1:
        x = x[:, None]
    R.BODIES[:] = BODIES  # this module's private copy of the fitting script: energy_torque reads it
    g = derived(x)
    theta = np.linspace(0, 2 * np.pi, n_theta, endpoint=False)
    dth = theta[1] - theta[0]
    L3 = l3_grid(g, n_dense)
    with np.errstate(all="ignore"):
        P, h2, mg = solve(x, theta, L3, branches)
        v, st = violations(P, h2, mg, dth)
        viol = sum(v.values())
        soft, parts = soft_cost(P, st, dth, w)
    if penalty is not None:
        cost = np.minimum(soft, 9e5) + penalty * viol
    else:
        cost = np.where(viol > 0, 1e6 + 1e3 * viol, np.minimum(soft, 9e5))
    cost = np.nan_to_num(cost, nan=1e9, posinf=1e9)
    if not detail:
        return cost
    return cost, dict(P=P, v=v, viol=viol, soft=soft, parts=parts, theta=theta, L3=L3, g=g, stance=st)


def search(seed=0, maxiter=200, popsize=15, n_theta=72, w=W, x0=None, spread=0.05, branches=BRANCHES, log=print,
           penalty=None, bounds=None):
    from scipy.optimize import differential_evolution

    bounds = BOUNDS if bounds is None else bounds
    lo = np.array([b[0] for b in bounds])
    hi = np.array([b[1] for b in bounds])
    init = "sobol"
    if x0 is not None:
        rng = np.random.default_rng(seed)
        npop = popsize * len(lo)
        init = np.clip(x0 + rng.normal(0, spread, (npop, len(lo))) * (hi - lo), lo, hi)
        init[0] = x0
    hist = []

    def f(Z):
        return evaluate(Z, n_theta=n_theta, w=w, branches=branches, penalty=penalty)

    def cb(xk, convergence=None):
        hist.append(float(f(xk[:, None])[0]))
        if len(hist) % 25 == 0:
            log(f"  gen {len(hist)}: best {hist[-1]:.3f}")

    res = differential_evolution(f, bounds, vectorized=True, updating="deferred", seed=seed, maxiter=maxiter,
                                 popsize=popsize, tol=0, polish=False, init=init, callback=cb)
    return res.x, float(res.fun)


# ------------------------------------------------------------------------------------- YAML out
YAML_PATH = ROOT / "mechanisms" / "horse_leg_gait.yaml"
POINT_NOTES = {
    "O1": "hip: crank axle (ground)", "O2": "stifle (ground; paper: (-0.12, -0.15) m)", "A": "crank pin",
    "B": "pelvis end of L3 (Jansen's upper joint)", "C": "apex of the femur lever (Jansen's top apex)",
    "D": "heel of the hoof: end of the digital extensor cord E-D", "E": "front of the hock on the cannon",
    "F": "hock (Jansen's lower joint)", "G": "toe (end effector)", "H": "coffin end of the pastern",
    "I": "origin of the flexor cord I-H on the tibia", "J": "fetlock (Jansen's foot)",
    "K": "hamstring origin on the coupler triangle A-B-K",
}
DENSITY = R.DENSITY  # kg/m per segment, the Table-2-faithful file's


def _f(v):
    return f"{float(v):.12g}"


def reference_pose(x, branches=BRANCHES):
    """Every point at crank angle 0 and L3 = avg, for one parameter vector."""
    x = np.asarray(x, float)[:, None]
    g = derived(x)
    P, _, _ = solve(x, np.array([0.0]), np.array([[float(g["L3avg"][0])]]), branches)
    return {k: np.asarray(v)[0, 0, 0] if v.ndim == 4 else np.asarray(v) for k, v in P.items()}, \
        {k: float(np.ravel(v)[0]) for k, v in g.items()}


def bodies_of(x):
    """The body list, with the coupler a triangle A-B-K when the hamstring does not start at A."""
    g = derived(np.asarray(x, float)[:, None])
    if math.hypot(float(g["ku"][0]), float(g["kv"][0])) < 1e-9:
        return [(n, k, ("A", "F") if n == "hamstring" else p, s) for n, k, p, s in BODIES]
    return [(n, "triangle", ("A", "B", "K"), s) if n == "coupler" else (n, k, ("K", "F") if n == "hamstring" else p, s)
            for n, k, p, s in BODIES]


def joints_of(bodies):
    """Revolute joints: every point shared by two or more bodies (the ground carries O1 and O2)."""
    on = {}
    for name, _kind, names, _seg in bodies:
        for n in names:
            on.setdefault(n, []).append(name)
    out = {n: ["ground"] + on[n] for n in ("O1", "O2")}
    for n in POINTS:
        if n not in out and len(on.get(n, ())) >= 2:
            out[n] = on[n]
    return out


LOOPS = (
    "loops:  # [P, Q] = ccw angle of P->Q from +x, [P, Q, R] = angle at Q from Q->P to Q->R",
    "  three_bar: {joints: [O1, A, B, O2], input: [O1, A], output: [O2, B]}  # B-O2 is the L3 driver",
    "  parallelogram_1: {joints: [O2, F, E, C], input: [O2, F, E], output: [E, C, O2]}"
    "  # exact: tendon C-E parallel to the tibia O2-F; interior angles at F and C",
    "  five_bar: {joints: [O1, A, B, C, O2], input: [O1, A], output: [O2, C]}"
    "  # the paper's O1-A-D-C-O2 runs through B here",
    "  parallelogram_2: {joints: [I, F, J, H], input: [I, F, J], output: [J, H, I]}"
    "  # a four-bar (flexor cord I-H); interior angles at F and H",
    "  foot: {joints: [J, H, G], input: [J, H], output: [G, H]}  # pastern J-H against the hoof H-G (not rigid)",
)
EXPECT = (  # checked by `horseleg check mechanisms/` (tests/test_check_mechanisms.py): the findings this file claims
    "",
    "# What this file gives, checked by `horseleg check mechanisms/horse_leg_gait.yaml` (docs/horse_leg_gait.md):",
    "# a whole crank cycle at every level, a walking loop, the depth and the duty factor growing with L3 (as",
    "# bounds either side of the avg level's value), the toe slowing after touchdown, and the crank torque's",
    "# signs at avg and max. Metric values in SI units, over the last crank period of each run.",
    "expect:",
    "  targets:",
    *[f"    - {{name: turns fully at {lv}, status: ok, drivers: {{L3: {lv}}}}}" for lv in LEVELS],
    *[f"    - {{name: step height >= 4 cm at {lv}, metric: step_height, drivers: {{L3: {lv}}}, min: 0.04}}"
      for lv in LEVELS],
    "    - {name: stride >= 15 cm at max, metric: stride_length, drivers: {L3: max}, min: 0.15}",
    "    - {name: depth below O2 under 0.31 m at min, metric: depth_below_pivot, drivers: {L3: min}, max: 0.31}",
    "    - {name: depth below O2 over 0.33 m at max, metric: depth_below_pivot, drivers: {L3: max}, min: 0.33}",
    "    - {name: duty factor under 0.09 at min, metric: duty_factor, drivers: {L3: min}, max: 0.09}",
    "    - {name: duty factor over 0.14 at max, metric: duty_factor, drivers: {L3: max}, min: 0.14}",
    *[f"    - {{name: toe slows after touchdown at {lv}, metric: speed_drop_after_touchdown, drivers: {{L3: {lv}}}, "
      "min: 0, scale: 0.02}" for lv in LEVELS],
    *[f"    - {{name: crank torque negative in stance at {lv}, metric: drivers.crank.effort_mean_stance, "
      f"drivers: {{L3: {lv}}}, max: 0, scale: 0.005}}" for lv in ("avg", "max")],
    *[f"    - {{name: crank torque positive in swing at {lv}, metric: drivers.crank.effort_mean_swing, "
      f"drivers: {{L3: {lv}}}, min: 0, scale: 0.001}}" for lv in ("avg", "max")],
)
TABLE1 = (
    "analysis:  # the paper's Table 1; `--analysis dynamic` runs the paper's Baumgarte-Euler method",
    "  type: inverse  # exact kinematics plus the crank torque and joint reactions (the paper's Eq. 12-13)",
    "  t_end: 4.0",
    "  dt: 0.001",
    "  integrator: euler",
    "  baumgarte: {alpha: 15.0}  # beta defaults to sqrt(2 alpha)",
    "",
    "gait:",
    '  ground_tolerance: "2%"  # stance: toe y <= min y + 2 % of the step height, the same rule for every run',
)


def write_yaml(x, header=(), summary_lines=(), path=YAML_PATH, branches=BRANCHES):
    """The mechanism file: every body gives its length(s), so the coordinates only pick the branch."""
    P, g = reference_pose(x, branches)
    dist = lambda a, b: float(np.linalg.norm(P[a] - P[b]))  # noqa: E731
    bodies = bodies_of(x)
    used = {n for _, _, names, _ in bodies for n in names}
    lines = ["# yaml-language-server: $schema=../horseleg.schema.json", "#"]
    w = lines.append
    for h in header:
        w(f"# {h}" if h else "#")
    w("schema_version: 1")
    w("name: horse_leg_gait")
    w("description: Horse hind limb, leg-shaped reconstruction on Jansen's linkage with the L3 distance driver")
    w("units: {length: m, angle: deg, mass: kg}")
    w("")
    w("points:  # reference pose: crank angle 0 (A on +x of O1), L3 = avg")
    for n in POINTS:
        if n not in used:
            continue
        xs, ys = ("0", "0") if n == "O1" else (_f(P[n][0]), _f(P[n][1]))
        if n == "O2":
            xs, ys = "-0.12", "-0.15"
        w(f"  {n}: [{xs}, {ys}]  # {POINT_NOTES[n]}")
    w("")
    w("ground: [O1, O2]")
    w("")
    w("bodies:  # density in kg/m: drive 0.5, thigh 1.5, shank 0.45, cannon 0.2, hoof 0.3, tendon 0.05")
    for name, kind, names, seg in bodies:
        rho = DENSITY[seg]
        if kind == "bar":
            w(f"  {name}: {{type: bar, points: [{', '.join(names)}], length: {_f(dist(*names))}, density: {rho}}}"
              f"  # {seg}")
        else:
            a, b, c = names
            ls = ", ".join(_f(v) for v in (dist(a, b), dist(b, c), dist(c, a)))
            w(f"  {name}: {{type: triangle, points: [{a}, {b}, {c}], lengths: [{ls}], density: {rho}}}"
              f"  # {seg}; sides {a}{b}, {b}{c}, {c}{a}")
    w("")
    w("joints:  # a revolute joint's point is its name")
    js = joints_of(bodies)
    npins = 0
    for n in POINTS:
        if n in js:
            npins += len(js[n]) - 1
            w(f"  {n}: {{type: revolute, bodies: [{', '.join(js[n])}]}}")
    nb = len(bodies)
    w(f"  # {npins} pairwise pins: 3*{nb} - 2*{npins} = {3 * nb - 2 * npins}")
    w("")
    w("drivers:")
    w("  crank:")
    w("    type: rotational")
    w("    axle: O1")
    w("    pin: A")
    w("    function: {type: linear, value: 0.0, rate: 114.59155902616465}  # 2 rad/s in deg/s, counter-clockwise")
    w("  L3:  # the paper's relative distance driver, in place of Jansen's bar b: pelvis B to stifle O2")
    w("    type: distance")
    w("    points: [B, O2]")
    w(f"    levels: {{min: {_f(g['L3min'])}, avg: {_f(g['L3avg'])}, max: {_f(g['L3max'])}}}")
    w("    level: avg")
    w("")
    w("end_effector: G")
    w("reference_point: O2")
    w("")
    lines += LOOPS
    w("")
    lines += TABLE1
    lines += EXPECT
    if summary_lines:
        w("")
        for s in summary_lines:
            w(f"# {s}" if s else "#")
    Path(path).write_text("\n".join(lines) + "\n")


def read_yaml(path=YAML_PATH):
    """(branches, parameter vector) back from a mechanism file's lengths and reference pose."""
    import yaml

    doc = yaml.safe_load(Path(path).read_text())
    P = {k: np.array(v, float) for k, v in doc["points"].items()}
    Bd = doc["bodies"]
    ln = lambda b: float(Bd[b]["length"])  # noqa: E731

    def side(p1, p2, q):
        u, v = P[p2] - P[p1], P[q] - P[p1]
        return float(np.sign(u[0] * v[1] - u[1] * v[0]))

    def apex(base, to_first, to_second, sign):
        """(u, v) of a triangle's apex in the frame of its base (first -> second vertex), absolute."""
        u = (to_first**2 - to_second**2 + base**2) / (2 * base)
        return u, sign * math.sqrt(max(to_first**2 - u**2, 0.0))

    lv = doc["drivers"]["L3"]["levels"]
    g = dict(r=ln("crank"), L3min=lv["min"], dL3=lv["max"] - lv["min"],
             avg_frac=(lv["avg"] - lv["min"]) / (lv["max"] - lv["min"]), BC=ln("link_BC"), O2C=ln("femur_lever"),
             AF=ln("hamstring"), JH=ln("pastern"), IH=ln("cord_IH"), ED=ln("cord_ED"), HD=ln("hoof_HD"))
    if Bd["coupler"]["type"] == "triangle":
        ab, bk, ka = Bd["coupler"]["lengths"]
        u, v = apex(ab, ka, bk, side("A", "B", "K"))
        g.update(AB=ab, ku=u / ab, kv=v / ab)
    else:
        g.update(AB=ln("coupler"), ku=0.0, kv=0.0)
    o2f, fi, io2 = Bd["tibia"]["lengths"]
    g["O2F"] = o2f
    g["iu"], g["iv"] = apex(o2f, io2, fi, side("O2", "F", "I"))
    fe, ej, jf = Bd["cannon"]["lengths"]
    g["ju"], g["jv"] = apex(fe, jf, ej, side("F", "E", "J"))
    g["gu"], g["gv"] = apex(g["HD"], ln("hoof_GH"), ln("hoof_DG"), side("H", "D", "G"))
    K = "K" if "K" in P else "A"
    branches = {"B": side("A", "O2", "B"), "C": side("B", "O2", "C"), "F": side(K, "O2", "F"),
                "H": side("J", "I", "H"), "D": side("E", "H", "D")}
    return {k: int(v) for k, v in branches.items()}, np.array([g[n] for n in PNAMES])


# ------------------------------------------------------------------------- the product's numbers
EXE = ROOT / ".venv" / "bin" / "horseleg"


# not in mechanisms/ itself: tests and `horseleg check mechanisms/` read every file there as a mechanism
TARGETS_PATH = ROOT / "mechanisms" / "targets" / "horse_leg_gait.targets.yaml"
TIED = {"bodies.cannon.lengths.0": "bodies.femur_lever.length",  # parallelogram 1 stays exact
        "bodies.tendon_CE.length": "bodies.tibia.lengths.0"}


def free_fields(doc):
    """The --set paths of every length the search varies (the tied ones excluded)."""
    out = ["bodies.crank.length"]
    out += [f"bodies.coupler.lengths.{k}" for k in range(3)] if doc["bodies"]["coupler"]["type"] == "triangle" \
        else ["bodies.coupler.length"]
    out += [f"drivers.L3.levels.{lv}" for lv in LEVELS]
    out += ["bodies.link_BC.length", "bodies.femur_lever.length", "bodies.hamstring.length"]
    out += [f"bodies.tibia.lengths.{k}" for k in range(3)] + ["bodies.cannon.lengths.1", "bodies.cannon.lengths.2"]
    out += [f"bodies.{b}.length" for b in ("cord_IH", "pastern", "cord_ED", "hoof_HD", "hoof_DG", "hoof_GH")]
    return out


def field(doc, path):
    node = doc
    for part in path.split("."):
        node = node[int(part)] if isinstance(node, list) else node[part]
    return float(node)


def write_targets(yaml_path=YAML_PATH, path=TARGETS_PATH, rel=0.08, directional=True):
    """The fit targets file: every free length within +-rel of the file's value (the local polish),
    the look as constraints, the paper's gait figures and findings as targets."""
    import yaml

    doc = yaml.safe_load(Path(yaml_path).read_text())
    w = []
    a = w.append
    a("# Targets of the leg-shaped horse hind limb (mechanisms/horse_leg_gait.yaml), for a local polish:")
    a("#   horseleg fit mechanisms/horse_leg_gait.yaml --targets mechanisms/targets/horse_leg_gait.targets.yaml \\")
    a("#       -o OUT.yaml")
    a("#   horseleg check mechanisms/horse_leg_gait.yaml --targets mechanisms/targets/horse_leg_gait.targets.yaml")
    a("# The global search is tools/design_horse_leg_gait.py (--search); this file holds the same priorities in")
    a("# the product's vocabulary: (1) the look as constraints (every joint above the toe's lowest point; the")
    a("# rest of the look is checked by tests/test_horse_leg_gait.py), (2) the paper's gait figures and")
    a("# findings per L3 level, (3) Table 2's three-bar and five-bar rows at a low weight.")
    a("# Lengths in m (the mechanism file's unit); every bound is +-8 % of the global search's value.")
    a("# (A folder of its own: tests and `horseleg check mechanisms/` read every mechanisms/*.yaml as a")
    a("# mechanism file.)")
    a("# The duty factors count stance only while the toe moves backward (+x): where it does so throughout")
    a("# stance they are the file's own 2 % rule, and a candidate whose toe turns forward on the ground loses")
    a("# duty factor instead of passing as a walker (the shipped file: 100 % backward at min and avg, 91.5 %")
    a("# at max).")
    a("schema_version: 1")
    a("run: {dt: 0.02, t_end: 3.2}  # one crank period (pi s) at a coarse step: 3 runs per candidate")
    a("parameters:")
    for p in free_fields(doc):
        v = field(doc, p)
        lo, hi = sorted((v * (1 - rel), v * (1 + rel)))
        a(f"  {p}: [{lo:.6g}, {hi:.6g}]")
    for p, q in TIED.items():
        a(f"  {p}: {{same_as: {q}}}")
    a("constraints:")
    a("  drivers: {L3: [min, avg, max]}")
    a('  conditioning: "10%"')
    pts = [n for n in doc["points"] if n not in ("G", "O1", "O2")]
    a(f"  above_lowest: {{points: [{', '.join(pts)}], margin: 0.005}}  # no joint below the ground line")
    a("search: {method: local, polish_iterations: 6}")
    a("targets:")
    for lv, d, f in zip(LEVELS, DEPTH, DUTY, strict=True):
        a(f"  - {{name: depth {lv}, metric: depth_below_pivot, drivers: {{L3: {lv}}}, value: {d}, tolerance: 0.03}}")
        rule = "gait: {stance_direction: +x}, " if directional else ""
        a(f"  - {{name: duty {lv}, metric: duty_factor, drivers: {{L3: {lv}}}, {rule}"
          f"value: {f}, tolerance: 0.03, weight: 3}}")
        a(f"  - {{name: stride {lv}, metric: stride_length, drivers: {{L3: {lv}}}, min: {STRIDE_MIN}}}")
        a(f"  - {{name: step height {lv}, metric: step_height, drivers: {{L3: {lv}}}, min: {LIFT_MIN}}}")
        a(f"  - {{name: speed rises into touchdown {lv}, metric: speed_rise_before_touchdown, drivers: {{L3: {lv}}}, "
          "min: 0, scale: 0.02}")
        a(f"  - {{name: speed drops after touchdown {lv}, metric: speed_drop_after_touchdown, drivers: {{L3: {lv}}}, "
          "min: 0, scale: 0.02}")
        a(f"  - {{name: accel peak before touchdown {lv}, metric: t_accel_max_rel_touchdown, drivers: {{L3: {lv}}}, "
          "min: -0.785, max: 0}")
        a(f"  - {{name: torque negative in stance {lv}, metric: drivers.crank.effort_mean_stance, "
          f"drivers: {{L3: {lv}}}, max: 0, scale: 0.005}}")
        a(f"  - {{name: torque positive in swing {lv}, metric: drivers.crank.effort_mean_swing, "
          f"drivers: {{L3: {lv}}}, min: 0, scale: 0.005}}")
    for loop, key in (("three_bar", "beta"), ("five_bar", "beta")):
        for lv, rng in R.TABLE2[(loop, key)].items():
            a(f"  - {{name: Table 2 {loop} {lv}, loop: {loop}, angle: output, drivers: {{L3: {lv}}}, "
              f"range: [{rng[0]}, {rng[1]}], tolerance: 5, weight: 0.05}}")
    Path(path).write_text("\n".join(w) + "\n")


def _cli(*args):
    import subprocess

    return subprocess.run([str(EXE), *map(str, args)], check=True, capture_output=True, text=True).stdout


def look_checks(P, st):
    """The look constraints on product samples over one period. P: name -> (N, 2); st: stance mask.
    Worst margins in m (positive = met) and angles in degrees."""
    y = {k: v[:, 1] for k, v in P.items()}
    x = {k: v[:, 0] for k, v in P.items()}
    ylow = y["G"].min()
    others = [n for n in P if n != "G"]
    cj = P["J"] - P["F"]
    cos_c = -cj[:, 1] / np.linalg.norm(cj, axis=1)
    deg = np.degrees(np.arccos(np.clip(cos_c, -1, 1)))
    return {
        "highest_joint_y": float(max(y[n].max() for n in P)),
        "hock_below_stifle": float((O2[1] - y["F"]).min()),
        "fetlock_below_hock": float((y["F"] - y["J"]).min()),
        "toe_below_fetlock": float((y["J"] - y["G"]).min()),
        "hock_behind_stifle": float((x["F"] - O2[0]).min()),
        "clearance_above_toe_lowest": float(min((y[n] - ylow).min() for n in others)),
        "lowest_other_joint": min(others, key=lambda n: y[n].min()),
        "toe_lowest_in_stance": float(min((y[n][st] - y["G"][st]).min() for n in others)),
        "cannon_max_from_vertical_deg": float(deg.max()),
        "cannon_max_from_vertical_in_stance_deg": float(deg[st].max()),
        "toe_ahead_of_fetlock_in_stance": float((x["J"] - x["G"])[st].min()),
        "stance_backward_fraction": float((np.gradient(x["G"], axis=0)[st] > 0).mean()),
    }


def product_report(yaml_path, h5_path):
    """Every number of docs/horse_leg_gait.md, from the product's own runs (sweep, summary)."""
    import json

    from horseleg_cli.io.results import ResultsFile

    _cli("sweep", yaml_path, "--l3", "min,avg,max", "--analysis", "inverse", "-o", h5_path, "--force")
    summ = json.loads(_cli("summary", h5_path, "--json"))
    rep = {"ground_rule": summ.get("ground_rule"), "levels": {}}
    with ResultsFile(h5_path) as rf:
        for run, entry in zip(rf.run_names, summ["runs"], strict=True):
            m = entry["metrics"]
            t = rf.dataset(run, "time")
            w = (t >= t[-1] - m["period"] - 1e-9) & (t < t[-1] - 1e-9)
            names = [n for n in POINTS if n in rf.point_names(run)] if hasattr(rf, "point_names") else \
                [n for n in POINTS if n in POINT_NOTES]
            P = {}
            for p in names:
                try:
                    P[p] = rf.dataset(run, f"points/{p}/position")[w]
                except KeyError:
                    continue
            tw = t[w]
            st = np.zeros(tw.size, bool)
            for td, lo in m["stance"]:
                st |= ((tw >= td) & (tw <= lo)) if td <= lo else ((tw >= td) | (tw <= lo))
            keys = ("duty_factor", "depth_below_pivot", "step_height", "stride_length", "foot_speed_min",
                    "foot_speed_max", "foot_acceleration_max", "t_accel_max_rel_touchdown",
                    "speed_rise_before_touchdown", "speed_drop_after_touchdown", "ground_tolerance", "period")
            crank = m["drivers"]["crank"]
            rep["levels"][entry["parameters"]["L3_level"]] = dict(
                L3=entry["parameters"]["L3"], status=entry["status"], metrics={k: m.get(k) for k in keys},
                n_stance=len(m["stance"]), crank={k: crank.get(k) for k in (
                    "effort_mean_stance", "effort_mean_swing", "effort_peak", "effort_peak_signed", "power_mean")},
                look=look_checks(P, st))
    return rep


FIGURES = ("mechanism", "trajectory", "kinematics", "torque")


def figures(h5_path, outdir, gif=None):
    """The doc's figures, drawn by the product (horseleg plot / animate) from one results file."""
    outdir = Path(outdir)
    for kind in FIGURES:
        _cli("plot", h5_path, "--kind", kind, "-o", outdir / f"horse_leg_gait_{kind}.png", "--force")
    if gif:
        _cli("animate", h5_path, "--run", "L3=max", "-o", gif, "--force")


def print_report(rep):
    print(f"ground rule: {rep['ground_rule']}")
    for lev, r in rep["levels"].items():
        m, lk, c = r["metrics"], r["look"], r["crank"]
        print(f"{lev}: {r['status']}, L3 {r['L3']:.4f} m, stance intervals {r['n_stance']}")
        print("  " + ", ".join(f"{k} {v:.4g}" for k, v in m.items() if v is not None))
        print("  crank: " + ", ".join(f"{k} {v:.4g}" for k, v in c.items() if v is not None))
        print("  look: " + ", ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in lk.items()))


# ---------------------------------------------------------------------------------------- main
# The search as run for the shipped file. The first two steps had wider bounds on the femur lever and
# the cannon (WIDE); after the first polish they were narrowed (PARAMS) to keep the cannon side F-E,
# the lever, short and the cannon F-J long. A `fit` step is the product's local polish with the
# targets file written for the design of the moment (the first without the +x stance rule).
WIDE = {"O2C": (0.04, 0.25), "jv": (0.05, 0.35)}
SEARCH_STEPS = (
    # (what, seed, maxiter, popsize, start spread, weights, bounds)
    ("screen the branches (H, D) = (+1, +1), (-1, +1)", 51, 300, 12, None, {}, "wide"),
    ("refine the best branch, a longer stride", 52, 200, 12, 0.03, {"stride": 3.0}, "wide"),
    ("fit", 0, None, None, None, {"directional": False}, None),
    ("refine with the short lever and long cannon, findings x3", 61, 250, 12, 0.05, {"find": 3.0, "stride": 3.0},
     "narrow"),
    ("fit", 0, None, None, None, {"directional": True}, None),
    ("restore the look constraints the fit cannot express", 71, 120, 8, 0.01, {"find": 3.0, "stride": 3.0},
     "narrow"),
    ("fit", 0, None, None, None, {"directional": True}, None),  # the shipped file; its targets file is this step's
)


def _bounds(kind):
    return [WIDE.get(n, (lo, hi)) if kind == "wide" else (lo, hi) for n, lo, hi in PARAMS]


def _fit_step(x, branches, directional, tmp, log):
    """Write the design, its targets file, and polish it with `horseleg fit` (seed 0); read it back."""
    start, fitted = Path(tmp) / "start.yaml", Path(tmp) / "fitted.yaml"
    targets = Path(tmp) / "targets.yaml"
    write_yaml(x, header=HEADER, path=start, branches=branches)
    write_targets(start, targets, directional=directional)
    import subprocess

    out = subprocess.run([str(EXE), "fit", str(start), "--targets", str(targets), "-o", str(fitted), "--force",
                          "--json"], capture_output=True, text=True)
    if out.returncode not in (0, 9):
        raise RuntimeError(out.stderr)
    import json

    log(f"fit: cost {json.loads(out.stdout)['cost']:.1f}")
    return read_yaml(fitted)


def run_search(log=print):
    """The deterministic search behind the shipped file (about 7 min on one core). Returns the branches,
    the parameters and the start design of the last fit step (whose targets file is the shipped one)."""
    import tempfile

    br, x, start = BRANCHES, None, None
    with tempfile.TemporaryDirectory() as tmp:
        for what, seed, maxiter, pop, spread, wts, bkind in SEARCH_STEPS:
            if what == "fit":
                start = x
                br, x = _fit_step(x, br, wts["directional"], tmp, log)
                continue
            w = dict(W, **wts)
            if x is None:  # the screen: the lowest-cost feasible branch
                best = None
                for h, d in ((1, 1), (-1, 1)):
                    b = dict(BRANCHES, H=h, D=d)
                    z, f = search(seed=seed, maxiter=maxiter, popsize=pop, n_theta=48, w=w, branches=b,
                                  bounds=_bounds(bkind), log=lambda s: None)
                    log(f"{what}: H={h:+d} D={d:+d} cost {f:.1f}")
                    if f < 1e6 and (best is None or f < best[2]):
                        best = (b, z, f)
                if best is None:
                    raise RuntimeError("no screened branch is feasible")
                br, x, _ = best
                continue
            lo, hi = np.array(_bounds(bkind)).T
            x, f = search(seed=seed, maxiter=maxiter, popsize=pop, n_theta=48, w=w, x0=np.clip(x, lo, hi),
                          spread=spread, branches=br, bounds=_bounds(bkind), log=lambda s: None)
            log(f"{what}: cost {f:.1f}")
    return br, x, start


HEADER = (
    "The paper's horse hind limb, a SECOND reconstruction: look and gait first.",
    "mechanisms/horse_leg.yaml is the Table-2-faithful one; this one puts, in order: (1) a leg that looks like",
    "a hind limb, (2) a real stride and the paper's gait findings, (3) Table 2. docs/horse_leg_gait.md: the",
    "design, every target beside what this file gives, and the misses.",
    "",
    "Units: metres, degrees, kilograms. The horse faces -x; the crank turns counter-clockwise at 2 rad/s and",
    "in stance the toe moves +x (backward).",
    "Topology: Jansen's linkage (the paper's Fig. 1b 'Theo-Jansen like' core) with the crank at the hip O1,",
    "his fixed pivot at the stifle O2 and the paper's distance driver L3 = |B - O2| in place of his bar b",
    "(fixed pivot to the upper triangle); then the hind limb's additions. 14 moving bodies, 20 pairwise",
    "pins: mobility 3*14 - 2*20 = 2, taken by the crank and L3.",
    "  crank O1-A; coupler triangle A-B-K (Jansen's bar j, with the hamstring origin K behind the hip).",
    "  three_bar O1-A-B-O2: crank, coupler, L3 (Jansen's upper joint B).",
    "  femur lever O2-C and link B-C (Jansen's d and e): with L3 the triangle B-C-O2, so L3 sets the",
    "    lever's angle to O2->B. five_bar O1-A-B-C-O2 is the loop through it (the paper's O1-A-D-C-O2:",
    "    the paper's D has no counterpart here, the name D is the hoof's heel).",
    "  hamstring K-F and tibia O2-F (Jansen's k and c): the tibia rocks with the crank (four-bar O1-A-F-O2",
    "    through the coupler point K), F is the hock.",
    "  parallelogram_1 O2-F-E-C (exact): tibia O2-F, tendon C-E (Jansen's f, the peroneus tertius), the",
    "    cannon's side F-E and the femur lever: the cannon F-E-J (Jansen's lower triangle, his foot is the",
    "    fetlock J) turns with the lever, so L3 sets the hock angle. This is the reciprocal apparatus.",
    "  parallelogram_2 I-F-J-H: tibia I-F, cannon F-J, pastern J-H and the flexor cord H-I from the tibia",
    "    (a four-bar, not exact): the pastern's angle follows the hock's.",
    "  foot J-H-G, re-declared: the hoof H-D-G (three bars) turns on the pastern at H, held by the digital",
    "    cord E-D from the front of the hock (a second four-bar E-J-H-D); G is the toe.",
    "Reference pose: crank angle 0 (A on +x of O1), L3 at avg, of the design `fit` started from. Every body",
    "gives its length(s), so the coordinates only pick the assembly branch and `--set bodies.<name>.length=...`",
    "changes a link.",
    "Mass model (used only for torques): the densities of mechanisms/horse_leg.yaml per segment, kg/m:",
    "  drive 0.5 (crank, coupler), thigh 1.5 (link B-C, femur lever, hamstring), shank 0.45 (tibia),",
    "  cannon 0.2, hoof 0.3 (pastern, hoof bars), tendon 0.05 (C-E, I-H, E-D). Nothing was tuned.",
    "Lengths: found by tools/design_horse_leg_gait.py --search (global), then polished by",
    "  horseleg fit mechanisms/horse_leg_gait.yaml --targets mechanisms/targets/horse_leg_gait.targets.yaml",
)


def main(argv=None):
    import argparse
    import json
    import tempfile

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--search", action="store_true", help="rerun the global search and rewrite the YAML")
    ap.add_argument("--yaml", default=str(YAML_PATH))
    ap.add_argument("--figures", metavar="DIR", help="draw the doc's figures (horseleg plot) into DIR")
    ap.add_argument("--gif", help="also write an animation (horseleg animate) to this file")
    ap.add_argument("--json", help="write the product report to this file")
    args = ap.parse_args(argv)
    if args.search:
        br, x, start = run_search()
        yp = Path(args.yaml)
        write_yaml(start, header=HEADER, path=yp, branches=br)  # the targets' bounds are around the start
        write_targets(yp, TARGETS_PATH if yp.resolve() == YAML_PATH else yp.with_suffix(".targets.yaml"))
        write_yaml(x, header=HEADER, path=yp, branches=br)
    with tempfile.TemporaryDirectory() as tmp:
        h5 = Path(tmp) / "gait.h5"
        rep = product_report(args.yaml, h5)
        if args.figures:
            figures(h5, args.figures, gif=args.gif)
    print_report(rep)
    if args.json:
        Path(args.json).write_text(json.dumps(rep, indent=1))
    return 0 if all(r["status"] == "ok" for r in rep["levels"].values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
