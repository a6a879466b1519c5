"""Kinematic analysis against independent references.

Every reference here is computed inside the test, from the link lengths alone, by methods that share
nothing with the solver under test (which works in Nikravesh body coordinates with Newton-Raphson on
the full constraint set):

- closed forms (circle-circle intersection for the four-bar, the slider-crank formula), with
  velocities and accelerations from the differentiated loop-closure equations;
- for Jansen's linkage, a chain of circle-circle dyads (Jansen's published dimensions) with the same
  dyad-level differentiation;
- central differences of the solver's own positions, with a truncation bound estimated from higher
  differences of those positions.

All comparisons are in SI units, on the datasets `execute` hands to the results writer.
"""

from __future__ import annotations

import math
import re
from functools import cache
from pathlib import Path

import numpy as np
import pytest
import yaml

from horseleg_cli.core import constraints as C
from horseleg_cli.core import kinematics as K
from horseleg_cli.core import newton as NR
from horseleg_cli.errors import BranchJumpError, LockupError
from horseleg_cli.model.compile import compile_model
from horseleg_cli.simulation.run import RunOptions, RunRequest, execute
from horseleg_cli.spec.load import parse_spec

MECHANISMS = Path(__file__).resolve().parents[1] / "mechanisms"
OMEGA = 2.0  # rad/s: every shipped crank (114.59155902616465 deg/s)
PERIOD = math.pi
DT = 1e-3
TOL = 1e-8  # SI, the required agreement with independent solutions


# ------------------------------------------------------------------------------------- helpers
def text_of(name: str) -> str:
    return (MECHANISMS / f"{name}.yaml").read_text()


def run(text: str, label: str = "test", **options):
    """execute() on a YAML text; returns (outcome, {dataset: array})."""
    out = execute(RunRequest(text, f"<{label}>", 0, label, RunOptions(**options)))
    return out, {k: np.asarray(v[0]) for k, v in out.record.datasets.items()}


@cache
def shipped(name: str):
    """One full crank turn of a shipped file at dt = 1 ms (shared by several tests)."""
    out, ds = run(text_of(name), name, t_end=PERIOD, dt=DT)
    assert out.status == "ok", out.message
    return out, ds


def crank_state(t, r, omega=OMEGA, theta0=0.0, centre=(0.0, 0.0)):
    """Position, velocity, acceleration (N, 2) of a crank pin at constant omega."""
    th = theta0 + omega * np.asarray(t)
    e = np.stack([np.cos(th), np.sin(th)], axis=-1)
    ep = np.stack([-np.sin(th), np.cos(th)], axis=-1)
    return np.asarray(centre) + r * e, r * omega * ep, -r * omega**2 * e


def static(t, xy):
    n = len(np.atleast_1d(t))
    p = np.tile(np.asarray(xy, float), (n, 1))
    return p, np.zeros_like(p), np.zeros_like(p)


def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _dot(a, b):
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]


def _solve2(r1, r2, b1, b2):
    """Solve [r1^T; r2^T] x = [b1; b2] for every sample (Cramer's rule)."""
    det = _cross(r1, r2)
    x = (b1 * r2[..., 1] - b2 * r1[..., 1]) / det
    y = (r1[..., 0] * b2 - r2[..., 0] * b1) / det
    return np.stack([x, y], axis=-1)


def dyad(A1, r1, A2, r2, sign):
    """The point P with |P - A1| = r1 and |P - A2| = r2, on the side `sign` of the line A1 -> A2
    (sign of cross(A2 - A1, P - A1)), with its velocity and acceleration.

    A1 and A2 are (position, velocity, acceleration) triples of (N, 2) arrays. Position: the
    circle-circle intersection. Velocity and acceleration: the time derivatives of the two closure
    equations |P - Ak|^2 = rk^2, i.e. (P - Ak).(P' - Ak') = 0 and
    (P - Ak).(P'' - Ak'') + |P' - Ak'|^2 = 0, solved as 2x2 systems.
    """
    (p1, v1, a1), (p2, v2, a2) = A1, A2
    d_vec = p2 - p1
    d = np.hypot(d_vec[..., 0], d_vec[..., 1])
    u = d_vec / d[..., None]
    n = np.stack([-u[..., 1], u[..., 0]], axis=-1)
    x = (d * d + r1 * r1 - r2 * r2) / (2 * d)
    y2 = r1 * r1 - x * x
    assert np.all(y2 > 0), "the reference dyad does not assemble"
    P = p1 + x[..., None] * u + (sign * np.sqrt(y2))[..., None] * n
    e1, e2 = P - p1, P - p2
    V = _solve2(e1, e2, _dot(e1, v1), _dot(e2, v2))
    w1, w2 = V - v1, V - v2
    Acc = _solve2(e1, e2, _dot(e1, a1) - _dot(w1, w1), _dot(e2, a2) - _dot(w2, w2))
    return P, V, Acc


