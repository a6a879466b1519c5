"""The closed-form (constructive) solver: its decomposition, and its samples against Newton-Raphson
(`kinematics.solve_kinematics`) and against closed forms written here.

- every shipped mechanism decomposes and agrees with Newton at every driver level, positions,
  velocities and accelerations, to 1e-12 of its size (and of its rates' size);
- four-bar angles by the cosine law, the slider-crank's x = r cos th + sqrt(l^2 - (r sin th)^2),
  a slotted lever's angle, a point on two turning slots, a block pushed by a driven bar, Jansen's
  published foot path;
- random four-bars, slider-cranks and six-bars, many of which lock up part-way round: the same
  status at the same sample as Newton, and the lock-up names the dyad's joints;
- what does not decompose (a triad, a redundant link, a duplicated joint, a free pendulum) says where
  and why;
- a Jansen file drawn on its other knee branch stays on it;
- many parameter sets in one call equal one call per set to the bit, and Newton per set.
"""

from __future__ import annotations

import math
import re
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from test_kinematics import PERIOD, _lockup_text, _parallelogram_text, fourbar_text, slider_reference

from horseleg_cli.core import constraints as C
from horseleg_cli.core import constructive as CS
from horseleg_cli.core import jacobian as jac
from horseleg_cli.core import kinematics as K
from horseleg_cli.core.workspace import Workspace
from horseleg_cli.errors import BranchJumpError, LockupError, ModelError, NumericalError
from horseleg_cli.model.compile import compile_model
from horseleg_cli.model.decompose import DyadStep, decompose
from horseleg_cli.spec.load import parse_spec

ROOT = Path(__file__).resolve().parents[1]
MECHANISMS = ROOT / "mechanisms"
DT = 1e-3
OMEGA = 2.0  # rad/s, every crank here
TOL = 1e-12


def model_of(text: str, label: str = "<test>"):
    return compile_model(parse_spec(text, label))


@cache
def shipped_model(stem: str):
    path = MECHANISMS / f"{stem}.yaml"
    return compile_model(parse_spec(path.read_text(), str(path)))


def num(x) -> str:
    return repr(float(x))


def point_path(model, q: np.ndarray, name: str) -> np.ndarray:
    """(N, 2) global positions of a named point from coordinates q (N, n)."""
    i = model.point_index(name)
    b, (sx, sy) = int(model.point_body[i]), model.point_local[i]
    if b == model.n_bodies:
        return np.tile([sx, sy], (len(q), 1))
    x, y, phi = q[:, 3 * b], q[:, 3 * b + 1], q[:, 3 * b + 2]
    c, s = np.cos(phi), np.sin(phi)
    return np.stack([x + c * sx - s * sy, y + s * sx + c * sy], axis=-1)


def condition(model, q: np.ndarray, f: np.ndarray) -> np.ndarray:
    """2-norm condition number of the scaled Jacobian at every sample."""
    J = C.jacobian(model, q)
    return np.linalg.cond(jac.row_scales(model, f)[:, :, None] * J * jac.column_scale(model)[None, None, :])


def assert_agree(model, a, b, exact_rates: bool = True):
    """Positions to TOL of the mechanism's size (angles times it); rates to TOL of their size, or,
    next to a dead point (`exact_rates` False), to what the Jacobian's condition number kappa allows
    (a change of 1e-16 in a pose moves velocities by kappa and accelerations by kappa^2 times it)."""
    n = len(b.q)
    cs = jac.column_scale(model)
    assert np.max(np.abs(a.q[:n] - b.q[:n]) * cs, initial=0.0) <= TOL * model.length_scale
    kappa = np.ones(n) if exact_rates or not n else condition(model, b.q, b.f)
    for name, power in (("qd", 1), ("qdd", 2)):
        x, y = getattr(a, name)[:n] * cs, getattr(b, name)[:n] * cs
        size = max(1.0, np.max(np.abs(y), initial=0.0))
        assert np.all(np.abs(x - y).max(axis=1, initial=0.0) <= TOL * size * kappa**power), name


def run_both(model, times, functions=None):
    """(Newton's trajectory or its partial, its status, the constructive's, its status, the
    constructive's error or None)."""
    def one(fn):
        try:
            return fn(), "ok", None
        except NumericalError as exc:
            return exc.partial, exc.status, exc
    newton, ns, _ = one(lambda: K.solve_kinematics(model, None, times, functions, method="batched"))
    cons, cs, err = one(lambda: CS.ConstructiveSolver(model).solve(times, functions))
    return newton, ns, cons, cs, err


# ------------------------------------------------------------------ the shipped mechanisms
def shipped_cases():
    cases = []
    for path in sorted(MECHANISMS.glob("*.yaml")):
        m = shipped_model(path.stem)
        levels = [(d.name, lv) for d in m.drivers for lv in d.levels]
        cases += [(path.stem, lv) for lv in levels] or [(path.stem, None)]
    return cases


def test_the_cases_cover_every_shipped_file_and_level():
    cases = shipped_cases()
    assert {c[0] for c in cases} == {p.stem for p in MECHANISMS.glob("*.yaml")}
    for stem in ("horse_leg", "horse_leg_gait"):
        assert {lv for s, (_, lv) in ((s, lv) for s, lv in cases if lv) if s == stem} == {"min", "avg", "max"}


