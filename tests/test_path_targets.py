"""Path targets are evaluated at the reference's own instants, to round-off, whatever the run's time
step: the point's position between two samples is the Hermite polynomial through the positions,
velocities and accelerations of the samples around it.

Judged against closed forms of the point's motion at instants between the samples (never against
what the code printed before): the crank-rocker four-bar's B and the slider-crank's S
(mechanisms/), and the Hoekens straight-line linkage, whose true design must score at round-off
against its own exact path, so that `fit` can find it.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from typer.testing import CliRunner

from horseleg_cli.check import evaluate as C
from horseleg_cli.cli.app import app
from horseleg_cli.core.kinematics import hermite
from horseleg_cli.simulation.run import RunOptions, RunRequest, execute
from horseleg_cli.spec.load import read_text

ROOT = Path(__file__).resolve().parents[1]
FOURBAR = ROOT / "mechanisms" / "fourbar_crank_rocker.yaml"
SLIDER = ROOT / "mechanisms" / "slider_crank.yaml"
OMEGA = 2.0  # rad/s, every shipped crank (and the Hoekens file below)
runner = CliRunner()


def circle_intersection(A: np.ndarray, C: np.ndarray, ra: float, rc: float) -> np.ndarray:
    """(N, 2): the point at ra from A and rc from C, left of A -> C."""
    d = C - A
    L = np.hypot(d[:, 0], d[:, 1])
    u = d / L[:, None]
    n = np.stack([-u[:, 1], u[:, 0]], axis=1)
    x = (L * L + ra * ra - rc * rc) / (2 * L)
    return A + x[:, None] * u + np.sqrt(ra * ra - x * x)[:, None] * n


def crank_pin(t: np.ndarray, a: float) -> np.ndarray:
    return a * np.stack([np.cos(OMEGA * t), np.sin(OMEGA * t)], axis=1)


def fourbar_B(t: np.ndarray) -> np.ndarray:
    """The crank-rocker's B: ground O (0, 0) - Q (0.40, 0), crank 0.10, coupler 0.35, rocker 0.30."""
    A = crank_pin(t, 0.10)
    return circle_intersection(A, np.broadcast_to([0.40, 0.0], A.shape), 0.35, 0.30)


def slider_S(t: np.ndarray) -> np.ndarray:
    """The slider-crank's S on the x axis: crank 0.10, rod 0.30: x = a cos + sqrt(l^2 - a^2 sin^2)."""
    th = OMEGA * t
    return np.stack([0.10 * np.cos(th) + np.sqrt(0.09 - 0.01 * np.sin(th) ** 2), np.zeros_like(t)], axis=1)


# The Hoekens straight-line linkage (Hoekens' proportions, e.g. Wikipedia's "Hoekens linkage" and
# P. Scott's linkage notes): ground 2, crank 1, coupler 2.5, rocker 2.5, the coupler point P on the
# coupler's line at twice its length from the crank pin, here in metres. Crank axle O = (0, 0),
# rocker pivot Q = (2, 0); at t = 0 the crank pin is A = (1, 0), B (2.5 from both A and Q) is at
# (1.5, sqrt(2.5^2 - 0.5^2)) = (1.5, sqrt 6) above the ground line, and P = 2 B - A = (2, 2 sqrt 6).
# At crank angle 2 t: B = the circle intersection of radius 2.5 about A and Q, P = 2 B - A.
HOEKENS = f"""schema_version: 1
name: hoekens
units: {{length: m, angle: deg, mass: kg}}
points:
  O: [0.0, 0.0]
  Q: [2.0, 0.0]
  A: [1.0, 0.0]
  B: [1.5, {math.sqrt(6.0)!r}]
  P: [2.0, {2.0 * math.sqrt(6.0)!r}]
ground: [O, Q]
bodies:
  crank:   {{type: bar, points: [O, A], length: 1.0, density: 1.0}}
  coupler: {{type: bar, points: [A, B, P], length: 2.5, density: 1.0}}   # P rides at AP = 5
  rocker:  {{type: bar, points: [Q, B], length: 2.5, density: 1.0}}
joints:
  O: {{type: revolute, bodies: [ground, crank]}}
  A: {{type: revolute, bodies: [crank, coupler]}}
  B: {{type: revolute, bodies: [coupler, rocker]}}
  Q: {{type: revolute, bodies: [ground, rocker]}}
drivers:
  crank: {{type: rotational, axle: O, pin: A, function: {{type: linear, value: 0.0, rate: {math.degrees(OMEGA)!r}}}}}
end_effector: P
analysis: {{type: kinematic, t_end: {math.pi!r}, dt: 0.001}}
"""