# ----------------------------------------------------------------------- closed-form references
FB = dict(O=(0.0, 0.0), Q=(0.40, 0.0), crank=0.10, coupler=0.35, rocker=0.30)


def fourbar_reference(t, crank=FB["crank"], coupler=FB["coupler"], rocker=FB["rocker"], Q=FB["Q"], sign=+1.0,
                      theta0=0.0):
    """A and B of the four-bar O-A-B-Q, crank angle theta0 + 2t. sign = +1 is the open branch of the
    shipped file (B to the left of A -> Q, i.e. above the ground line at theta = 0)."""
    A = crank_state(t, crank, theta0=theta0)
    B = dyad(A, coupler, static(t, Q), rocker, sign)
    return A, B


def slider_reference(t, r=0.10, l=0.30, omega=OMEGA):
    """x_S = r cos th + sqrt(l^2 - r^2 sin^2 th) and its analytic first and second derivatives."""
    th = omega * np.asarray(t)
    s, c = np.sin(th), np.cos(th)
    D = np.sqrt(l * l - r * r * s * s)
    x = r * c + D
    xd = omega * (-r * s - r * r * s * c / D)
    xdd = omega**2 * (-r * c - r * r * (c * c - s * s) / D - r**4 * s * s * c * c / D**3)
    return x, xd, xdd


JANSEN_MM = dict(a=38.0, b=41.5, c=39.3, d=40.1, e=55.8, f=39.4, g=36.7, h=65.7, i=49.0, j=50.0, k=61.9,
                 l=7.8, m=15.0)
JANSEN = {k: v * 1e-3 for k, v in JANSEN_MM.items()}  # SI


def jansen_reference(t, n=JANSEN):
    """Jansen's linkage (his published dimensions) as a chain of dyads on the walking branch, each
    dyad's side given as the sign of cross(A2 - A1, P - A1) (+1: P to the left of A1 -> A2):
    U above the line P-C (right of C -> P), L below it (left of C -> P), T and K outboard, towards
    -x (left of P -> U and of L -> T), the foot below (left of L -> K)."""
    O = static(t, (0.0, 0.0))
    P = static(t, (-n["a"], -n["l"]))
    Cp = crank_state(t, n["m"])
    U = dyad(Cp, n["j"], P, n["b"], -1.0)
    L = dyad(Cp, n["k"], P, n["c"], +1.0)
    T = dyad(P, n["d"], U, n["e"], +1.0)
    Kn = dyad(L, n["g"], T, n["f"], +1.0)
    F = dyad(L, n["i"], Kn, n["h"], +1.0)
    return dict(O=O, P=P, C=Cp, U=U, L=L, T=T, K=Kn, foot=F)


JANSEN_BARS_MM = {  # Jansen's letter: (point, point, length in mm), every side of every body
    "m": ("O", "C", 15.0), "j": ("C", "U", 50.0), "k": ("C", "L", 61.9), "b": ("P", "U", 41.5),
    "c": ("P", "L", 39.3), "d": ("P", "T", 40.1), "e": ("U", "T", 55.8), "f": ("T", "K", 39.4),
    "g": ("L", "K", 36.7), "h": ("K", "foot", 65.7), "i": ("L", "foot", 49.0),
}
KINDS = ("position", "velocity", "acceleration")


def max_err(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))))


def yaml_num(x) -> str:
    return repr(float(x))


def fourbar_text(crank, coupler, rocker, ground, A, B, crank_deg0=0.0) -> str:
    """A four-bar O-A-B-Q (O at the origin, Q on +x) as a mechanism file, crank at 2 rad/s."""
    n = yaml_num
    return f"""\
schema_version: 1
name: fourbar_test
units: {{length: m, angle: deg, mass: kg}}
points:
  O: [0.0, 0.0]
  Q: [{n(ground)}, 0.0]
  A: [{n(A[0])}, {n(A[1])}]
  B: [{n(B[0])}, {n(B[1])}]
ground: [O, Q]
bodies:
  crank:   {{type: bar, points: [O, A], length: {n(crank)}, density: 1.0}}
  coupler: {{type: bar, points: [A, B], length: {n(coupler)}, density: 1.0}}
  rocker:  {{type: bar, points: [Q, B], length: {n(rocker)}, density: 1.0}}
joints:
  O: {{type: revolute, bodies: [ground, crank]}}
  A: {{type: revolute, bodies: [crank, coupler]}}
  B: {{type: revolute, bodies: [coupler, rocker]}}
  Q: {{type: revolute, bodies: [ground, rocker]}}
drivers:
  crank:
    type: rotational
    axle: O
    pin: A
    function: {{type: linear, value: {n(crank_deg0)}, rate: 114.59155902616465}}
analysis: {{type: kinematic, t_end: 3.141592653589793, dt: 0.001}}
"""