@pytest.mark.parametrize("stem, level", shipped_cases(), ids=lambda c: c if isinstance(c, str) else str(c))
def test_shipped_mechanisms_agree_with_newton(stem, level):
    model = shipped_model(stem)
    d = decompose(model)
    assert d.decomposable, d.message
    functions = model.functions
    if level is not None:
        name, lv = level
        functions = functions.with_constant(model.driver(name).column, model.driver(name).levels[lv])
    times = K.time_grid(PERIOD, DT)
    newton = K.solve_kinematics(model, None, times, functions, method="batched")
    cons = CS.ConstructiveSolver(model, d).solve(times, functions)
    assert_agree(model, cons, newton)
    # Newton's guard, from the constraint kernels with the angles' own cos and sin
    pos, ang = C.violations(model, cons.q, cons.f)
    assert pos.max() <= 1e-13 and ang.max() <= 1e-13
    assert cons.stats["method"] == "constructive"


def test_the_decomposition_reads_like_the_linkage():
    d = decompose(shipped_model("theo_jansen"))
    assert [s.kind for s in d.steps] == ["crank", "dyad", "dyad", "dyad"]
    assert [(s.point, s.pair) for s in d.steps[1:]] == [("U", "RRR"), ("L", "RRR"), ("K", "RRR")]
    out = d.as_dict()
    assert out["decomposable"] is True and out["steps"][1]["joints"] == ["U", "C", "P"]
    horse = decompose(shipped_model("horse_leg"))
    assert horse.steps[1].pair == "RR+L" and horse.steps[1].point == "B"  # the L3 bar and the coupler
    assert decompose(shipped_model("slider_crank")).steps[1].pair == "RRP"


# ------------------------------------------------------------------------ closed forms
def fourbar_by_cosine_law(theta, r, l, s, g, sign):
    """Crank angle theta -> (coupler angle, rocker angle) of the four-bar O-A-B-Q (O at the origin,
    Q = (g, 0)): with delta = |A - Q|, the angle at Q between Q->A and Q->B is
    acos((s^2 + delta^2 - l^2) / (2 s delta)); `sign` picks the side of Q->A that B is on."""
    ax, ay = r * np.cos(theta), r * np.sin(theta)
    delta = np.hypot(ax - g, ay)
    gamma = np.arccos((s * s + delta * delta - l * l) / (2 * s * delta))
    rocker = np.arctan2(ay, ax - g) + sign * gamma
    bx, by = g + s * np.cos(rocker), s * np.sin(rocker)
    return np.arctan2(by - ay, bx - ax), rocker


def test_fourbar_angles_by_the_cosine_law():
    model = shipped_model("fourbar_crank_rocker")
    r, l, s, g = 0.10, 0.35, 0.30, 0.40
    times = K.time_grid(PERIOD, DT)
    traj = CS.ConstructiveSolver(model).solve(times)
    b = {name: model.body_names.index(name) for name in ("crank", "coupler", "rocker")}
    # the body frames are the drawn bars' (placed by their lengths from their first point)
    bx, by = model.point_ref[model.point_index("B")]
    coupler0, rocker0 = math.atan2(by, bx - r), math.atan2(by, bx - g)
    sign = -1.0 if abs(fourbar_by_cosine_law(0.0, r, l, s, g, -1.0)[1] - rocker0) < 1e-3 else 1.0  # the drawn side
    theta = OMEGA * times
    coupler, rocker = fourbar_by_cosine_law(theta, r, l, s, g, sign)

    def wrapped(x):
        return np.angle(np.exp(1j * x))

    # body angles are 0 at the reference pose (crank 0)
    assert np.abs(wrapped(traj.q[:, 3 * b["crank"] + 2] - theta)).max() <= TOL
    assert np.abs(wrapped(traj.q[:, 3 * b["coupler"] + 2] - (coupler - coupler0))).max() <= 1e-11
    assert np.abs(wrapped(traj.q[:, 3 * b["rocker"] + 2] - (rocker - rocker0))).max() <= 1e-11
    # angular rates against central differences of the cosine law (truncation ~1e-10)
    h = 1e-5
    for name, k in (("coupler", 0), ("rocker", 1)):
        fwd = fourbar_by_cosine_law(theta + OMEGA * h, r, l, s, g, sign)[k]
        bwd = fourbar_by_cosine_law(theta - OMEGA * h, r, l, s, g, sign)[k]
        mid = fourbar_by_cosine_law(theta, r, l, s, g, sign)[k]
        w = wrapped(fwd - bwd) / (2 * h)
        al = wrapped(fwd - 2 * mid + bwd) / (h * h)
        assert np.abs(traj.qd[:, 3 * b[name] + 2] - w).max() <= 1e-8 * np.abs(w).max()
        assert np.abs(traj.qdd[:, 3 * b[name] + 2] - al).max() <= 1e-4 * np.abs(al).max()


def test_slider_crank_against_its_closed_form():
    model = shipped_model("slider_crank")
    times = K.time_grid(PERIOD, DT)
    traj = CS.ConstructiveSolver(model).solve(times)
    x, xd, xdd = slider_reference(times)  # x = r cos th + sqrt(l^2 - (r sin th)^2) and its derivatives
    block = 3 * model.body_names.index("block")
    assert np.abs(traj.q[:, block] - x).max() <= TOL
    assert np.abs(traj.qd[:, block] - xd).max() <= TOL
    assert np.abs(traj.qdd[:, block] - xdd).max() <= TOL
    assert np.abs(traj.q[:, block + 1 : block + 3]).max() == 0.0  # on its rail, not turning


