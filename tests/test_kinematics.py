"""Kinematic analysis against independent references (issue 2, part 8 and "How it will be checked").

Every reference here is computed inside the test, from the link lengths alone, by methods that share
nothing with the solver under test (which works in Nikravesh body coordinates with Newton-Raphson on
the full constraint set):

- closed forms (circle-circle intersection for the four-bar, the slider-crank formula), with
  velocities and accelerations from the differentiated loop-closure equations;
- for Jansen's linkage, a chain of circle-circle dyads (REFERENCE.md section 3) with the same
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
from horseleg_cli.errors import BranchJumpError, LockupError, NumericalError
from horseleg_cli.model.compile import compile_model
from horseleg_cli.runs.execute import RunOptions, RunRequest, execute
from horseleg_cli.spec.load import load_spec, parse_spec

MECHANISMS = Path(__file__).resolve().parents[1] / "mechanisms"
OMEGA = 2.0  # rad/s: every shipped crank (114.59155902616465 deg/s)
PERIOD = math.pi
DT = 1e-3
TOL = 1e-8  # SI, the bound against independent solutions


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


JANSEN_MM = dict(a=38.0, b=41.5, c=39.3, d=40.1, e=55.8, f=39.4, g=36.7, h=65.7, i=49.0, j=50.0, k=61.9, l=7.8,
                 m=15.0)
JANSEN = {k: v * 1e-3 for k, v in JANSEN_MM.items()}  # SI


def jansen_reference(t, n=JANSEN):
    """Jansen's linkage (REFERENCE.md section 3) as a chain of dyads on the walking branch, each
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


JANSEN_BARS_MM = {  # bar: (point, point, length in mm)
    "m": ("O", "C", 15.0), "j": ("C", "U", 50.0), "k": ("C", "L", 61.9), "b": ("P", "U", 41.5),
    "c": ("P", "L", 39.3), "d": ("P", "T", 40.1), "e": ("U", "T", 55.8), "f": ("T", "K", 39.4),
    "g": ("L", "K", 36.7), "h": ("K", "foot", 65.7), "i": ("L", "foot", 49.0),
}


def max_err(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))))