def uniform_part(ds):
    """Drop the final, shorter step that `time_grid` appends to end exactly at t_end, so that the
    remaining samples are equally spaced; returns (h, datasets)."""
    t = ds["time"]
    h = t[1] - t[0]
    n = len(t) if abs((t[-1] - t[-2]) - h) < 1e-12 else len(t) - 1
    cut = {k: v[:n] for k, v in ds.items() if np.ndim(v) >= 1 and len(v) == len(t)}
    assert np.ptp(np.diff(cut["time"])) < 1e-12
    return h, cut


# ===================================================================== 1. four-bar, closed form
def test_fourbar_B_against_closed_form_over_a_full_turn():
    out, ds = shipped("fourbar_crank_rocker")
    t = ds["time"]
    assert t[0] == 0.0 and t[-1] == pytest.approx(PERIOD, abs=1e-12)  # a full crank turn
    assert np.ptp(ds["drivers/crank/value"]) == pytest.approx(2 * math.pi, abs=1e-9)
    A, B = fourbar_reference(t)
    assert np.all(B[0][:, 1] > 0)  # the open branch: B above the ground line the whole turn
    errors = {}
    for i, kind in enumerate(KINDS):
        errors[f"A/{kind}"] = max_err(ds[f"points/A/{kind}"], A[i])
        errors[f"B/{kind}"] = max_err(ds[f"points/B/{kind}"], B[i])
    assert max(errors.values()) <= TOL, errors
    # the ground pivots stay put
    assert max_err(ds["points/Q/position"], static(t, FB["Q"])[0]) <= 1e-12
    assert np.abs(ds["points/Q/velocity"]).max() <= 1e-12


# ================================================================= 2. slider-crank, closed form
def test_slider_crank_S_against_closed_form_over_a_full_turn():
    out, ds = shipped("slider_crank")
    t = ds["time"]
    assert t[-1] == pytest.approx(PERIOD, abs=1e-12)
    x, xd, xdd = slider_reference(t)
    S = [ds[f"points/S/{kind}"] for kind in KINDS]
    assert S[0][0] == pytest.approx([0.40, 0.0], abs=1e-12)  # on the +x side at t = 0
    errors = {kind: max_err(s[:, 0], ref) for kind, s, ref in zip(KINDS, S, (x, xd, xdd), strict=True)}
    errors.update({f"{kind} y": float(np.abs(s[:, 1]).max()) for kind, s in zip(KINDS, S, strict=True)})
    assert max(errors.values()) <= TOL, errors
    A = crank_state(t, 0.10)
    assert max(max_err(ds[f"points/A/{k}"], A[i]) for i, k in enumerate(KINDS)) <= TOL


# ============================================================================ 3. Jansen
def test_jansen_bar_lengths_kept_over_a_turn():
    out, ds = shipped("theo_jansen")
    pos = {p: ds[f"points/{p}/position"] for p in ("O", "P", "C", "U", "L", "T", "K", "foot")}
    worst = {}
    for letter, (p, q, mm) in JANSEN_BARS_MM.items():
        d = np.hypot(*(pos[q] - pos[p]).T)
        worst[letter] = float(np.abs(d - mm * 1e-3).max())
    # a and l: the fixed pivot P at (-a, -l) from the crank axle O
    worst["a"] = float(np.abs(pos["P"][:, 0] - pos["O"][:, 0] + JANSEN["a"]).max())
    worst["l"] = float(np.abs(pos["P"][:, 1] - pos["O"][:, 1] + JANSEN["l"]).max())
    assert sorted(worst) == sorted(JANSEN_MM)  # all 13 holy numbers
    assert max(worst.values()) <= 1e-9, worst


def test_jansen_stride_and_lift():
    out, ds = shipped("theo_jansen")
    foot = ds["points/foot/position"] * 1e3  # mm
    assert np.ptp(foot[:, 0]) == pytest.approx(67.91, abs=0.01)  # stride
    assert np.ptp(foot[:, 1]) == pytest.approx(22.46, abs=0.01)  # lift
    assert foot[:, 0].min() == pytest.approx(-71.52, abs=0.01)
    assert foot[:, 0].max() == pytest.approx(-3.61, abs=0.01)
    assert foot[:, 1].min() == pytest.approx(-91.83, abs=0.01)
    assert foot[:, 1].max() == pytest.approx(-69.38, abs=0.01)
    theta = np.degrees(ds["drivers/crank/value"])
    assert theta[np.argmin(foot[:, 1])] == pytest.approx(329.0, abs=1.0)  # the lowest point