def test_jansen_foot_path_is_the_published_one():
    """Jansen's numbers, each rounded to 0.01 mm: x from -71.52 to -3.61 mm, y from -91.83 to
    -69.38 mm; the lowest point near crank 329 deg; 43 % of the cycle within 1 mm of it (to 1 %)."""
    model = shipped_model("theo_jansen")
    d = decompose(model)
    theta = np.linspace(0.0, 2 * math.pi, 36001)[:-1]  # 0.01 deg
    f = theta[:, None]
    sol = CS.evaluate(d, CS.geometry(d, model), f, unwrap=False)
    assert sol.stop[0] == len(theta)
    foot = point_path(model, np.ascontiguousarray(sol.q[0]), "foot") * 1e3  # mm
    x, y = foot[:, 0], foot[:, 1]
    assert x.min() == pytest.approx(-71.52, abs=0.006) and x.max() == pytest.approx(-3.61, abs=0.006)
    assert y.min() == pytest.approx(-91.83, abs=0.006) and y.max() == pytest.approx(-69.38, abs=0.006)
    assert math.degrees(theta[np.argmin(y)]) == pytest.approx(329.0, abs=1.0)
    assert np.mean(y <= y.min() + 1.0) == pytest.approx(0.43, abs=0.005)


QUICK_RETURN = """
schema_version: 1
name: quick_return
units: {length: m, angle: deg, mass: kg}
points: {O: [0, 0], A: [0.1, 0], Q: [0, -0.3], C: [%s, %s]}
ground: [O, Q]
bodies:
  crank: {type: bar, points: [O, A], density: 1.0}
  lever: {type: bar, points: [Q, C], density: 1.0}
  block: {type: rigid, points: [A], mass: 0.2, com: A, inertia: 0.0}
joints:
  O: {type: revolute, bodies: [ground, crank]}
  A: {type: revolute, bodies: [crank, block]}
  Q: {type: revolute, bodies: [ground, lever]}
  slot: {type: translational, point: A, bodies: [lever, block], axis: [%s, %s]}
drivers:
  crank: {type: rotational, axle: O, pin: A, function: {type: linear, value: 0, rate: 114.59155902616465}}
"""


@pytest.mark.parametrize("towards", [1.0, -1.0], ids=["lever-through-A", "lever-away-from-A"])
def test_slotted_lever_turns_with_the_line_through_its_pins(towards):
    """A slotted lever pivoted at Q whose block is pinned to the crank pin A: its axis is the line
    Q-A, the lever pointing at A or (the other branch) away from it."""
    u = np.array([0.1, 0.3]) / math.hypot(0.1, 0.3) * towards
    C = np.array([0.0, -0.3]) + 0.5 * u
    model = model_of(QUICK_RETURN % (num(C[0]), num(C[1]), num(u[0]), num(u[1])))
    d = decompose(model)
    assert [s.kind for s in d.steps] == ["crank", "slotted"]
    times = K.time_grid(PERIOD, DT)
    newton, ns, cons, cs, _ = run_both(model, times)
    assert ns == cs == "ok"
    assert_agree(model, cons, newton)
    theta = OMEGA * times
    line = np.arctan2(0.1 * np.sin(theta) + 0.3, 0.1 * np.cos(theta))  # the angle of Q -> A
    lever = cons.q[:, 3 * model.body_names.index("lever") + 2]
    assert np.abs(np.angle(np.exp(1j * (lever - (line - math.atan2(0.3, 0.1)))))).max() <= TOL
    A, Q, tip = (point_path(model, cons.q, p) for p in ("A", "Q", "C"))
    assert np.all(np.sign(np.sum((tip - Q) * (A - Q), axis=1)) == towards)  # on the branch drawn


TWO_SLOTS = """
schema_version: 1
name: two_slots
units: {length: m, angle: rad, mass: kg}
points: {O1: [0, 0], O2: [1, 0], P1: [%s, %s], P2: [%s, %s], X: [%s, %s]}
ground: [O1, O2]
bodies:
  arm1: {type: bar, points: [O1, P1], density: 1.0}
  arm2: {type: bar, points: [O2, P2], density: 1.0}
  block1: {type: rigid, points: [X], mass: 0.1, com: X, inertia: 0.0}
  block2: {type: rigid, points: [X], mass: 0.1, com: X, inertia: 0.0}
joints:
  O1: {type: revolute, bodies: [ground, arm1]}
  O2: {type: revolute, bodies: [ground, arm2]}
  X: {type: revolute, bodies: [block1, block2]}
  slot1: {type: translational, point: X, bodies: [arm1, block1], axis: [%s, %s]}
  slot2: {type: translational, point: X, bodies: [arm2, block2], axis: [%s, %s]}
drivers:
  arm1: {type: rotational, axle: O1, pin: P1, function: {type: linear, value: 0.5, rate: 2.0}}
  arm2: {type: rotational, axle: O2, pin: P2, function: {type: linear, value: 2.1, rate: 2.0}}
"""