def hoekens_P(t: np.ndarray, crank: float = 1.0, coupler: float = 2.5, rocker: float = 2.5) -> np.ndarray:
    A = crank_pin(t, crank)
    B = circle_intersection(A, np.broadcast_to([2.0, 0.0], A.shape), coupler, rocker)
    return A + 5.0 * (B - A) / coupler


def between_samples(dt: float, n: int = 3000) -> np.ndarray:
    """Instants over one crank period, none of them on the dt grid (seeded, so the test repeats)."""
    t = np.sort(np.random.default_rng(7).uniform(0.0, math.pi, n))
    on_grid = np.abs(t / dt - np.round(t / dt)) < 1e-6
    return np.concatenate([t[~on_grid], dt * (np.arange(int(math.pi / dt)) + 0.5)])


def interpolated(text: str, file: str, point: str, dt: float, t: np.ndarray) -> np.ndarray:
    """The point's positions at `t` as a path target reads them from a run at `dt` (its offsets
    from a reference at the origin)."""
    out = execute(RunRequest(text, file, 0, "x", RunOptions(analysis="kinematic", dt=dt)))
    assert out.status == "ok", out.message
    target = SimpleNamespace(path=SimpleNamespace(point=point))
    planned = C.PlannedTarget("path", "path", target, 0, "", "", reference=(t, np.zeros((len(t), 2))))
    return C.path_offsets(planned, C.RunData.from_record(out.record))


@pytest.mark.parametrize("dt", [0.02, 0.05])
@pytest.mark.parametrize("which", ["fourbar B", "slider S", "Hoekens P"])
def test_a_point_between_samples_is_its_closed_form_to_round_off(tmp_path, which, dt):
    file, point, exact = {"fourbar B": (FOURBAR, "B", fourbar_B), "slider S": (SLIDER, "S", slider_S),
                          "Hoekens P": (tmp_path / "hoekens.yaml", "P", hoekens_P)}[which]
    if which == "Hoekens P":
        file.write_text(HOEKENS)
    t = between_samples(dt)
    error = np.hypot(*(interpolated(read_text(file), str(file), point, dt, t) - exact(t)).T).max()
    # The error of the degree-11 Hermite polynomial, f^(12) / 12! prod (t - t_i)^3 over its four
    # samples, is about r (k omega dt)^12 / 3e9 for a point at r metres moving with harmonics up to
    # k. Measured: 2e-16 to 6e-15 m at dt 0.02, 8e-16 and 2e-15 m at dt 0.05 but 5e-11 m for the
    # Hoekens point (5 m out, strong harmonics; near the run's ends, where the four samples are on one
    # side). Linear interpolation is off by 3e-5 to 1.5e-3 m at dt 0.02, 2e-4 to 9e-3 m at 0.05.
    assert error <= 1e-9, error
    if dt == 0.02:
        assert error <= 1e-12, error  # round-off of numbers of a few metres, amplified a little