def test_jansen_against_an_independent_dyad_solution():
    out, ds = shipped("theo_jansen")
    ref = jansen_reference(ds["time"])
    errors = {f"{p}/{kind}": max_err(ds[f"points/{p}/{kind}"], ref[p][i])
              for p in ref for i, kind in enumerate(KINDS)}
    assert max(errors.values()) <= TOL, {k: v for k, v in errors.items() if v > TOL}
    # the stride and lift of the reference itself (not only the solver's) are Jansen's
    f = ref["foot"][0] * 1e3
    assert np.ptp(f[:, 0]) == pytest.approx(67.91, abs=0.01)
    assert np.ptp(f[:, 1]) == pytest.approx(22.46, abs=0.01)


def test_jansen_reference_solution_is_self_consistent():
    """The reference's dyad derivatives against high-order finite differences of its own positions,
    so a slip in `dyad` cannot hide behind an agreeing solver."""
    t = np.linspace(0.0, PERIOD, 97)
    ref = jansen_reference(t)
    # 6th-order central differences with step 1 ms: truncation ~ step^6 x^(7) / 140 and rounding
    # ~ 1e-16 |x| / step, both far below the bounds
    step = 1e-3
    w = {-3: -1 / 60, -2: 3 / 20, -1: -3 / 4, 1: 3 / 4, 2: -3 / 20, 3: 1 / 60}
    shifted = {k: jansen_reference(t + k * step) for k in w}
    for p in ("U", "L", "T", "K", "foot"):
        vel = sum(c * shifted[k][p][0] for k, c in w.items()) / step
        acc = sum(c * shifted[k][p][1] for k, c in w.items()) / step
        assert max_err(vel, ref[p][1]) <= 1e-9
        assert max_err(acc, ref[p][2]) <= 1e-8


# ================================================================= 4. central differences
# Accuracy the solver promises for its positions: Newton stops at a residual of 1e-12 per row (m),
# which with a Jacobian condition of at most ~100 puts q within ~1e-10 (m, or rad) of the exact
# pose; velocities, solved from those positions, then carry ~1e-9.
POSITION_NOISE = 1e-10
VELOCITY_NOISE = 1e-9


def _d1(y, s, h0):
    """Central first difference at spacing s h0, aligned with y[s:-s]."""
    return (y[2 * s:] - y[: -2 * s]) / (2 * s * h0)


def _d2(y, s, h0):
    return (y[2 * s:] - 2 * y[s:-s] + y[: -2 * s]) / (s * h0) ** 2


def _difference_errors(x, v, a, h0, s1=4, s2=10, sh=10):
    """Errors of v and a against central differences of the samples x (N, d) (spacing h0), each
    at two spacings H and 2H, as {(what, 1 or 2): (error, truncation bound, rounding allowance)}.

    Taylor: (x(t+H) - x(t-H)) / 2H = x' + H^2/6 x'''(xi), (x(t+H) - 2x(t) + x(t-H)) / H^2
    = x'' + H^2/12 x''''(xi), and (v(t+H) - v(t-H)) / 2H = a + H^2/6 x''''(xi). So the truncation
    error is at most H^2/6 max|x'''| (resp. H^2/12 and H^2/6 max|x''''|): O(H^2). max|x'''| and
    max|x''''| are estimated from third and fourth differences of the positions themselves on a
    10 ms stencil (accurate to O((10 ms)^2) ~ 1e-4 relative; the samples may also miss the true
    maximum by a little), and the bound takes twice that. To it is added what the solver's own
    position (velocity) accuracy can do to a difference: noise/H for a first difference,
    4 noise/H^2 for a second one. The spacings (4 ms for first differences, 10 ms for the second)
    keep those allowances below the truncation terms.
    """
    H = sh * h0
    d3 = (x[4 * sh:] - 2 * x[3 * sh:-sh] + 2 * x[sh:-3 * sh] - x[: -4 * sh]) / (2 * H**3)
    d4 = (x[4 * sh:] - 4 * x[3 * sh:-sh] + 6 * x[2 * sh:-2 * sh] - 4 * x[sh:-3 * sh] + x[: -4 * sh]) / H**4
    m3, m4 = np.abs(d3).max(axis=0), np.abs(d4).max(axis=0)
    out = {}
    for step in (1, 2):
        k1, k2 = s1 * step, s2 * step
        H1, H2 = k1 * h0, k2 * h0
        out[("velocity", step)] = (np.abs(_d1(x, k1, h0) - v[k1:-k1]).max(axis=0),
                                   2 * H1**2 / 6 * m3, POSITION_NOISE / H1)
        out[("acceleration", step)] = (np.abs(_d2(x, k2, h0) - a[k2:-k2]).max(axis=0),
                                       2 * H2**2 / 12 * m4, 4 * POSITION_NOISE / H2**2)
        out[("acceleration from velocity", step)] = (np.abs(_d1(v, k1, h0) - a[k1:-k1]).max(axis=0),
                                                     2 * H1**2 / 6 * m4, VELOCITY_NOISE / H1)
    return out