def test_a_point_on_two_turning_slots_is_where_their_lines_meet():
    """Two driven arms, each with a slot along it; the blocks in the slots are pinned together at X,
    which is where the two lines meet (two lines: the dyad's loci are both lines)."""
    a1, a2 = 0.5, 2.1
    u1, u2 = np.array([math.cos(a1), math.sin(a1)]), np.array([math.cos(a2), math.sin(a2)])
    # X = O1 + s u1 = O2 + t u2
    s_, _ = np.linalg.solve(np.column_stack([u1, -u2]), np.array([1.0, 0.0]))
    X = s_ * u1
    P1, P2 = 0.3 * u1, np.array([1.0, 0.0]) + 0.3 * u2
    model = model_of(TWO_SLOTS % tuple(num(v) for v in (*P1, *P2, *X, *u1, *u2)))
    d = decompose(model)
    assert d.steps[-1].pair == "RPP"
    times = K.time_grid(1.0, DT)
    newton, ns, cons, cs, _ = run_both(model, times)
    assert ns == cs == "ok"
    assert_agree(model, cons, newton)
    th1, th2 = a1 + 2 * times, a2 + 2 * times
    v1, v2 = np.stack([np.cos(th1), np.sin(th1)], -1), np.stack([np.cos(th2), np.sin(th2)], -1)
    det = v1[:, 0] * (-v2[:, 1]) + v2[:, 0] * v1[:, 1]
    s_t = (1.0 * (-v2[:, 1])) / det  # Cramer's rule for O1 + s v1 = O2 + t v2
    expected = s_t[:, None] * v1
    assert np.abs(point_path(model, cons.q, "X") - expected).max() <= TOL


PUSHED_BLOCK = """
schema_version: 1
name: pushed_block
units: {length: m, angle: rad, mass: kg}
points: {G: [0, 0.2], S: [%s, 0]}
ground: [G]
bodies:
  block: {type: rigid, points: [S], mass: 0.5, com: S, inertia: 0.01}
joints:
  rail: {type: translational, point: S, bodies: [ground, block], axis: [1, 0]}
drivers:
  ram: {type: distance, points: [G, S], function: {type: harmonic, mean: 0.3, amplitude: 0.05, omega: 3.0}}
"""


def test_a_block_pushed_along_its_rail_by_a_driven_bar():
    """A distance driver (a ram of length f(t)) from G = (0, 0.2) to a block on the x axis:
    x = sqrt(f^2 - 0.2^2), x' = f f' / x, x'' = (f'^2 + f f'' - x'^2) / x."""
    model = model_of(PUSHED_BLOCK % num(math.sqrt(0.3**2 - 0.2**2)))
    assert decompose(model).steps[0].pair == "RP+L"
    times = K.time_grid(2.0, DT)
    newton, ns, cons, cs, _ = run_both(model, times)
    assert ns == cs == "ok"
    assert_agree(model, cons, newton)
    f = 0.3 + 0.05 * np.sin(3 * times)
    fd, fdd = 0.15 * np.cos(3 * times), -0.45 * np.sin(3 * times)
    x = np.sqrt(f * f - 0.04)
    xd = f * fd / x
    xdd = (fd * fd + f * fdd - xd * xd) / x
    assert np.abs(cons.q[:, 0] - x).max() <= TOL
    assert np.abs(cons.qd[:, 0] - xd).max() <= TOL
    assert np.abs(cons.qdd[:, 0] - xdd).max() <= TOL


# ------------------------------------------------------------- random mechanisms, lock-ups
def circles(P1, r1, P2, r2, sign):
    """The point at r1 from P1 and r2 from P2 on the side `sign` of P1 -> P2, or None."""
    d = float(np.hypot(*(P2 - P1)))
    if not abs(r1 - r2) < d < r1 + r2:
        return None
    a = (d * d + r1 * r1 - r2 * r2) / (2 * d)
    u = (P2 - P1) / d
    return P1 + a * u + sign * math.sqrt(r1 * r1 - a * a) * np.array([-u[1], u[0]])


def random_fourbar(rng):
    r, l, s = rng.uniform(0.05, 0.5, 3)
    A = np.array([r, 0.0])
    B = circles(A, l, np.array([0.4, 0.0]), s, rng.choice([-1.0, 1.0]))
    return None if B is None else fourbar_text(r, l, s, 0.4, A, B)


def random_slider_crank(rng):
    """A crank and rod driving a block on a rail through (0, e) at an angle; the block on either
    side."""
    r, l = rng.uniform(0.05, 0.4, 2)
    e, angle, side = rng.uniform(-0.2, 0.2), math.radians(rng.uniform(-40, 40)), rng.choice([-1.0, 1.0])
    u = np.array([math.cos(angle), math.sin(angle)])
    w = np.array([0.0, e]) - np.array([r, 0.0])
    p = w @ u
    disc = p * p - w @ w + l * l
    if disc <= 0:
        return None
    S = np.array([0.0, e]) + (-p + side * math.sqrt(disc)) * u
    return f"""schema_version: 1
units: {{length: m, angle: deg, mass: kg}}
points: {{O: [0.0, 0.0], A: [{num(r)}, 0.0], S: [{num(S[0])}, {num(S[1])}]}}
ground: [O]
bodies:
  crank: {{type: bar, points: [O, A], density: 1.0}}
  rod: {{type: bar, points: [A, S], density: 1.0}}
  block: {{type: rigid, points: [S], mass: 0.5, com: S, inertia: 0.0}}
joints:
  O: {{type: revolute, bodies: [ground, crank]}}
  A: {{type: revolute, bodies: [crank, rod]}}
  S: {{type: revolute, bodies: [block, rod]}}
  slide: {{type: translational, point: S, bodies: [ground, block], axis: [{num(u[0])}, {num(u[1])}]}}
drivers:
  crank: {{type: rotational, axle: O, pin: A, function: {{type: linear, value: 0.0, rate: 114.59155902616465}}}}
"""


