"""Two screens of the horse-leg reconstruction that explain what the fit cannot reach (session 3).

    .venv/bin/python tools/horse_leg_screens.py torque-window [--yaml FILE] [--json OUT]
    .venv/bin/python tools/horse_leg_screens.py cannon-drives [--jobs 2] [--json OUT]
    .venv/bin/python tools/horse_leg_screens.py stage2-basins [--seeds 6]

``torque-window``: where in the crank cycle can stance fall so that the crank torque is negative in
stance, as the paper reports? Table 2's 3-bar, 5-bar and parallelogram-1 rows fix the heavy part of
the leg: the crank, coupler, upper triangle, 5R links, tibia, its drive and the parallelogram-1
cords (the "frame" bodies below). Their torque tau = d(T + V)/d(theta) (energy method, the fit's
own mass model) is a fixed curve of the crank angle. The lower leg (cannon, hoof, their cords) is
light and its centre of mass bottoms out with the toe, so over a stance centred on the toe's
lowest point it adds little. The screen prints, per L3 level, the crank-angle windows where the
frame torque is negative, the stance window of the file's toe, and the stance means of both parts;
then the stance mean of the whole torque under other mass models (MASS_MODELS).

``cannon-drives``: what if the cord that turns the cannon (v1: C-J, from the apex of the upper
triangle) hung from another body? For every candidate carrier (each moving body the upper rows fix,
and the ground) and both branches of the dyad J, the lower leg is refitted with the upper leg kept
as shipped: the anchor P (2 coordinates in the carrier's frame), |FJ|, |PJ|, the vertex I on the
tibia (2) and the toe on the hoof (2), by differential evolution on the fit's cost terms with the
paper's priority: Table 2's parallelogram-2 and foot rows (x4 inside, as in the fit), the
qualitative findings at avg (x3), depth and step height increasing with L3 (x5), no joint below the
toe, a real walking loop, and the depth and duty rows at x0.3. A real loop: the toe path's area is
at least 0.1 of its bounding box at every level (the shipped toe has 0.56 / 0.48 / 0.18; a toe
that retraces one curve has 0) and the toe moves backward, +x, over 90 % of stance. One row per
candidate is printed.

``stage2-basins``: is that window, and the crank angle at which the hock is lowest, pinned by
Table 2? The fit's stage 2 (link_AD, link_DC, |O2F| / |O2C|, link_DF against the parallelogram-1
rows, the upper leg fixed) is rerun from several seeds on each branch pair of the dyads D and F.
Each row gives the worst parallelogram-1 error and, at avg, the hock's lowest crank angle and the
frame's negative-torque window.

All three read the fitting script's functions (tools/reconstruct_horse_leg.py); nothing here is fitted
into the shipped YAML.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from scipy.optimize import differential_evolution

ROOT = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("reconstruct_horse_leg", ROOT / "tools" / "reconstruct_horse_leg.py")
R = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(R)

# Other mass models, to show the stance-torque sign does not hang on the shipped densities
MASS_MODELS = {
    "uniform": {k: 1.0 for k in R.DENSITY},
    "thigh as light as the shank": dict(R.DENSITY, thigh=R.DENSITY["shank"]),
    "cannon and hoof x5": dict(R.DENSITY, cannon=5 * R.DENSITY["cannon"], hoof=5 * R.DENSITY["hoof"]),
}

FRAME_BODIES = ("crank", "coupler", "hip_link", "rocker", "link_AD", "link_DC", "tibia", "link_DF", "cord_FE",
                "cord_EC")


# ------------------------------------------------------------ the cost the screens score candidates by
# The cost of the fitting script that first wrote mechanisms/horse_leg.yaml (before `horseleg fit`
# took that job, docs/horse_leg_model.md section 4), kept here because these screens are measured
# by it: squared residuals in units of their tolerance (5 deg for a Table 2 range end, weighted x4,
# with a steep extra penalty beyond 4.5 deg; 10 % for a depth; 0.03 for a smoothed duty factor),
# plus penalties for a dyad that does not close or comes within ~11.5 deg of flat, depth or step
# height not increasing with L3, and a joint below the toe's lowest point.
DIP_POINTS = ("H", "J", "I", "F", "E", "D", "C")
FRAME_PARAMS = ["AD", "CD", "tib_ratio", "DF"]  # what the 5R loop and the tibia drive add to the upper leg


def table2_cost(a, targets):
    """Cost of an angle series (S, L, N) against {level: (lo, hi)}; returns (cost (S,), ranges)."""
    lv = {"min": 0, "avg": 1, "max": 2}
    c = 0.0
    out = {}
    for lev, (tlo, thi) in targets.items():
        lo, hi = R.rng_deg(a[:, lv[lev]])
        out[lev] = (lo, hi)
        for val, tgt in ((lo, tlo), (hi, thi)):
            e = np.nan_to_num((val - tgt) / 5.0, nan=20.0)
            e = np.minimum(np.abs(e), 20.0)
            c = c + 4.0 * e**2 + 50.0 * np.maximum(e - 0.9, 0) ** 2
    return c, out


def gait_cost(cost, pts, w, dip_points=DIP_POINTS):
    """Add the gait terms at the three levels to ``cost`` (S,), in place, with the weights w["depth"],
    w["duty"], w["height"] (monotonicity) and w["dip"]; return the toe heights y (S, 3, N), depth,
    step height and smoothed duty factor (S, 3)."""
    y = pts["G"][..., 1][:, :3]  # (S, 3, N)
    depth = R.O2[1] - y.min(-1)
    height = y.max(-1) - y.min(-1)
    duty_s = R.duty_smooth(y)
    for k in range(3):
        e_d = np.nan_to_num((depth[:, k] - R.DEPTH[k]) / (0.1 * R.DEPTH[k]), nan=50.0)
        e_f = np.nan_to_num((duty_s[:, k] - R.DUTY[k]) / 0.03, nan=50.0)
        cost += w["depth"] * np.minimum(e_d**2, 2500) + w["duty"] * np.minimum(e_f**2, 2500)
    # monotone step height / depth (strictly increasing, by >= 2 mm a step)
    for arr in (height, depth):
        cost += w["height"] * 50.0 * (np.maximum(arr[:, 0] - arr[:, 1] + 0.002, 0)
                                      + np.maximum(arr[:, 1] - arr[:, 2] + 0.002, 0)) / 0.01
    # other joints must not dip below the toe's lowest point
    ylow = y.min(-1)
    for n in dip_points:
        dip = np.maximum(ylow + 0.005 - pts[n][..., 1][:, :3].min(-1), 0).sum(-1)
        cost += w["dip"] * 1e3 * np.nan_to_num(dip, nan=1.0)
    return y, depth, height, duty_s


def l3_grid(g, n_dense):
    """(S, L) L3 values: min, avg, max, then n_dense interior points for the feasibility check."""
    lo, hi, av = g["L3min"], g["L3max"], g["L3avg"]
    cols = [lo, av, hi] + [lo + (k + 0.5) / n_dense * (hi - lo) for k in range(n_dense)]
    return np.stack(cols, axis=-1)


def frame_cost(X, branches, defs, n_theta=120, n_dense=3):
    """The fitting script's stage-2 cost per parameter vector (columns of X): the dyads B, C, D, F
    close and stay off flat at min, avg, max and n_dense L3 values between, parallelogram 1 stays off
    flat, and the 3-bar, 5-bar and parallelogram-1 rows of Table 2."""
    g = R.derived(X)
    theta = np.linspace(0, 2 * np.pi, n_theta, endpoint=False)
    with np.errstate(all="ignore"):
        pts, margins, h2s = R.solve(X, theta, l3_grid(g, n_dense), branches)
    dyads = ("B", "C", "D", "F")
    margin = np.minimum.reduce([margins[k] for k in dyads])
    h2min = np.minimum.reduce([h2s[k] for k in dyads])
    scale = (X[R.IDX["O2C"]] + X[R.IDX["AB"]])[:, None, None]
    cost = 1e4 * np.maximum(-h2min / scale**2, 0).max(axis=(1, 2))
    cost += 2e4 * np.maximum(0.2 - np.nan_to_num(margin, nan=0.0).min(axis=(1, 2)), 0) ** 2
    flat = np.abs(np.sin(R.ang3(pts["C"], np.broadcast_to(R.O2, pts["C"].shape), pts["F"]))).min(axis=(1, 2))
    cost += 2e4 * np.maximum(0.2 - np.nan_to_num(flat, nan=0.0), 0) ** 2
    pts3 = {k: v[:, :3] for k, v in pts.items()}
    rows = {("three_bar", "beta"): ("O2", "B"), ("five_bar", "beta"): ("O2", "C"),
            ("parallelogram_1", "alpha"): defs["parallelogram_1"][0],
            ("parallelogram_1", "beta"): defs["parallelogram_1"][1]}
    for key, spec in rows.items():
        cost = cost + table2_cost(R.angle_series(pts3, spec), R.TABLE2[key])[0]
    return np.nan_to_num(cost, nan=1e9, posinf=1e9)


@contextlib.contextmanager
def bodies(names_or_list):
    """Temporarily set the fitting script's body list, which its energy_torque reads (a subset of
    names, or a full replacement list)."""
    saved = list(R.BODIES)
    if all(isinstance(b, str) for b in names_or_list):
        R.BODIES[:] = [b for b in saved if b[0] in names_or_list]
    else:
        R.BODIES[:] = list(names_or_list)
    try:
        yield
    finally:
        R.BODIES[:] = saved


def _windows(mask, theta_deg):
    """[start, end) crank-angle intervals (deg) where a periodic boolean series is true."""
    n = mask.size
    if mask.all():
        return [[0.0, 360.0]]
    k0 = int(np.argmin(mask))  # start the walk on a false sample so no interval wraps unseen
    out, start = [], None
    for j in range(1, n + 1):
        i = (k0 + j) % n
        if mask[i] and start is None:
            start = theta_deg[i]
        elif not mask[i] and start is not None:
            out.append([round(float(start), 1), round(float(theta_deg[i]), 1)])
            start = None
    return out


def _shipped_points(yaml_path, n_theta):
    x, br, defs, _, _ = R.read_yaml(yaml_path)
    R.BRANCHES.update(br)
    return (x, defs) + R.level_points(x, n_theta)


def torque_window(yaml_path=R.YAML_PATH, n_theta=720):
    _, _, theta, L3, pts = _shipped_points(yaml_path, n_theta)
    dth = theta[1] - theta[0]
    deg = np.degrees(theta)
    with bodies(FRAME_BODIES):
        tau_frame = R.energy_torque(pts, dth)[0]
    lower = [b[0] for b in R.BODIES if b[0] not in FRAME_BODIES]
    with bodies(lower):
        tau_lower = R.energy_torque(pts, dth)[0]
    out = {"frame_bodies": list(FRAME_BODIES), "lower_bodies": lower, "levels": {}, "mass_models": {}}
    for name, density in MASS_MODELS.items():
        tau = R.energy_torque(pts, dth, density)[0]
        out["mass_models"][name] = {lev: float(tau[i][R.events(pts["G"][0, i, :, 1], dth)].mean())
                                    for i, lev in enumerate(R.LEVELS)}
    for i, lev in enumerate(R.LEVELS):
        y = pts["G"][0, i, :, 1]
        stance = R.events(y, dth)
        neg = tau_frame[i] < 0
        out["levels"][lev] = {
            "L3_m": float(L3[0, i]),
            "frame_torque_negative_deg": _windows(neg, deg),
            "stance_deg": _windows(stance, deg),
            "toe_lowest_deg": float(deg[np.argmin(y)]),
            "hock_lowest_deg": float(deg[np.argmin(pts["F"][0, i, :, 1])]),
            "stance_in_negative_window": float(np.mean(neg[stance])),
            "stance_mean_frame_Nm": float(tau_frame[i][stance].mean()),
            "stance_mean_lower_Nm": float(tau_lower[i][stance].mean()),
        }
    return out


# ------------------------------------------------------------------------------ cannon drives
CARRIERS = {"crank": ("O1", "A"), "coupler": ("A", "B"), "hip_link": ("B", "C"), "rocker": ("O2", "C"),
            "link_AD": ("A", "D"), "link_DC": ("D", "C"), "link_DF": ("D", "F"), "cord_FE": ("F", "E"),
            "cord_EC": ("E", "C"), "ground": ("O1", "O2")}
# anchor P in the carrier frame (units of the carrier's length), |FJ|, |PJ| (m), I - F in the tibia
# frame (units of |O2F|), G - J in the hoof frame (m)
LOWER = [("pu", -1.5, 1.5), ("pv", -1.5, 1.5), ("FJ", 0.03, 0.3), ("PJ", 0.03, 0.6), ("iu", -1.5, 1.5),
         ("iv", -0.6, 0.6), ("gu", -0.3, 0.3), ("gv", -0.3, 0.3)]
N_SCREEN = 120  # crank angles per cycle in the screen
# the fit's gait terms, weighted in the paper's priority order (depth and duty last)
GAIT_WEIGHTS = dict(depth=0.3, duty=0.3, height=5.0, dip=1.0)


class LowerLegScreen:
    """The lower leg on a carrier, vectorised over a DE population; the upper leg as shipped."""

    def __init__(self, carrier, branch, yaml_path=R.YAML_PATH, n_theta=N_SCREEN, min_area=0.1):
        self.min_area = min_area
        x, self.defs, theta, L3, pts = _shipped_points(yaml_path, n_theta)
        self.dth = theta[1] - theta[0]
        self.upper = {k: pts[k] for k in "ABCDEF"}
        shape = pts["A"].shape
        self.upper["O1"], self.upper["O2"] = np.broadcast_to(R.O1, shape), np.broadcast_to(R.O2, shape)
        self.o2f = float(R.derived(x[:, None])["O2F"][0])
        self.carrier, self.branch = carrier, branch
        self.body_list = [b for b in R.BODIES if b[0] != "cord_CJ"] + [("cord_PJ", "bar", ("P", "J"), "tendon")]

    def points(self, Z):
        pu, pv, FJ, PJ, iu, iv, gu, gv = (z[:, None, None, None] for z in Z)
        up = self.upper
        q0, q1 = (up[n] for n in CARRIERS[self.carrier])
        P = q0 + pu * (q1 - q0) + pv * R.perp(q1 - q0)
        ex = (up["F"] - up["O2"]) / self.o2f
        I_ = up["F"] + iu * self.o2f * ex + iv * self.o2f * R.perp(ex)
        shape = (Z.shape[1],) + up["A"].shape[1:]
        F = np.broadcast_to(up["F"], shape)
        J, h2, sin_j = R.cci(F, np.broadcast_to(FJ[..., 0], shape[:-1]), np.broadcast_to(P, shape),
                             np.broadcast_to(PJ[..., 0], shape[:-1]), self.branch)
        H = J + (I_ - up["F"])
        hx = (H - J) / np.linalg.norm(H - J, axis=-1)[..., None]
        G = J + gu * hx + gv * R.perp(hx)
        pts = {k: np.broadcast_to(v, shape) for k, v in up.items() if k not in ("O1", "O2")}
        pts.update(I=np.broadcast_to(I_, shape), J=J, H=H, G=G, P=np.broadcast_to(P, shape))
        return pts, h2, sin_j

    def cost(self, Z, detail=False):
        Z = np.asarray(Z, float)
        if Z.ndim == 1:
            Z = Z[:, None]
        dth = self.dth
        with np.errstate(all="ignore"):
            pts, h2, sin_j = self.points(Z)
            c = 1e4 * np.maximum(-h2 / 0.01, 0).max(axis=(1, 2))
            c += 2e4 * np.maximum(0.2 - np.nan_to_num(sin_j, nan=0).min(axis=(1, 2)), 0) ** 2
            flat = np.abs(np.sin(R.ang3(pts["I"], pts["F"], pts["J"])))
            c += 2e4 * np.maximum(0.2 - np.nan_to_num(flat, nan=0).min(axis=(1, 2)), 0) ** 2
            t2 = {}
            for loop in ("parallelogram_2", "foot"):
                for k, which in enumerate(("alpha", "beta")):
                    ck, t2[(loop, which)] = table2_cost(R.angle_series(pts, self.defs[loop][k]),
                                                       R.TABLE2[(loop, which)])
                    c += ck
            y, depth, height, _ = gait_cost(c, pts, GAIT_WEIGHTS, dip_points=DIP_POINTS + ("P",))
            gx = pts["G"][..., 0]
            area = 0.5 * np.abs((gx * np.roll(y, -1, -1) - np.roll(gx, -1, -1) * y).sum(-1))
            rel_area = area / (np.ptp(gx, -1) * np.ptp(y, -1) + 1e-12)
            stance = R.events(y, dth)
            backward = (np.where(stance, R.d_theta(gx, dth, axis=-1) > 0, False).sum(-1)
                        / np.maximum(stance.sum(-1), 1))
            c += (1e4 * np.maximum(self.min_area - rel_area, 0) ** 2 + 300 * np.maximum(0.9 - backward, 0) ** 2).sum(-1)
            with bodies(self.body_list):
                q = R.qualitative(pts, dth, lev=1)
            c += 3 * 30.0 * q["penalty"]
        c = np.nan_to_num(c, nan=1e9, posinf=1e9)
        if not detail:
            return c
        worst = max(abs(v - t) for key, o in t2.items() for lev, (lo, hi) in o.items()
                    for v, t in zip((lo[0], hi[0]), R.TABLE2[key][lev], strict=True))
        return float(c[0]), {
            "table2_worst_deg": float(worst), "depth_m": depth[0].tolist(), "duty": R.duty_exact(y)[0].tolist(),
            "step_height_m": height[0].tolist(), "loop_area_rel": rel_area[0].tolist(),
            "stance_backward": backward[0].tolist(),
            "avg": {"speed_rises": bool(q["rise"][0] > 0), "speed_drops": bool(q["drop"][0] > 0),
                    "accel_peak_last_quarter": bool(q["acc_ok"][0]),
                    "torque_sign": bool(q["tau_sw"][0] > 0 > q["tau_st"][0]),
                    "torque_stance_Nm": float(q["tau_st"][0])},
        }


def stage2_basin(seed, d_branch, f_branch, maxiter=60):
    """One stage-2 fit on the given D, F branches: the lengths, the worst parallelogram-1 error, and
    at avg the hock's lowest crank angle and the frame torque's negative window (degrees)."""
    x0, _, defs, _, _ = R.read_yaml(R.YAML_PATH)
    branches = dict(R.BRANCHES, D=d_branch, F=f_branch)
    free = [R.IDX[n] for n in FRAME_PARAMS]

    def full(Z):
        X = np.repeat(x0[:, None], Z.shape[1], axis=1)
        X[free] = Z
        return X

    r = differential_evolution(lambda Z: frame_cost(full(np.atleast_2d(Z.T).T), branches, defs),
                               [R.BOUNDS[i] for i in free], vectorized=True, updating="deferred",
                               seed=seed, maxiter=maxiter, popsize=25, tol=0, polish=False, init="sobol")
    x = full(r.x[:, None])[:, 0]
    theta, _, pts = R.level_points(x, 360, branches)
    worst = 0.0
    for k, which in enumerate(("alpha", "beta")):
        a = R.angle_series(pts, defs["parallelogram_1"][k])[0]
        for li, lev in ((0, "min"), (2, "max")):
            lo, hi = R.rng_deg(a[li])
            t = R.TABLE2[("parallelogram_1", which)][lev]
            worst = max(worst, abs(float(lo) - t[0]), abs(float(hi) - t[1]))
    with bodies(FRAME_BODIES):
        tau = R.energy_torque(pts, theta[1] - theta[0])[0, 1]
    deg = np.degrees(theta)
    return dict(seed=seed, D=d_branch, F=f_branch, cost=float(r.fun), parallelogram_1_worst_deg=worst,
                lengths={n: float(x[R.IDX[n]]) for n in FRAME_PARAMS},
                hock_lowest_deg=float(deg[np.argmin(pts["F"][0, 1, :, 1])]),
                frame_torque_negative_deg=_windows(tau < 0, deg))


def _stage2_one(args):
    return stage2_basin(*args)


def screen_one(args):
    carrier, branch, seed, maxiter, min_area = args
    t0 = time.time()
    s = LowerLegScreen(carrier, branch, min_area=min_area)
    r = differential_evolution(s.cost, [(lo, hi) for _, lo, hi in LOWER], vectorized=True, updating="deferred",
                               seed=seed, maxiter=maxiter, popsize=20, tol=0, polish=False, init="sobol")
    cost, d = s.cost(r.x, detail=True)
    return dict(carrier=carrier, branch=branch, cost=cost, x=dict(zip((n for n, _, _ in LOWER), r.x.tolist(),
                                                                       strict=True)),
                seconds=time.time() - t0, **d)


def _row(r):
    a = r["avg"]
    held = [k for k in ("speed_rises", "speed_drops", "accel_peak_last_quarter", "torque_sign") if a[k]]
    mono = r["depth_m"][0] < r["depth_m"][1] < r["depth_m"][2]
    return (f"| {r['carrier']} | {r['branch']:+d} | {r['cost']:.0f} | {r['table2_worst_deg']:.1f} | "
            + " / ".join(f"{v:.3f}" for v in r["depth_m"]) + f" | {'yes' if mono else 'no'} | "
            + " / ".join(f"{v:.3f}" for v in r["duty"]) + f" | {len(held)} of 4: {', '.join(held) or '-'} | "
            + f"{a['torque_stance_Nm']:+.3f} | {r['loop_area_rel'][1]:.2f} | {100 * r['stance_backward'][1]:.0f} % |")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="what", required=True)
    tw = sub.add_parser("torque-window", help="where stance must fall for a negative stance torque")
    tw.add_argument("--yaml", default=str(R.YAML_PATH))
    tw.add_argument("--json")
    cd = sub.add_parser("cannon-drives", help="refit the lower leg with the cannon cord on every other body")
    cd.add_argument("--carriers", default=",".join(CARRIERS), help="comma-separated carrier bodies")
    cd.add_argument("--jobs", type=int, default=1)
    cd.add_argument("--seed", type=int, default=5)
    cd.add_argument("--maxiter", type=int, default=120)
    cd.add_argument("--min-area", type=float, default=0.1,
                    help="least loop area of the toe path, as a fraction of its bounding box, at every level")
    cd.add_argument("--json")
    s2 = sub.add_parser("stage2-basins", help="is the frame's torque window pinned by the parallelogram-1 rows?")
    s2.add_argument("--seeds", type=int, default=6)
    s2.add_argument("--jobs", type=int, default=1)
    s2.add_argument("--json")
    args = ap.parse_args(argv)
    if args.what == "torque-window":
        out = torque_window(args.yaml)
        print("crank angles in degrees; frame = the bodies Table 2's upper rows fix: " + ", ".join(FRAME_BODIES))
        for lev, r in out["levels"].items():
            print(f"  {lev}: frame torque < 0 for {r['frame_torque_negative_deg']}; stance {r['stance_deg']} "
                  f"(toe lowest at {r['toe_lowest_deg']:.0f}, hock lowest at {r['hock_lowest_deg']:.0f}); "
                  f"{100 * r['stance_in_negative_window']:.0f} % of stance in the window; stance mean torque "
                  f"frame {r['stance_mean_frame_Nm']:+.3f}, lower leg {r['stance_mean_lower_Nm']:+.3f} N m")
        for name, m in out["mass_models"].items():
            print(f"  stance mean torque with the mass model '{name}': "
                  + ", ".join(f"{lev} {v:+.3f}" for lev, v in m.items()) + " N m")
    elif args.what == "stage2-basins":
        jobs = [(seed, d, f) for seed in range(args.seeds) for d in (1, -1) for f in (-1, 1)]
        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            out = list(pool.map(_stage2_one, jobs))
        print("| seed | D | F | cost | parallelogram-1 worst (deg) | " + " | ".join(FRAME_PARAMS)
              + " | hock lowest at avg (deg) | frame torque < 0 at avg (deg) |")
        print("|---" * (7 + len(FRAME_PARAMS)) + "|")
        for r in out:
            print(f"| {r['seed']} | {r['D']:+d} | {r['F']:+d} | {r['cost']:.2f} | "
                  f"{r['parallelogram_1_worst_deg']:.1f} | "
                  + " | ".join(f"{r['lengths'][n]:.3f}" for n in FRAME_PARAMS)
                  + f" | {r['hock_lowest_deg']:.0f} | "
                  + ", ".join(f"{a:.0f}–{b:.0f}" for a, b in r["frame_torque_negative_deg"]) + " |")
    else:
        jobs = [(c, b, args.seed, args.maxiter, args.min_area) for c in args.carriers.split(",") for b in (1, -1)]
        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            out = list(pool.map(screen_one, jobs))
        print("| carrier of the cord's anchor | branch J | cost | Table 2 worst (deg) | depth min / avg / max (m) "
              "| depth increases | duty | findings at avg | stance torque (N m) | loop area | stance backward |")
        print("|---|---|---|---|---|---|---|---|---|---|---|")
        for r in out:
            print(_row(r))
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