def _signals(ds):
    """(name, x, v, a) for every body and every point."""
    for key in ds:
        for prefix, (p, v, a) in (("points/", KINDS), ("bodies/", ("q", "qd", "qdd"))):
            if key.startswith(prefix) and key.endswith("/" + p):
                root = key[: -len(p)]
                yield root, ds[key], ds[root + v], ds[root + a]


@pytest.mark.parametrize("name", ["fourbar_crank_rocker", "slider_crank", "theo_jansen"])
def test_rates_against_central_differences(name):
    out, full = shipped(name)
    h0, ds = uniform_part(full)
    checked, ratios, failures = 0, 0, []
    for root, x, v, a in _signals(ds):
        errs = _difference_errors(x, v, a, h0)
        for (what, step), (err, trunc, noise) in errs.items():
            checked += 1
            if np.any(err > trunc + noise):
                failures.append(f"{root}{what} (spacing x{step}): error {err.max():.3g} > bound "
                                f"{(trunc + noise).max():.3g}")
            if step == 1:
                # O(H^2): doubling the spacing quadruples an error well above the rounding allowance
                # (>= 20x, and the allowance at 2H is smaller still, so the ratio is 4 (1 +- 0.07))
                big = err > 20 * noise
                ratio = errs[(what, 2)][0][big] / err[big]
                ratios += int(big.sum())
                if np.any(np.abs(ratio - 4.0) > 0.3):
                    failures.append(f"{root}{what}: error ratio at 2H / H is {ratio} (expected 4)")
    assert checked >= 2 * 3 * 3 * 2
    assert ratios >= 10  # the O(H^2) check did bite
    assert not failures, failures


# ============================================================================= 5. lock-up
# A non-Grashof four-bar (ground 0.4, crank = coupler = rocker = 0.3: s + l = 0.7 > p + q = 0.6)
# cannot turn its crank: the crank reaches its limit when |A - Q| = coupler + rocker, i.e.
# 0.3^2 + 0.4^2 - 2 (0.3)(0.4) cos th = 0.6^2, th = acos(-0.11 / 0.24) ~ 117.28 deg, t = th / 2.
LOCK = dict(crank=0.3, coupler=0.3, rocker=0.3, ground=0.4)
LOCK_THETA = math.acos((0.3**2 + 0.4**2 - 0.6**2) / (2 * 0.3 * 0.4))
LOCK_T = LOCK_THETA / OMEGA


def _lockup_text() -> str:
    A = (0.3, 0.0)
    B = (0.35, math.sqrt(0.3**2 - 0.05**2))  # |B - A| = |B - Q| = 0.3, above the ground line
    return fourbar_text(LOCK["crank"], LOCK["coupler"], LOCK["rocker"], LOCK["ground"], A, B)


def _message_time(text: str) -> float:
    m = re.search(r"t = ([0-9.eE+-]+) s", text)
    assert m, f"no time in the message: {text!r}"
    return float(m.group(1))


def _check_partial_lockup(t, pos_B, violation, message, details):
    joined = "\n".join([message, *details])
    assert "lock" in message.lower()
    # the time of the stop, and the crank angle there
    assert _message_time(message) == pytest.approx(LOCK_T, abs=2 * DT)
    m = re.search(r"crank = ([0-9.]+) deg", joined)
    assert m and float(m.group(1)) == pytest.approx(math.degrees(LOCK_THETA), abs=1.0)
    # the joints involved: at the toggle the coupler and rocker line up at B
    named = re.search(r"joints involved: (.*)", joined)
    assert named, joined
    names = {n.strip() for n in named.group(1).split(",")}
    assert "B" in names
    assert names <= {"O", "A", "B", "Q", "driver crank"}
    # the samples before the stop are kept, finite, assembled, and right
    assert len(t) > 0.9 * LOCK_T / DT
    assert t[-1] < LOCK_T and t[-1] >= LOCK_T - 3 * DT
    assert np.all(np.isfinite(pos_B))
    assert np.all(violation <= 1e-11)
    A, B = fourbar_reference(t, crank=0.3, coupler=0.3, rocker=0.3, Q=(0.4, 0.0))
    assert max_err(pos_B, B[0]) <= TOL