def random_sixbar(rng):
    """A four-bar O-A-B-Q whose coupler is a triangle A-B-E, and a dyad E-F-R to the ground."""
    r, l, s = rng.uniform(0.05, 0.4, 3)
    O, Q, A = np.zeros(2), np.array([0.4, 0.0]), np.array([r, 0.0])
    B = circles(A, l, Q, s, rng.choice([-1.0, 1.0]))
    if B is None:
        return None
    E = A + rng.uniform(-0.3, 0.3, 2)
    R = np.array([rng.uniform(-0.3, 0.7), rng.uniform(-0.4, 0.4)])
    F = circles(E, rng.uniform(0.1, 0.5), R, rng.uniform(0.1, 0.5), rng.choice([-1.0, 1.0]))
    if F is None:
        return None

    def p(v):
        return f"[{num(v[0])}, {num(v[1])}]"

    return f"""schema_version: 1
units: {{length: m, angle: deg, mass: kg}}
points: {{O: {p(O)}, Q: {p(Q)}, R: {p(R)}, A: {p(A)}, B: {p(B)}, E: {p(E)}, F: {p(F)}}}
ground: [O, Q, R]
bodies:
  crank: {{type: bar, points: [O, A], density: 1.0}}
  coupler: {{type: triangle, points: [A, B, E], density: 1.0}}
  rocker: {{type: bar, points: [Q, B], density: 1.0}}
  link: {{type: bar, points: [E, F], density: 1.0}}
  rocker2: {{type: bar, points: [R, F], density: 1.0}}
joints:
  O: {{type: revolute, bodies: [ground, crank]}}
  A: {{type: revolute, bodies: [crank, coupler]}}
  B: {{type: revolute, bodies: [coupler, rocker]}}
  Q: {{type: revolute, bodies: [ground, rocker]}}
  E: {{type: revolute, bodies: [coupler, link]}}
  F: {{type: revolute, bodies: [link, rocker2]}}
  R: {{type: revolute, bodies: [ground, rocker2]}}
drivers:
  crank: {{type: rotational, axle: O, pin: A, function: {{type: linear, value: 0.0, rate: 114.59155902616465}}}}
"""


def random_cases(make, seed: int, count: int):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        text = make(rng)
        if text is not None:
            out.append(text)
    return out


@pytest.mark.parametrize("make, seed", [(random_fourbar, 1), (random_slider_crank, 1), (random_sixbar, 1)],
                         ids=["fourbar", "slider_crank", "sixbar"])
def test_random_linkages_stop_where_newton_stops(make, seed):
    times = K.time_grid(PERIOD, DT)
    statuses = []
    for text in random_cases(make, seed, 12):
        model = model_of(text)
        newton, ns, cons, cs, err = run_both(model, times)
        statuses.append(ns)
        assert (cs, len(cons)) == (ns, len(newton)), (text, err and err.message)
        assert_agree(model, cons, newton, exact_rates=False)
        if err is not None:  # the stop names the dyad it happens in, and that dyad's joints
            point = re.search(r"the dyad at (\S+)", " ".join([err.message, *err.details])).group(1)
            step = next(s for s in decompose(model).steps if isinstance(s, DyadStep) and s.point == point)
            named = re.search(r"joints involved: (.*)", "\n".join(err.details))
            assert named and named.group(1).split(", ") == list(step.joints), err.details
    assert {"ok", "lockup", "branch_jump"} <= set(statuses)  # the cases do exercise every stop


def test_a_lockup_and_a_change_point_stop_as_newtons_do():
    times = K.time_grid(PERIOD, DT)
    model = model_of(_lockup_text())
    newton, ns, cons, cs, err = run_both(model, times)
    assert (ns, cs) == ("lockup", "lockup") and len(cons) == len(newton)
    assert isinstance(err, LockupError) and "the dyad at B does not close" in err.message
    assert err.details == ["joints involved: B, A, Q"]
    assert_agree(model, cons, newton, exact_rates=False)
    # a parallelogram reaching its change point: the two branches of the dyad at B cross
    model = model_of(_parallelogram_text())
    newton, ns, cons, cs, err = run_both(model, times)
    assert (ns, cs) == ("branch_jump", "branch_jump") and len(cons) == len(newton)
    assert isinstance(err, BranchJumpError) and "cross between" in err.message
    assert cons.status == "branch_jump" and cons.message == err.message


# --------------------------------------------------------------------- not decomposable
TRIAD = """
schema_version: 1
units: {length: m, angle: deg, mass: kg}
points: {O: [0, 0], A: [0.1, 0], Q1: [0.6, 0], Q2: [0.3, -0.5], D: [0.25, 0.35], E: [0.55, 0.4], F: [0.4, 0.1]}
ground: [O, Q1, Q2]
bodies:
  crank: {type: bar, points: [O, A], density: 1.0}
  plate: {type: triangle, points: [D, E, F], density: 1.0}
  bar_AD: {type: bar, points: [A, D], density: 1.0}
  bar_QE: {type: bar, points: [Q1, E], density: 1.0}
  bar_QF: {type: bar, points: [Q2, F], density: 1.0}
joints:
  O: {type: revolute, bodies: [ground, crank]}
  A: {type: revolute, bodies: [crank, bar_AD]}
  D: {type: revolute, bodies: [bar_AD, plate]}
  E: {type: revolute, bodies: [plate, bar_QE]}
  Q1: {type: revolute, bodies: [ground, bar_QE]}
  F: {type: revolute, bodies: [plate, bar_QF]}
  Q2: {type: revolute, bodies: [ground, bar_QF]}
drivers:
  crank: {type: rotational, axle: O, pin: A, function: {type: linear, value: 0, rate: 20}}
"""