@pytest.mark.parametrize("nodes, degree, second", [(4, 11, True), (3, 8, True), (4, 7, False), (2, 5, True)])
def test_hermite_reproduces_every_polynomial_of_its_degree(nodes, degree, second):
    """r = 3 conditions a node with second rates (2 without) fix a polynomial of degree r nodes - 1
    over `nodes` nodes: it is reproduced exactly, on an uneven grid, in and beyond the middle."""
    rng = np.random.default_rng(degree)
    c = rng.normal(size=(degree + 1, 2))  # two coordinates, each a polynomial of `degree`
    p = [np.polynomial.Polynomial(c[:, k]) for k in range(2)]
    tn = np.cumsum(rng.uniform(0.5, 1.5, 9)) / 9
    ts = np.linspace(tn[0], tn[-1], 301)

    def values(f, t):
        return np.stack([f(q)(t) for q in p], axis=1)

    an = values(lambda q: q.deriv(2), tn) if second else None
    got = hermite(tn, values(lambda q: q, tn), values(lambda q: q.deriv(), tn), an, ts, nodes=nodes)
    want = values(lambda q: q, ts)
    assert np.abs(got - want).max() <= 1e-12 * np.abs(want).max()
    if nodes == 2:  # the closed-form quintic and the divided differences agree
        from horseleg_cli.core.newton import _hermite_stencil

        stencil = _hermite_stencil(tn, values(lambda q: q, tn), values(lambda q: q.deriv(), tn), an, ts, 2)
        assert np.abs(stencil - got).max() <= 1e-12 * np.abs(want).max()


def reference_csv(path: Path, t: np.ndarray, xy: np.ndarray) -> Path:
    rows = np.column_stack([t, xy]).tolist()  # floats, written with repr: every bit kept
    path.write_text("time,x,y\n" + "".join(f"{a!r},{b!r},{c!r}\n" for a, b, c in rows))
    return path


HOEKENS_TARGETS = """schema_version: 1
run: {dt: 0.02}
parameters:
  bodies.crank.length: [0.9, 1.1]
  bodies.coupler.length: [2.3, 2.7]
  bodies.rocker.length: [2.3, 2.7]
search: {method: local, polish_iterations: 12, compass_steps: 0}
targets:
  - name: straight-line path
    path: {point: P, reference: hoekens_path.csv}
    tolerance: 1.0e-6
"""


def test_the_true_hoekens_linkage_scores_round_off_against_its_exact_path_and_fit_finds_it(tmp_path):
    mech, targets = tmp_path / "hoekens.yaml", tmp_path / "t.yaml"
    mech.write_text(HOEKENS)
    targets.write_text(HOEKENS_TARGETS)
    t = np.linspace(0.013, math.pi - 0.013, 101)  # 101 instants, none on the 0.02 s grid of the runs
    assert np.all(np.abs(t / 0.02 - np.round(t / 0.02)) > 1e-3)
    reference_csv(tmp_path / "hoekens_path.csv", t, hoekens_P(t))
    res = runner.invoke(app, ["check", str(mech), "--targets", str(targets), "--json"])
    assert res.exit_code == 0, res.stdout + res.stderr
    (target,) = json.loads(res.stdout)["targets"]
    assert target["pass"] and target["got"] <= 1e-9, target

    # a start 2-3 % off in every length: least squares comes back to the true design and the
    # fitted file passes (with the path linearly interpolated the true design itself scored 1e-3 m,
    # and the fit stopped beside it, missing the target)
    start = tmp_path / "start.yaml"
    start.write_text(HOEKENS.replace("length: 1.0,", "length: 1.02,").replace("length: 2.5, density: 1.0}   #",
                                                                            "length: 2.44, density: 1.0}   #")
                     .replace("points: [Q, B], length: 2.5", "points: [Q, B], length: 2.56"))
    assert start.read_text().count("2.5,") == 0
    res = runner.invoke(app, ["fit", str(start), "--targets", str(targets), "-o", str(tmp_path / "f.yaml"), "--json"])
    assert res.exit_code == 0, res.stdout + res.stderr
    rep = json.loads(res.stdout)
    assert rep["targets"][0]["got"] <= 1e-9, rep["targets"]
    fitted = rep["parameters"]
    for path, true in (("bodies.crank.length", 1.0), ("bodies.coupler.length", 2.5), ("bodies.rocker.length", 2.5)):
        assert rep["start"][path] != pytest.approx(true, rel=0.01)
        assert fitted[path] == pytest.approx(true, abs=1e-9), (path, fitted)