def test_non_grashof_fourbar_locks_up_via_execute():
    out, ds = run(_lockup_text(), "lockup", t_end=PERIOD, dt=DT)
    assert out.status == "lockup"
    assert out.exit_code != 0
    assert out.record.attrs["status"] == "lockup"
    t = ds["time"]
    assert len(t) == out.record.attrs["samples"]
    for kind in KINDS:
        assert np.all(np.isfinite(ds[f"points/B/{kind}"]))
    _check_partial_lockup(t, ds["points/B/position"], ds["constraint_violation"], out.message, out.details)
    # velocities kept with the partial trajectory are right too (relative: they grow at the toggle)
    A, B = fourbar_reference(t, crank=0.3, coupler=0.3, rocker=0.3, Q=(0.4, 0.0))
    for i, kind in enumerate(KINDS[1:], start=1):
        rel = np.abs(ds[f"points/B/{kind}"] - B[i]) / np.maximum(1.0, np.abs(B[i]))
        assert rel.max() <= TOL, kind


def test_non_grashof_fourbar_raises_lockup_error_via_solve_kinematics():
    model = compile_model(parse_spec(_lockup_text(), "<lockup>"))
    times = K.time_grid(PERIOD, DT)
    with pytest.raises(LockupError) as info:
        K.solve_kinematics(model, None, times)
    exc = info.value
    assert exc.status == "lockup"
    part = exc.partial
    assert part is not None and part.status == "lockup"
    assert np.array_equal(part.time, times[: len(part)])
    assert np.all(np.isfinite(part.q)) and np.all(np.isfinite(part.qd)) and np.all(np.isfinite(part.qdd))
    pos, vel, acc = C.point_kinematics(model, part.q, part.qd, part.qdd, model.point_body, model.point_local)
    viol, ang = C.violations(model, part.q, part.f)
    assert np.all(ang <= 1e-11)
    _check_partial_lockup(part.time, pos[:, model.point_index("B")], viol, exc.message, exc.details)


# A parallelogram (ground = coupler = 0.4, crank = rocker = 0.1) started at crank 90 deg reaches the
# change point at crank 180 deg (t = pi/4), where the parallelogram and anti-parallelogram branches
# cross. It must not slide silently onto the other branch.
def _parallelogram_text() -> str:
    return fourbar_text(0.1, 0.4, 0.1, 0.4, (0.0, 0.1), (0.4, 0.1), crank_deg0=90.0)


def _check_parallelogram_partial(t, A, B, message):
    t_change = (math.pi - math.pi / 2) / OMEGA
    assert len(t) > 0 and t[-1] <= t_change + 1e-12 and t[-1] >= t_change - 5 * DT
    assert _message_time(message) == pytest.approx(t_change, abs=2 * DT)
    # every sample kept is on the parallelogram branch: B - A is the ground vector
    assert max_err(B - A, np.tile([0.4, 0.0], (len(t), 1))) <= 1e-9
    ref_A = crank_state(t, 0.1, theta0=math.pi / 2)[0]
    assert max_err(A, ref_A) <= TOL


def test_parallelogram_through_its_change_point_does_not_switch_branch_silently():
    out, ds = run(_parallelogram_text(), "parallelogram", t_end=PERIOD, dt=DT)
    assert out.status in ("lockup", "branch_jump"), (out.status, out.message)
    assert out.exit_code != 0
    _check_parallelogram_partial(ds["time"], ds["points/A/position"], ds["points/B/position"], out.message)

    model = compile_model(parse_spec(_parallelogram_text(), "<parallelogram>"))
    with pytest.raises((LockupError, BranchJumpError)) as info:
        K.solve_kinematics(model, None, K.time_grid(PERIOD, DT))
    part = info.value.partial
    pos = C.point_kinematics(model, part.q, part.qd, part.qdd, model.point_body, model.point_local)[0]
    _check_parallelogram_partial(part.time, pos[:, model.point_index("A")], pos[:, model.point_index("B")],
                                 info.value.message)


# ======================================================= 6. assembly from a rough guess
JANSEN_NUDGE_MM = {"C": (0.0, 2.0), "U": (3.0, -2.0), "L": (-2.0, 3.0), "T": (2.5, 2.0), "K": (-3.0, -1.5),
                   "foot": (2.0, -3.0)}


def _nudge_points(text: str, nudge: dict[str, tuple[float, float]]) -> str:
    """Move named points of a mechanism file by the given amounts, editing the text itself."""
    done = set()

    def repl(m):
        name = m.group(2)
        if name not in nudge:
            return m.group(0)
        done.add(name)
        x, y = float(m.group(3)) + nudge[name][0], float(m.group(4)) + nudge[name][1]
        return f"{m.group(1)}{name}: [{x!r}, {y!r}]"

    out = re.sub(r"(?m)^(\s+)(\w+): \[(-?[0-9.]+), (-?[0-9.]+)\]", repl, text)
    assert done == set(nudge)
    return out