def test_a_triad_is_named_where_the_decomposition_stops():
    """A plate held by three bars, one from the crank pin: an Assur group of class 3, fully driven
    (Newton solves it) but no chain of dyads."""
    model = model_of(TRIAD)
    d = decompose(model)
    assert not d.decomposable and d.reason == "triad"
    assert {"A", "Q1", "Q2"} <= set(d.joints) and {"D", "E", "F"} <= set(d.joints)
    assert set(d.bodies) == {"plate", "bar_AD", "bar_QE", "bar_QF"} and d.placed == ("crank",)
    assert "A, Q1, Q2" in d.message and "triad" in d.message
    assert d.as_dict()["reason"] == "triad"
    K.solve_kinematics(model, None, K.time_grid(0.05, DT))  # a mechanism Newton runs
    with pytest.raises(ModelError, match="no closed-form solution"):
        CS.ConstructiveSolver(model)


REDUNDANT = """
schema_version: 1
units: {length: m, angle: deg, mass: kg}
points: {O: [0, 0], A: [0, 0.1], Q: [0.4, 0], B: [0.4, 0.1], R: [0.8, 0], C: [0.8, 0.1]}
ground: [O, Q, R]
bodies:
  crank: {type: bar, points: [O, A], density: 1.0}
  coupler: {type: bar, points: [A, C, B], density: 1.0}
  rocker: {type: bar, points: [Q, B], density: 1.0}
  rocker2: {type: bar, points: [R, C], density: 1.0}
joints:
  O: {type: revolute, bodies: [ground, crank]}
  A: {type: revolute, bodies: [crank, coupler]}
  B: {type: revolute, bodies: [coupler, rocker]}
  Q: {type: revolute, bodies: [ground, rocker]}
  C: {type: revolute, bodies: [coupler, rocker2]}
  R: {type: revolute, bodies: [ground, rocker2]}
drivers:
  crank: {type: rotational, axle: O, pin: A, function: {type: linear, value: 90, rate: 20}}
"""


def test_a_redundant_link_and_a_duplicated_joint_are_over_constrained():
    d = decompose(model_of(REDUNDANT))  # a double parallelogram: the second rocker adds nothing
    assert not d.decomposable and d.reason == "over_constrained"
    assert set(d.joints) == {"C", "R"} and d.bodies == ("rocker2",)
    jansen = (MECHANISMS / "theo_jansen.yaml").read_text().replace(
        "  T: {type: revolute, bodies: [upper, bar_f]}",
        "  T: {type: revolute, bodies: [upper, bar_f]}\n  P2: {type: revolute, point: P, bodies: [ground, upper]}")
    d = decompose(model_of(jansen))
    assert not d.decomposable and d.reason == "over_constrained"
    assert d.joints == ("P2",) and set(d.bodies) == {"ground", "upper"} and "redundant" in d.message


def test_a_free_mechanism_has_degrees_of_freedom_left():
    path = ROOT / "tests" / "data" / "pendulum.yaml"
    d = decompose(compile_model(parse_spec(path.read_text(), str(path))))
    assert not d.decomposable and d.reason == "free" and d.joints == ("O",)
    assert "dynamic" in d.message


# ------------------------------------------------------------------ branches and parameter sets
def mirrored_jansen() -> str:
    """theo_jansen.yaml with the knee K (and the foot, rigidly) on the other side of the line L-T:
    the other assembly branch of the dyad at K, which assembles too."""
    text = (MECHANISMS / "theo_jansen.yaml").read_text()
    P = {m.group(1): np.array([float(m.group(2)), float(m.group(3))])
         for m in re.finditer(r"(?m)^  (\w+): \[(-?[0-9.]+), (-?[0-9.]+)\]", text)}
    L, T, Kn, F = P["L"], P["T"], P["K"], P["foot"]
    u = (T - L) / np.hypot(*(T - L))
    K2 = L + 2 * ((Kn - L) @ u) * u - (Kn - L)  # the reflection of K across L-T
    turn = math.atan2(*(K2 - L)[::-1]) - math.atan2(*(Kn - L)[::-1])
    c, s = math.cos(turn), math.sin(turn)
    F2 = L + np.array([[c, -s], [s, c]]) @ (F - L)  # the foot turned with the triangle about L
    for name, v in (("K", K2), ("foot", F2)):
        text = re.sub(rf"(?m)^  {name}: \[[^\]]*\]", f"  {name}: [{num(v[0])}, {num(v[1])}]", text)
    return text


def test_a_jansen_drawn_on_its_other_knee_branch_stays_on_it():
    times = K.time_grid(PERIOD, DT)
    shipped, other = shipped_model("theo_jansen"), model_of(mirrored_jansen())
    newton, ns, cons, cs, _ = run_both(other, times)
    assert ns == cs == "ok"
    assert_agree(other, cons, newton)

    def side(model, q):
        L, T, Kn = (point_path(model, q, p) for p in ("L", "T", "K"))
        return np.sign((T - L)[:, 0] * (Kn - L)[:, 1] - (T - L)[:, 1] * (Kn - L)[:, 0])

    drawn = side(shipped, CS.ConstructiveSolver(shipped).solve(times).q)
    assert np.all(drawn == drawn[0]) and np.all(side(other, cons.q) == -drawn[0])


def jittered_jansen(k: int, rng) -> str:
    text = (MECHANISMS / "theo_jansen.yaml").read_text()
    for length in ("15.0", "50.0", "61.9", "39.3", "39.4"):
        text = text.replace(f"length: {length},", f"length: {float(length) * (1 + rng.uniform(-0.02, 0.02))!r},")
    return text.replace("name: theo_jansen", f"name: jansen_{k}")


def test_parameter_sets_in_one_call_equal_one_call_each_and_newton():
    """Five Jansen legs with bars 2 % longer or shorter, one call for all (the last one locks up at
    its knee half-way round), against a call each and Newton each."""
    rng = np.random.default_rng(5)
    models = [model_of(jittered_jansen(k, rng)) for k in range(5)]
    d = decompose(models[0])
    times = K.time_grid(PERIOD, DT)
    F, Fd, Fdd = models[0].functions.evaluate(times)
    together = CS.solve_sets(d, models, F, Fd, Fdd, times=times)
    assert together.q.shape == (5, len(times), models[0].n_coords)
    assert list(together.stop) == [len(times)] * 4 + [1570] and together.failures[4].point == "K"
    assert not together.polished.any()  # every closed-form pose meets Newton's tolerance as it is
    for i, model in enumerate(models):
        alone = CS.solve_sets(d, [model], F, Fd, Fdd, times=times)
        for name in ("q", "qd", "qdd"):
            assert np.array_equal(getattr(together, name)[i], getattr(alone, name)[0], equal_nan=True), name
        assert together.stop[i] == alone.stop[0]
        assert repr(together.failures[i]) == repr(alone.failures[0])  # NaN conditioning: compare as text
        try:
            newton = K.solve_kinematics(model, None, times, method="batched")
        except LockupError as exc:
            newton = exc.partial
        assert len(newton) == together.stop[i]
        assert_agree(model, type("Run", (), {"q": together.q[i], "qd": together.qd[i], "qdd": together.qdd[i]}),
                     newton, exact_rates=i < 4)


def test_a_model_of_another_structure_is_refused():
    d = decompose(shipped_model("theo_jansen"))
    with pytest.raises(ValueError, match="structure"):
        CS.geometry(d, [shipped_model("klann")])


def test_the_guard_polishes_a_pose_that_misses_newtons_tolerance():
    model = shipped_model("fourbar_crank_rocker")
    times = K.time_grid(0.2, DT)
    F, Fd, Fdd = model.functions.evaluate(times)
    d = decompose(model)
    sol = CS.solve_sets(d, [model], F, Fd, Fdd)
    exact = np.array(sol.q[0])
    ws = Workspace(model).guard(len(times))
    rotors = np.empty((1, len(times), model.n_bodies + 1), complex)
    rotors[..., -1] = 1.0
    sol = CS.evaluate(d, CS.geometry(d, model), F, Fd, Fdd, rotor_out=rotors)
    sol.q[0, [3, 50], 1] += 1e-9  # two poses off by a nanometre
    ws.data.rotor[...] = rotors[0]
    polished, failed = CS.residual_guard(model, ws, sol, 0, F, Fd, Fdd, K.KinematicSettings())
    assert (polished, failed) == (2, None)
    assert np.abs(sol.q[0] - exact).max() <= 1e-13


# ------------------------------------------------------- the run: constructive against Newton
def _inverse_runs(text: str, file: str, level=None, t_end: float = PERIOD, dt: float = DT):
    """execute() of an inverse run by either solver: {method: outcome}."""
    from horseleg_cli.simulation.run import RunOptions, RunRequest, execute

    drivers = () if level is None else (level,)
    return {k: execute(RunRequest(text, file, 0, "run", RunOptions(analysis="inverse", t_end=t_end, dt=dt,
                                                                       kinematics=k), (), drivers))
            for k in ("newton", "constructive")}


def _assert_same_datasets(model, a: dict, b: dict, samples=slice(None)):
    """Every dataset of two records (at `samples`) to TOL of its own size (positions and angles to
    TOL of the mechanism's size; rates, efforts, reactions, energies to TOL of their largest value)."""
    assert a.keys() == b.keys()
    for key, (x, unit) in a.items():
        x, y = np.asarray(x, dtype=float), np.asarray(b[key][0], dtype=float)
        assert x.shape == y.shape and unit == b[key][1], key
        x, y = x[samples], y[samples]
        if key.endswith("violation"):  # round-off residuals of either solver
            assert max(np.max(x, initial=0.0), np.max(y, initial=0.0)) <= 1e-12, key
            continue
        size = model.length_scale if key.endswith(("/q", "/position", "/value", "/target")) else 1.0
        size = max(size, np.max(np.abs(y), initial=0.0))
        assert np.max(np.abs(x - y), initial=0.0) <= TOL * size, (key, float(np.max(np.abs(x - y))), size)


@pytest.mark.parametrize("stem, level", shipped_cases(), ids=lambda c: c if isinstance(c, str) else str(c))
def test_every_shipped_run_is_the_same_by_either_solver(stem, level):
    """simulate's inverse run of every shipped file at every driver level: the same positions,
    rates, driver efforts and joint reactions to TOL of their size, whichever solver runs it (`auto`
    takes the closed-form one for each of them)."""
    path = MECHANISMS / f"{stem}.yaml"
    level = None if level is None else (level[0], level[1])
    runs = _inverse_runs(path.read_text(), str(path), level)
    newton, cons = runs["newton"], runs["constructive"]
    assert newton.status == cons.status == "ok"
    assert (newton.record.attrs["kinematics"], cons.record.attrs["kinematics"]) == ("newton", "constructive")
    assert newton.trajectory.stats["method"] == "batched" and cons.trajectory.stats["method"] == "constructive"
    assert any(k.endswith("/effort") for k in cons.record.datasets)
    assert any(k.endswith("/reaction") for k in cons.record.datasets)
    _assert_same_datasets(newton.model, cons.record.datasets, newton.record.datasets)