def test_jansen_assembles_from_a_rough_guess_on_the_same_branch():
    _, base = shipped("theo_jansen")
    text = _nudge_points(text_of("theo_jansen"), JANSEN_NUDGE_MM)
    assert text != text_of("theo_jansen")
    out, ds = run(text, "nudged", t_end=PERIOD, dt=DT)
    assert out.status == "ok", out.message
    ref = jansen_reference(ds["time"])
    points = [k for k in base if k.startswith("points/")]
    assert max(max_err(ds[k], base[k]) for k in points) <= 1e-9
    assert max_err(ds["points/foot/position"], ref["foot"][0]) <= TOL
    for p in ("U", "L", "T", "K"):
        assert max_err(ds[f"points/{p}/position"][0], ref[p][0][0]) <= TOL


def test_reference_pose_at_crank_180_continues_to_t0_on_its_branch(monkeypatch):
    """Klann-like: the file's pose has the crank at 180 deg, the driver starts at 0 deg."""
    (A, B) = (p[0][0] for p in fourbar_reference(np.array([math.pi / OMEGA])))  # theta = 180 deg
    assert A == pytest.approx([-0.1, 0.0], abs=1e-15) and B[1] > 0
    B_guess = (round(float(B[0]), 4), round(float(B[1]), 4))  # written to 0.1 mm: only a guess
    text = fourbar_text(0.10, 0.35, 0.30, 0.40, (-0.10, 0.0), B_guess)

    seen = []
    newton = K.newton

    def spy(model, ws, q, f, tol, max_iter):
        seen.append(float(f[0]))
        return newton(model, ws, q, f, tol, max_iter)

    monkeypatch.setattr(NR, "newton", spy)  # where the continuation finds it
    model = compile_model(parse_spec(text, "<crank180>"))
    K.initial_position(model, None)
    monkeypatch.undo()
    angles = np.degrees(seen)
    assert angles[0] == pytest.approx(180.0, abs=1e-9)  # assembled where the file puts the crank
    assert angles[-1] == pytest.approx(0.0, abs=1e-9)  # and continued to f(0)
    assert np.all(np.abs(np.diff(angles)) <= 5.0 + 1e-9)  # in steps of at most 5 degrees
    assert len(angles) >= 180 / 5 + 1

    out, ds = run(text, "crank180", t_end=PERIOD, dt=DT)
    assert out.status == "ok", out.message
    t = ds["time"]
    assert ds["points/A/position"][0] == pytest.approx([0.1, 0.0], abs=1e-12)  # crank at 0 deg at t = 0
    refA, refB = fourbar_reference(t)
    for i, kind in enumerate(KINDS):
        assert max_err(ds[f"points/B/{kind}"], refB[i]) <= TOL  # the open branch, all the turn
        assert max_err(ds[f"points/A/{kind}"], refA[i]) <= TOL


# ============================================================================== 7. units
def _jansen_in_metres(text: str) -> str:
    data = yaml.safe_load(text)
    assert data["units"]["length"] == "mm"
    data["units"]["length"] = "m"
    data["points"] = {k: [x / 1000.0 for x in v] for k, v in data["points"].items()}
    for body in data["bodies"].values():
        body["density"] = body["density"] * 1000.0  # kg/mm -> kg/m
        if "length" in body:
            body["length"] = body["length"] / 1000.0
        if "lengths" in body:
            body["lengths"] = [x / 1000.0 for x in body["lengths"]]
    return yaml.safe_dump(data, sort_keys=False)


def test_jansen_in_mm_and_in_m_give_identical_si_results():
    _, mm = shipped("theo_jansen")
    text_m = _jansen_in_metres(text_of("theo_jansen"))
    assert "mm" not in text_m.split("points:")[0]
    out, m = run(text_m, "metres", t_end=PERIOD, dt=DT)
    assert out.status == "ok", out.message
    keys = [k for k in mm if k.startswith(("points/", "bodies/")) or k.endswith("/value") or k == "time"]
    assert len(keys) > 40 and set(keys) <= set(m)
    errors = {k: max_err(m[k], mm[k]) for k in keys}
    assert max(errors.values()) <= 1e-12, {k: v for k, v in errors.items() if v > 1e-12}
    assert out.model.total_mass == pytest.approx(shipped("theo_jansen")[0].model.total_mass, rel=1e-14)