def test_a_run_that_locks_up_stops_alike_by_either_solver():
    """The four-bar whose crank cannot turn fully, at each L3 level: the same status, at the same
    sample, with the same samples before it: the coordinates to what the conditioning allows
    (`assert_agree`), every dataset to TOL where the scaled Jacobian's condition number is under 100
    (next to the dead point efforts grow with it, and so do their round-off differences)."""
    from stopping_mechanisms import LOCKING

    model = model_of(LOCKING)
    statuses = set()
    for level in model.driver("L3").levels:
        runs = _inverse_runs(LOCKING, "locking.yaml", ("L3", level), t_end=3.0, dt=2e-3)
        newton, cons = runs["newton"], runs["constructive"]
        assert (cons.status, cons.record.attrs["samples"]) == (newton.status, newton.record.attrs["samples"])
        assert cons.exit_code == newton.exit_code
        statuses.add(cons.status)
        a, b = cons.trajectory, newton.trajectory
        assert_agree(model, a, b, exact_rates=False)
        calm = condition(model, b.q, b.f) <= 100.0
        _assert_same_datasets(model, cons.record.datasets, newton.record.datasets, calm)
    assert statuses - {"ok"}  # some level does stop


# ------------------------------------------------------ which solver a run gets, and why
def test_a_triad_falls_back_to_newton_and_validate_names_where_the_construction_stopped(tmp_path):
    """validate --json says which solver a mechanism gets and why; the triad's runs are Newton's (the
    results file says so), the others' the closed form's; forcing the closed form on the triad is a
    model error naming the joints."""
    import json

    from typer.testing import CliRunner

    from horseleg_cli.cli.app import app
    from horseleg_cli.errors import ExitCode

    runner = CliRunner()
    src = tmp_path / "triad.yaml"
    src.write_text(TRIAD)
    res = runner.invoke(app, ["validate", str(src), "--json", "--pose-only"])  # it locks up at 3 degrees of crank
    assert res.exit_code == 0, res.stderr
    report = json.loads(res.stdout)
    k = report["kinematics"]
    assert k["method"] == "newton" and k["reason"] == "triad"
    assert {"A", "Q1", "Q2"} <= set(k["joints"]) and "triad" in k["message"]
    import horseleg_cli as hl

    assert hl.load(src).kinematics == k  # the API's word is validate's
    text = runner.invoke(app, ["validate", str(src), "--pose-only"])
    line = next(x for x in text.stdout.splitlines() if "kinematics:" in x)
    assert "Newton-Raphson" in line and "triad" in line
    jansen = runner.invoke(app, ["validate", str(MECHANISMS / "theo_jansen.yaml"), "--json", "--pose-only"])
    k = json.loads(jansen.stdout)["kinematics"]
    assert k["method"] == "constructive" and k["message"] == ("crank at O, RRR dyad at U, RRR dyad at L, "
                                                              "RRR dyad at K")
    for source, forced, method in ((src, "auto", "newton"), (MECHANISMS / "theo_jansen.yaml", "auto", "constructive"),
                                   (MECHANISMS / "theo_jansen.yaml", "newton", "newton")):
        out = tmp_path / f"{method}.h5"
        res = runner.invoke(app, ["simulate", str(source), "--t-end", "0.1", "--kinematics", forced, "-o", str(out),
                                  "--force"])
        assert res.exit_code == 0, res.stderr
        info = json.loads(runner.invoke(app, ["info", str(out), "--json"]).stdout)
        assert info["runs"][0]["attrs"]["kinematics"] == method
        shown = runner.invoke(app, ["info", str(out)]).stdout
        assert {"newton": "kinematics: Newton-Raphson", "constructive": "kinematics: closed form"}[method] in shown
    res = runner.invoke(app, ["simulate", str(src), "--kinematics", "constructive", "-o", str(tmp_path / "x.h5")])
    assert res.exit_code == ExitCode.MODEL and "no closed-form solution" in res.stderr and "Q1" in res.stderr
    assert not (tmp_path / "x.h5").exists()


def test_a_coarse_grid_near_the_change_point_goes_round_as_newtons_batched_pass_does():
    """The four-bar with a crank of 0.24 (0.01 short of its change point) at 0.1 rad a sample: the
    three-sample extrapolation misses the pose by more than a quarter of the step at sample 2, far
    from any dead point (the transmission angle's sine is 0.49); Newton's batched pass, stepping from
    the rates, goes round, and so does the closed form."""
    from horseleg_cli.spec.load import Override

    path = MECHANISMS / "fourbar_crank_rocker.yaml"
    model = compile_model(parse_spec(path.read_text(), str(path), [Override("bodies.crank.length", 0.24)]))
    times = K.time_grid(math.pi, 0.05)
    newton, ns, cons, cs, err = run_both(model, times)
    assert (ns, cs) == ("ok", "ok") and len(cons) == len(newton) == len(times)
    assert_agree(model, cons, newton)