# ================================================================ 8. inclined translational joint
SLIDER_ANGLE = math.radians(30.0)
SLIDER_AXIS = np.array([math.cos(SLIDER_ANGLE), math.sin(SLIDER_ANGLE)])
SLIDER_BASE = np.array([0.0, -0.05])  # the axis passes through here (off the crank axle)


def _inclined_slider_position(A, l=0.30):
    """S = G + s e on the axis with |S - A| = l, on the far (+e) side."""
    w = SLIDER_BASE - A
    p = _dot(w, SLIDER_AXIS)
    s = -p + np.sqrt(p * p - _dot(w, w) + l * l)
    return SLIDER_BASE + s[..., None] * SLIDER_AXIS


def test_inclined_translational_joint_keeps_the_slider_on_its_axis():
    S0 = _inclined_slider_position(np.array([0.1, 0.0]))
    n = yaml_num
    text = f"""\
schema_version: 1
name: inclined_slider
units: {{length: m, angle: deg, mass: kg}}
points:
  O: [0.0, 0.0]
  A: [0.1, 0.0]
  S: [{n(S0[0])}, {n(S0[1])}]
ground: [O]
bodies:
  crank: {{type: bar, points: [O, A], length: 0.10, density: 1.0}}
  rod:   {{type: bar, points: [A, S], length: 0.30, density: 1.0}}
  block: {{type: rigid, points: [S], mass: 0.5, com: S, inertia: 0.0}}
joints:
  O: {{type: revolute, bodies: [ground, crank]}}
  A: {{type: revolute, bodies: [crank, rod]}}
  S: {{type: revolute, bodies: [block, rod]}}
  slide:
    type: translational
    point: S
    bodies: [ground, block]
    axis: [{n(SLIDER_AXIS[0])}, {n(SLIDER_AXIS[1])}]
drivers:
  crank:
    type: rotational
    axle: O
    pin: A
    function: {{type: linear, value: 0.0, rate: 114.59155902616465}}
"""
    out, ds = run(text, "inclined", t_end=PERIOD, dt=DT)
    assert out.status == "ok", out.message
    S, V, Acc = (ds[f"points/S/{k}"] for k in KINDS)
    normal = np.array([-SLIDER_AXIS[1], SLIDER_AXIS[0]])
    off_axis = {"position": np.abs((S - SLIDER_BASE) @ normal).max(), "velocity": np.abs(V @ normal).max(),
                "acceleration": np.abs(Acc @ normal).max()}
    assert max(off_axis.values()) <= 1e-12, off_axis
    assert np.abs(ds["bodies/block/q"][:, 2]).max() <= 1e-12  # no rotation of the block
    assert np.ptp((S - SLIDER_BASE) @ SLIDER_AXIS) > 0.19  # it does slide (stroke ~ 2 r)
    # and it is where the closed form puts it
    A = crank_state(ds["time"], 0.10)[0]
    assert max_err(S, _inclined_slider_position(A)) <= TOL


# ========================================== the same agreement, through the CLI and HDF5
def _references(name, t):
    if name == "theo_jansen":
        return {"foot": jansen_reference(t)["foot"]}
    if name == "fourbar_crank_rocker":
        return {"B": fourbar_reference(t)[1]}
    x, xd, xdd = slider_reference(t)
    return {"S": tuple(np.column_stack([c, np.zeros_like(c)]) for c in (x, xd, xdd))}


@pytest.mark.parametrize("name", ["theo_jansen", "fourbar_crank_rocker", "slider_crank"])
def test_simulate_writes_results_that_match_the_independent_solution(name, tmp_path):
    """`horseleg simulate FILE --analysis kinematic -o OUT.h5`, then /runs/*/points/<p>/* from the file."""
    h5py = pytest.importorskip("h5py")
    from typer.testing import CliRunner

    from horseleg_cli.cli.app import app

    out_file = tmp_path / f"{name}.h5"
    result = CliRunner().invoke(app, ["simulate", str(MECHANISMS / f"{name}.yaml"), "--analysis", "kinematic",
                                      "-o", str(out_file)])
    assert result.exit_code == 0, result.output
    with h5py.File(out_file, "r") as f:
        runs = list(f["runs"])
        assert len(runs) == 1
        g = f["runs"][runs[0]]
        assert g.attrs["status"] == "ok" and g.attrs["analysis"] == "kinematic"
        t = g["time"][()]
        assert t[-1] == pytest.approx(PERIOD, abs=1e-12)  # the file's default: one crank turn
        for p, ref in _references(name, t).items():
            for i, kind in enumerate(KINDS):
                ds = g[f"points/{p}/{kind}"]
                assert ds.attrs["unit"] == ("m", "m/s", "m/s^2")[i]
                assert max_err(ds[()], ref[i]) <= TOL, (p, kind)
