"""Closed-form kinematics of a decomposed linkage (`model.decompose`): positions, velocities and
accelerations of every sample at once, for one parameter set or many of the same topology.

The steps run in order over arrays of shape (S, N): S parameter sets (a sweep group, the candidates
of an optimiser's generation, finite-difference probes) by N samples (time instants). The topology
and the branch signs are the decomposition's; the geometry (`Geometry`: each set's arm table of
body-frame vectors, its rotational drivers' offsets) carries the set axis, and the driver values
f, f', f'' are (N, n_drivers), shared by the sets, or (S, N, n_drivers). No loop runs over samples
or sets, only over chunks of them that keep every array near CHUNK numbers (small arrays are reused
by the allocator, large ones cost a fresh page per 4 KB). Planar vectors are pairs of arrays (x, y),
which numpy evaluates several times faster than complex arrays.

Per step:
- positions: a crank turns its body to the driver's angle; a dyad intersects its two loci (two
  circles: X = c1 + a d + h R d, d = c2 - c1, a = 1/2 + (r1^2 - r2^2) / (2 |d|^2),
  h = s sqrt(r1^2 / |d|^2 - a^2), R the +90 degree turn, s the branch; a circle and a line: the foot
  of the perpendicular and the half chord; two lines: Cramer's rule); a slotted lever turns until its
  axis passes its block's pin. The bodies follow from X and a locus's centre (rotor (X - c)/(x - a),
  origin c - A a) or from X and the body's known angle;
- velocities and accelerations: each locus is one row of a 2 x 2 system for X' (and X''), the
  derivatives of |X - c|^2 = r^2 or n.(X - L0) = 0, solved by Cramer's rule; body rates follow from
  the rates of their two points. Exact, and several times cheaper than the batched LU of the whole
  Jacobian (benchmarks/constructive.py measures both);
- lock-up: the 2 x 2 system's determinant normalised by its rows is the sine of the angle at which
  the loci meet (a dyad's transmission angle). Where the loci stop meeting (NaN) or it falls below
  `KinematicSettings.lockup_rcond`, the threshold Newton applies to the scaled Jacobian's reciprocal
  condition number, a set's samples stop, naming the dyad's joints. With `times` (samples in time
  order) a determinant that falls to zero and rises again within one step stops them too: the dyad's
  two branches cross there (a parallelogram's change point) and a continuous motion would leave the
  drawn branch, a branch jump. So does, next to a dead point, the test of Newton's continuation
  (`_continuity`), so that both solvers stop a run at the same sample.
Body angles come from the rotors by atan2 and are continued along the samples by whole turns, from
the reference pose to the first sample too (`start_angles`), so they read as Newton's continued
angles; a crank's comes from its driver and a slider's from its guide.

`ConstructiveSolver` is the run-level entry point: the trajectory `kinematics.solve_kinematics`
gives, with Newton's residual guard (the constraint kernels' residual at every sample, scaled as
Newton scales it, below `KinematicSettings.tolerance`), a Newton polish of any sample that misses
it, and the same errors with the samples before a stop. `solve_sets` does the same for many
parameter sets of one topology.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from horseleg_cli.core import constraints as C
from horseleg_cli.core import jacobian as J
from horseleg_cli.core import newton as NR
from horseleg_cli.core.data import Trajectory, set_drivers, update_positions, update_velocities
from horseleg_cli.core.forces import evaluate_forces, mass_diagonal
from horseleg_cli.core.jacobian import solve_transposed
from horseleg_cli.core.workspace import GuardBuffers, Workspace, workspace_for
from horseleg_cli.errors import BranchJumpError, LockupError, ModelError, NumericalError, RunInterrupted
from horseleg_cli.model.compile import Model
from horseleg_cli.model.decompose import (
    CIRCLE,
    LINE,
    CrankStep,
    Decomposition,
    DyadStep,
    NotDecomposable,
    SlottedStep,
    structure_key,
)
from horseleg_cli.model.functions import DriverFunctions

__all__ = ["ConstructiveSolver", "Failure", "Geometry", "Solution", "evaluate", "geometry", "solve_sets",
           "start_angles"]

TWO_PI = 2.0 * math.pi
NEAR_DEAD_POINT = 8.0  # samples: where the continuation test can fire (`_continuity`)
MULTIPLIER_CHUNK = 1024  # samples per batched LU of the multipliers (`multipliers`)
CROSSING_SLACK = 1.05  # |D| / |D'| from both ends of a step adding up to at most this many steps: a crossing


# ----------------------------------------------------------------------------------- geometry
@dataclass(frozen=True)
class Geometry:
    """The parameter sets a decomposition is evaluated for: each set's arm table (the body-frame
    vectors of every joint, slider and driver point; model.arm_local) as x and y, and the offsets of
    its rotational drivers and translational joints."""

    x: np.ndarray  # (S, A)
    y: np.ndarray  # (S, A)
    offset: np.ndarray  # (S, rotational drivers)
    phi0: np.ndarray  # (S, translational joints)
    size: np.ndarray  # (S,) each set's characteristic size (model.length_scale), m

    @property
    def sets(self) -> int:
        return self.x.shape[0]

    def part(self, sets: slice) -> Geometry:
        """The geometry of some of the sets."""
        return Geometry(self.x[sets], self.y[sets], self.offset[sets], self.phi0[sets], self.size[sets])

    def vector(self, arm: int) -> tuple[np.ndarray, np.ndarray]:
        """Arm `arm` of every set, as (S, 1) columns."""
        return self.x[:, arm, None], self.y[:, arm, None]


def geometry(decomposition: Decomposition, models: Model | Sequence[Model]) -> Geometry:
    """The geometry of one model, or of several of the decomposition's structure (a set each)."""
    models = [models] if isinstance(models, Model) else list(models)
    for m in models:
        if structure_key(m) != decomposition.key:
            raise ValueError(f"model '{m.name}' does not have the structure the decomposition was read from")
    arm = np.stack([m.arm_local for m in models])
    return Geometry(np.ascontiguousarray(arm.real), np.ascontiguousarray(arm.imag),
                    np.stack([m.angle_drivers.offset for m in models]).reshape(len(models), -1),
                    np.stack([m.sliders.phi0 for m in models]).reshape(len(models), -1),
                    np.array([m.length_scale for m in models], dtype=float))


# ------------------------------------------------------------------------------ vector algebra
def _rot(c, s, x, y):
    """A(phi) (x, y) with c, s = cos, sin phi."""
    return c * x - s * y, s * x + c * y


def _minus(a, b):
    """a - b for vectors where either may be None (a zero rate)."""
    if b is None:
        return a
    if a is None:
        return -b[0], -b[1]
    return a[0] - b[0], a[1] - b[1]


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1]


def _cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


# ------------------------------------------------------------------------------- the body state
# ------------------------------------------------------------------------------- the body state
class _State:
    """Per body: the rotor (cos phi, sin phi), origin, angle and, when asked for, the rates (omega,
    origin velocity, alpha, origin acceleration), each (S, C) for the sets and samples of one chunk
    or broadcasting to it. The ground (index n_b) is fixed: its rates are None. The coordinates are
    written straight into `block` (orders, S, 3 n_b, C): [x, y, phi] of each body in rows. `carry`
    holds each body's angle at the last sample of the chunk before, to continue it across chunks."""

    def __init__(self, nb: int, order: int, unwrap: bool, block: np.ndarray, carry: dict):
        self.order, self.ground, self.unwrap = order, nb, unwrap
        self.block, self.carry = block, carry
        self.rotor: list = [None] * nb + [(1.0, 0.0)]
        self.origin: list = [None] * nb + [(0.0, 0.0)]
        self.phi: list = [None] * nb + [0.0]
        self.w: list = [None] * nb + [None]
        self.v: list = [None] * nb + [None]
        self.al: list = [None] * nb + [None]
        self.a: list = [None] * nb + [None]

    def point(self, b: int, s):
        """(position, velocity, acceleration, A s) of the point at body-frame vector s on body b."""
        if b == self.ground:
            return s, None, None, s
        c, sn = self.rotor[b]
        Rs = _rot(c, sn, *s)
        r = self.origin[b]
        p = (r[0] + Rs[0], r[1] + Rs[1])
        if self.order == 0:
            return p, None, None, Rs
        w, v = self.w[b], self.v[b]
        if w is None:  # a body that does not turn (a block on a fixed rail)
            return p, v, self.a[b] if self.order >= 2 else None, Rs
        pd = (v[0] - w * Rs[1], v[1] + w * Rs[0])
        if self.order == 1:
            return p, pd, None, Rs
        al, a, w2 = self.al[b], self.a[b], w * w
        pdd = (a[0] - al * Rs[1] - w2 * Rs[0], a[1] + al * Rs[0] - w2 * Rs[1])
        return p, pd, pdd, Rs

    def angle(self, b: int, rotor):
        """Body b's angle from its rotor, into its row of the block; continued along the samples
        (from the chunk before too) when `unwrap`: phi = atan2 + 2 pi T, the whole turns T counted
        from the jumps of atan2 by an integer sum, so a chunk's angles do not depend on where the
        chunks begin."""
        phi = np.arctan2(rotor[1], rotor[0], out=self.block[0, :, 3 * b + 2])
        if not self.unwrap:
            return phi
        prev = self.carry.get(b)  # (atan2, T) at the sample before the chunk
        first, turns = (phi[:, 0], 0.0) if prev is None else prev
        steady = np.all(np.abs(np.diff(phi, axis=-1)) < math.pi) and np.all(np.abs(phi[:, 0] - first) < math.pi)
        if steady and np.all(turns == 0.0):
            self.carry[b] = (phi[:, -1].copy(), np.zeros(phi.shape[0]))
            return phi
        jumps = np.round(np.diff(phi, axis=-1, prepend=np.reshape(first, (-1, 1))) / -TWO_PI)
        whole = np.cumsum(jumps, axis=-1) + np.reshape(turns, (-1, 1))  # NaN past a lock-up: harmless
        self.carry[b] = (phi[:, -1].copy(), whole[:, -1].copy())
        phi += TWO_PI * whole
        return phi

    def place(self, b: int, rotor, p, Rp, phi, pd=None, w=None, pdd=None, al=None):
        """Body b from the position p (and rates) of one of its points, A s = Rp, and its angle (None:
        `angle` has written it); a rate None is zero (w None: the body does not turn)."""
        rows = self.block[:, :, 3 * b : 3 * b + 3]
        self.rotor[b] = rotor
        self.origin[b] = (np.subtract(p[0], Rp[0], out=rows[0, :, 0]), np.subtract(p[1], Rp[1], out=rows[0, :, 1]))
        if phi is not None:
            rows[0, :, 2] = phi
        self.phi[b] = rows[0, :, 2]
        if self.order >= 1:
            rows[1, :, 2] = 0.0 if w is None else w
            self.w[b] = w
            if w is None:
                rows[1, :, 0], rows[1, :, 1] = pd
                self.v[b] = pd
            elif pd is None:
                self.v[b] = (np.multiply(w, Rp[1], out=rows[1, :, 0]), np.multiply(-w, Rp[0], out=rows[1, :, 1]))
            else:
                self.v[b] = (np.add(pd[0], w * Rp[1], out=rows[1, :, 0]),
                             np.subtract(pd[1], w * Rp[0], out=rows[1, :, 1]))
        if self.order >= 2:
            rows[2, :, 2] = 0.0 if al is None else al
            self.al[b] = al
            if w is None:
                rows[2, :, 0], rows[2, :, 1] = pdd
                self.a[b] = pdd
            else:
                w2 = w * w
                ax, ay = al * Rp[1] + w2 * Rp[0], w2 * Rp[1] - al * Rp[0]
                if pdd is not None:
                    ax, ay = np.add(pdd[0], ax, out=rows[2, :, 0]), np.add(pdd[1], ay, out=rows[2, :, 1])
                else:
                    rows[2, :, 0], rows[2, :, 1] = ax, ay
                self.a[b] = (rows[2, :, 0], rows[2, :, 1])


# ----------------------------------------------------------------------------------- the loci
class _Locus:
    """A dyad's locus at evaluation time: its row of the 2 x 2 systems for X' and X'' (its equation
    differentiated once and twice), and how it places its body from X."""

    def __init__(self, lo, st: _State, g: Geometry, f, fd, fdd):
        self.lo, self.kind = lo, lo.kind
        if lo.kind == LINE:
            self._line(lo, st, g)
            return
        self.c, self.cd, self.cdd, _ = st.point(lo.centre_body, g.vector(lo.centre_arm))
        self.rd = self.rdd = None
        if lo.kind == CIRCLE:
            ax, ay = g.vector(lo.anchor_arm)
            xx, xy = g.vector(lo.x_arm)
            ux, uy = xx - ax, xy - ay
            self.r2 = ux * ux + uy * uy
            self.r = np.sqrt(self.r2)
            self.inv_r2 = 1.0 / self.r2
            self.k = (ux * self.inv_r2, -uy * self.inv_r2)  # 1 / (x - a): the rotor is (X - c) k
            self.anchor = (ax, ay)
        else:  # a distance driver: a bar of length f(t)
            self.r = f[..., lo.column]
            self.r2 = self.r * self.r
            if st.order >= 1:
                self.rd = fd[..., lo.column]
            if st.order >= 2:
                self.rdd = fdd[..., lo.column]

    def _line(self, lo, st: _State, g: Geometry):
        """n.X = n.L0: n the axis normal (turning with the guide), L0 the placed body's joint point
        moved along this body, whose angle is known, from its own joint point to X."""
        k = lo.centre_body
        phi0 = g.phi0[:, lo.slider, None]
        turn = (np.cos(phi0), -np.sin(phi0) if lo.guide else np.sin(phi0))
        ck, sk = st.rotor[k]
        self.rotor = (ck * turn[0] - sk * turn[1], sk * turn[0] + ck * turn[1])
        guide = self.rotor if lo.guide else (ck, sk)
        self.n = _rot(*guide, *g.vector(lo.normal_arm))
        P, Pd, Pdd, _ = st.point(k, g.vector(lo.centre_arm))
        sx, sy = g.vector(lo.anchor_arm)
        self.x = g.vector(lo.x_arm)
        Rd = _rot(*self.rotor, sx - self.x[0], sy - self.x[1])
        self.L0 = (P[0] - Rd[0], P[1] - Rd[1])
        self.phi = st.phi[k] + (-phi0 if lo.guide else phi0)
        self.w, self.al = st.w[k], st.al[k]
        self.moving = k != st.ground
        if self.moving and st.order >= 1:
            w = self.w
            self.nd = (-w * self.n[1], w * self.n[0])
            self.L0d = (Pd[0] + w * Rd[1], Pd[1] - w * Rd[0])
            if st.order >= 2:
                al, w2 = self.al, w * w
                self.ndd = (-al * self.n[1] - w2 * self.n[0], al * self.n[0] - w2 * self.n[1])
                self.L0dd = (Pdd[0] + al * Rd[1] + w2 * Rd[0], Pdd[1] - al * Rd[0] + w2 * Rd[1])

    def row(self, X):
        return self.n if self.kind == LINE else (X[0] - self.c[0], X[1] - self.c[1])

    def row_rate(self, Xd):
        """The row's rate (None where it is constant)."""
        if self.kind == LINE:
            return self.nd if self.moving else None
        return _minus(Xd, self.cd)

    def velocity_rhs(self, X, e):
        if self.kind == LINE:
            return _dot(self.n, self.L0d) - _dot(self.nd, _minus(X, self.L0)) if self.moving else 0.0
        out = 0.0 if self.cd is None else _dot(e, self.cd)
        return out if self.rd is None else out + self.r * self.rd

    def acceleration_rhs(self, X, Xd, e, ed):
        if self.kind == LINE:
            if not self.moving:
                return 0.0
            return (_dot(self.n, self.L0dd) - _dot(self.ndd, _minus(X, self.L0))
                    - 2.0 * _dot(self.nd, _minus(Xd, self.L0d)))
        out = -_dot(ed, ed)
        if self.cdd is not None:
            out = out + _dot(e, self.cdd)
        return out if self.rd is None else out + self.r * self.rdd + self.rd * self.rd

    def place(self, st: _State, X, Xd, Xdd, e, ed):
        """Place the locus's body: from X and its angle (a line), or from X and the centre."""
        b = self.lo.body
        if b < 0:
            return
        if self.kind == LINE:
            st.place(b, self.rotor, X, _rot(*self.rotor, *self.x), self.phi, Xd, self.w, Xdd, self.al)
            return
        k = self.k
        rotor = (e[0] * k[0] - e[1] * k[1], e[0] * k[1] + e[1] * k[0])
        Ra = _rot(*rotor, *self.anchor)
        w = al = None
        if st.order >= 1:
            w = _cross(e, ed) * self.inv_r2  # e turns with the body
        if st.order >= 2:
            al = _cross(e, _minus(Xdd, self.cdd)) * self.inv_r2
        st.angle(b, rotor)
        st.place(b, rotor, self.c, Ra, None, self.cd, w, self.cdd, al)


# ----------------------------------------------------------------------------------- the steps
def _crank(s: CrankStep, st: _State, g: Geometry, f, fd, fdd) -> None:
    phi = st.phi[s.relative] + s.direction * (f[..., s.column] - g.offset[:, s.element, None])
    rotor = (np.cos(phi), np.sin(phi))
    c, cd, cdd, _ = st.point(s.centre_body, g.vector(s.centre_arm))
    w = al = None
    if st.order >= 1:
        w = s.direction * fd[..., s.column]
        if st.w[s.relative] is not None:
            w = w + st.w[s.relative]
    if st.order >= 2:
        al = s.direction * fdd[..., s.column]
        if st.al[s.relative] is not None:
            al = al + st.al[s.relative]
    st.place(s.body, rotor, c, _rot(*rotor, *g.vector(s.anchor_arm)), phi, cd, w, cdd, al)


def _dyad(s: DyadStep, st: _State, g: Geometry, f, fd, fdd):
    """Place the dyad's bodies. Returns (D, D', conditioning): the determinant of its 2 x 2 system,
    its rate (None without rates), and D normalised by its rows (NaN where the loci do not meet)."""
    l1, l2 = (_Locus(lo, st, g, f, fd, fdd) for lo in s.loci)
    k1, k2 = l1.kind, l2.kind
    if k1 != LINE and k2 != LINE:  # two circles
        (x1, y1), (x2, y2) = l1.c, l2.c
        dx, dy = x2 - x1, y2 - y1
        inv = 1.0 / (dx * dx + dy * dy)
        a = 0.5 + (0.5 * (l1.r2 - l2.r2)) * inv
        h = s.sign * np.sqrt(l1.r2 * inv - a * a)
        X = (x1 + a * dx - h * dy, y1 + a * dy + h * dx)
        norm = l1.r * l2.r
    elif k1 == LINE and k2 == LINE:
        n1, n2 = l1.n, l2.n
        rho1, rho2 = _dot(n1, l1.L0), _dot(n2, l2.L0)
        inv = 1.0 / _cross(n1, n2)
        X = ((rho1 * n2[1] - rho2 * n1[1]) * inv, (rho2 * n1[0] - rho1 * n2[0]) * inv)
        norm = 1.0
    else:  # a circle and a line: the foot of the perpendicular from the centre, and the half chord
        ci, li = (l1, l2) if k2 == LINE else (l2, l1)
        (nx, ny), (cx, cy) = li.n, ci.c
        off = nx * (li.L0[0] - cx) + ny * (li.L0[1] - cy)
        half = s.sign * np.sqrt(ci.r2 - off * off)
        X = (cx + off * nx - half * ny, cy + off * ny + half * nx)
        norm = ci.r
    e1, e2 = l1.row(X), l2.row(X)
    D = _cross(e1, e2)
    cond = np.abs(D) / norm
    Xd = Xdd = Dd = ed1 = ed2 = None
    if st.order >= 1:
        inv_D = 1.0 / D
        b1, b2 = l1.velocity_rhs(X, e1), l2.velocity_rhs(X, e2)
        Xd = ((b1 * e2[1] - b2 * e1[1]) * inv_D, (b2 * e1[0] - b1 * e2[0]) * inv_D)
        ed1, ed2 = l1.row_rate(Xd), l2.row_rate(Xd)
        Dd = (0.0 if ed1 is None else _cross(ed1, e2)) + (0.0 if ed2 is None else _cross(e1, ed2))
        if st.order >= 2:
            c1, c2 = l1.acceleration_rhs(X, Xd, e1, ed1), l2.acceleration_rhs(X, Xd, e2, ed2)
            Xdd = ((c1 * e2[1] - c2 * e1[1]) * inv_D, (c2 * e1[0] - c1 * e2[0]) * inv_D)
    l1.place(st, X, Xd, Xdd, e1, ed1)
    l2.place(st, X, Xd, Xdd, e2, ed2)
    return D, Dd, cond


def _slotted(s: SlottedStep, st: _State, g: Geometry):
    """The lever's rotor R from Re(conj(m) w) = -c, m = R n' its axis normal, w from the lever's pin
    to the block's, c the offset of the block's pin from the axis; then both bodies from their pins
    and angles. Returns (D, D', conditioning) as `_dyad` does, D = Im(conj(m) w)."""
    si, sj, ni = (g.x[:, k, None] + 1j * g.y[:, k, None] for k in s.arms)
    (kg, kg_arm, g_arm), (kb, kb_arm, b_arm) = s.guide_anchor, s.slider_anchor
    ag, ab = (g.x[:, k, None] + 1j * g.y[:, k, None] for k in (g_arm, b_arm))
    phi0 = g.phi0[:, s.element, None]
    c = (ni.conjugate() * (np.exp(1j * phi0) * (sj - ab) - (si - ag))).real  # per set: complex is cheap here
    Pa, Pad, Padd, _ = st.point(kg, g.vector(kg_arm))
    Pb, Pbd, Pbdd, _ = st.point(kb, g.vector(kb_arm))
    w = (Pb[0] - Pa[0], Pb[1] - Pa[1])
    wn = np.hypot(*w)
    cos_a = -c / wn
    sin_a = np.sqrt(1.0 - cos_a * cos_a)
    # R = (w / |w|) conj(n') (cos A - i s sin A)
    nx, ny = ni.real, ni.imag
    tx, ty = nx * cos_a - s.sign * ny * sin_a, -s.sign * nx * sin_a - ny * cos_a
    ux, uy = w[0] / wn, w[1] / wn
    rotor = (ux * tx - uy * ty, ux * ty + uy * tx)
    m = _rot(*rotor, nx, ny)
    D = s.sign * wn * sin_a
    phi = st.angle(s.guide, rotor)
    turn = (np.cos(phi0), np.sin(phi0))
    block = (rotor[0] * turn[0] - rotor[1] * turn[1], rotor[1] * turn[0] + rotor[0] * turn[1])
    th_d = th_dd = Dd = None
    if st.order >= 1:
        wd = _minus(Pbd, Pad)
        wd = (0.0 * wn, 0.0 * wn) if wd is None else wd
        mxw = _cross(m, wd)
        th_d = -_dot(m, wd) / D
        Dd = th_d * c + mxw
        if st.order >= 2:
            wdd = _minus(Pbdd, Padd)
            mw = 0.0 if wdd is None else _dot(m, wdd)
            th_dd = (-th_d * th_d * c - 2.0 * th_d * mxw - mw) / D
    st.place(s.guide, rotor, Pa, _rot(*rotor, ag.real, ag.imag), None, Pad, th_d, Padd, th_dd)
    st.place(s.slider, block, Pb, _rot(*block, ab.real, ab.imag), phi + phi0, Pbd, th_d, Pbdd, th_dd)
    return D, Dd, sin_a


# ------------------------------------------------------------------------------ the evaluation
# ------------------------------------------------------------------------------ the evaluation
CHUNK = 8192  # elements of an array of the evaluation: small arrays are reused by the allocator,
# large ones are mapped afresh, and on a virtual machine a fresh page costs more than the arithmetic on it


@dataclass
class Failure:
    """Where and why a parameter set's samples stop, at `sample` (the first sample not valid), in
    step `step` (-1: the residual guard's Newton polish failed). `kind` is "lockup" (`cause`
    "apart": the dyad's loci stop meeting; "singular": they meet at an angle whose sine is under the
    threshold; "newton": the polish did not converge) or "branch_jump" ("crossing": the dyad's two
    branches cross between two samples; "continuity": the pose moved further from its extrapolation
    from the samples before than Newton's continuation accepts, as it does next to a dead point)."""

    kind: str
    cause: str
    sample: int
    step: int
    point: str  # the step's point (a dyad's X, a slotted lever's joint)
    joints: tuple[str, ...]  # the step's joints and drivers
    conditioning: float  # the step's conditioning at `sample` (NaN: its loci do not meet)
    moved: tuple[float, float] = (0.0, 0.0)  # "continuity": (distance from the extrapolation, step), m


@dataclass
class Solution:
    """Coordinates (S, N, n) of S parameter sets at N samples (views of one block laid out
    (S, n, N): each set's (N, n) array is Fortran-ordered). Rows at and after a set's `stop` are
    not valid (NaN past a lock-up)."""

    q: np.ndarray
    qd: np.ndarray | None
    qdd: np.ndarray | None
    stop: np.ndarray  # (S,): samples [0, stop) are valid
    failures: list[Failure | None]  # per set
    polished: np.ndarray | None = None  # (S,) samples the residual guard had Newton polish (solve_sets)
    lam: np.ndarray | None = None  # (S, N, m) the multipliers of inverse dynamics (solve_sets with gravity)


class _Stops:
    """The first failing sample of every set, and why; a later event never replaces an earlier one,
    and of two at one sample the first recorded stays (lock-ups are recorded first, as Newton tests
    them first)."""

    def __init__(self, decomposition: Decomposition, S: int, N: int):
        self.decomposition = decomposition
        self.stop = np.full(S, N)
        self.failures: list[Failure | None] = [None] * S

    def record(self, i: int, k: int, j: int, kind: str, cause: str, cond: float, moved=(0.0, 0.0)) -> None:
        if k < self.stop[i]:
            step = self.decomposition.steps[j]
            point = step.point if isinstance(step, DyadStep) else step.joints[0]
            self.stop[i] = k
            self.failures[i] = Failure(kind, cause, int(k), j, point, step.joints, cond, moved)


def _driver_values(x, S: int) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.ndim == 3 and x.shape[0] not in (1, S):
        raise ValueError(f"driver values of {x.shape[0]} sets for a geometry of {S}")
    return x


def _part(x, sets: slice, samples: slice):
    """Driver values of some sets and samples (values shared by the sets have no set axis)."""
    if x is None:
        return None
    return x[sets, samples] if x.ndim == 3 and x.shape[0] > 1 else x[..., samples, :]


def evaluate(decomposition: Decomposition, geom: Geometry, f, fd=None, fdd=None, *, times=None,
             lockup: float = NR.KinematicSettings.lockup_rcond, branch_ratio: float | None = None,
             unwrap: bool = True, angles: np.ndarray | None = None, out: np.ndarray | None = None,
             rotor_out: np.ndarray | None = None) -> Solution:
    """Every step for every set and sample (module docstring), in chunks of sets and samples whose
    arrays hold about CHUNK numbers. f, fd, fdd: (N, n_drivers), or (S, N, n_drivers); without fd
    only positions, without fdd no accelerations. With `times` (N,), increasing, a set also stops
    where a dyad's branches cross between samples (given fd) and, given `branch_ratio`, where
    Newton's continuation would stop (`_continuity`); `unwrap` continues body angles along the
    samples (samples in time order), from `angles` (S, n_b) when given: the continued body angles
    at a pose just before sample 0 (`ConstructiveSolver` continues them from the reference pose, as
    Newton's assembly does). `out`: the (orders, S, n, N) block to write the coordinates in
    (a fresh one by default); `rotor_out`: an (S, N, n_b + 1) complex array to receive cos + i sin
    of every body angle (the ground's entries are left as they are)."""
    S = geom.sets
    f = _driver_values(f, S)
    order = 0 if fd is None else (1 if fdd is None else 2)
    fd = None if fd is None else _driver_values(fd, S)
    fdd = None if fdd is None else _driver_values(fdd, S)
    nb, N = decomposition.n_bodies, f.shape[-2]
    block = np.empty((order + 1, S, 3 * nb, N)) if out is None else out
    stops = _Stops(decomposition, S, N)
    times = None if times is None else np.asarray(times, dtype=float)
    sets_per = min(S, CHUNK)
    samples_per = max(3, CHUNK // sets_per)
    weights = _extrapolation_weights(times) if branch_ratio is not None and times is not None else None
    if weights is not None and order == 0:
        raise ValueError("the continuation's stops need the velocities (fd)")
    with np.errstate(invalid="ignore", divide="ignore"):
        for s0 in range(0, S, sets_per):
            sets = slice(s0, min(S, s0 + sets_per))
            g = geom.part(sets)
            carry: dict = {} if angles is None else _carry_of(np.asarray(angles, dtype=float)[sets])
            for a in range(0, N, samples_per):
                samples = slice(a, min(N, a + samples_per))
                st = _State(nb, order, unwrap, block[:, sets, :, samples], carry)
                checks = []
                fc, fdc, fddc = (_part(x, sets, samples) for x in (f, fd, fdd))
                for j, step in enumerate(decomposition.steps):
                    if isinstance(step, CrankStep):
                        _crank(step, st, g, fc, fdc, fddc)
                    elif isinstance(step, DyadStep):
                        checks.append((j, *_dyad(step, st, g, fc, fdc, fddc)))
                    else:
                        checks.append((j, *_slotted(step, st, g)))
                _lockups(checks, stops, s0, a, lockup)
                if times is not None and order >= 1:
                    nearest = _crossings(checks, stops, s0, a, times, carry)
                    if weights is not None and nearest is not None:
                        _continuity(block, sets, samples, times, weights, branch_ratio, g.size, nearest, checks,
                                    stops, s0)
                if rotor_out is not None:
                    for b in range(nb):
                        rotor_out.real[sets, samples, b], rotor_out.imag[sets, samples, b] = st.rotor[b]
    views = [block[k].transpose(0, 2, 1) for k in range(order + 1)]
    q, qd, qdd = views + [None] * (2 - order)
    return Solution(q, qd, qdd, stops.stop, stops.failures)


def _carry_of(angles: np.ndarray) -> dict:
    """The unwrapping state (atan2, whole turns) per body of continued angles (S, n_b)."""
    raw = np.arctan2(np.sin(angles), np.cos(angles))
    turns = np.round((angles - raw) / TWO_PI)
    return {b: (raw[:, b], turns[:, b]) for b in range(angles.shape[1])}


def _lockups(checks, stops: _Stops, s0: int, a: int, lockup: float) -> None:
    """Samples of the chunk where a step's conditioning is under `lockup` (or NaN: apart)."""
    worst = None
    for _, _, _, cond in checks:
        worst = cond if worst is None else np.minimum(worst, cond)  # NaN propagates
    if worst is None:
        return
    bad = np.broadcast_to(~(worst >= lockup), np.broadcast_shapes(*(np.shape(c[3]) for c in checks)))
    for i in np.flatnonzero(bad.any(axis=-1)):
        k = int(bad[i].argmax())
        for j, _, _, cond in checks:
            c = float(np.broadcast_to(cond, bad.shape)[i, k])
            if not c >= lockup:
                stops.record(s0 + i, a + k, j, "lockup", "singular" if c == c else "apart", c)
                break


def _crossings(checks, stops: _Stops, s0: int, a: int, times: np.ndarray, carry: dict) -> np.ndarray | None:
    """Steps between two samples over which a dyad's determinant falls to zero and rises again:
    |D| / |D'| from both ends adds up to the step (a V: the two branches cross) or less (the loci
    part between the samples); a minimum of |D| above zero (no crossing) adds up to more. The pair
    across the chunk boundary uses the last sample of the chunk before (`carry`). Returns the
    smallest |D| / |D'| of any step at each sample of the chunk (the time to a dead point, near one)."""
    nearest = None
    for j, D, Dd, cond in checks:
        if Dd is None:
            continue
        shape = np.broadcast_shapes(np.shape(D), np.shape(Dd))
        D, Dd = np.broadcast_to(D, shape), np.broadcast_to(Dd, shape)
        C = shape[-1]
        tau = np.abs(D / Dd)
        nearest = tau if nearest is None else np.fmin(nearest, tau)
        prev = carry.get(("D", j))
        carry[("D", j)] = (D[:, -1].copy(), Dd[:, -1].copy())
        if prev is not None:
            D = np.concatenate([prev[0][:, None], D], axis=-1)
            Dd = np.concatenate([prev[1][:, None], Dd], axis=-1)
            tau = np.abs(D / Dd)
        first = a - (prev is not None)  # the sample D[:, 0] is at
        if D.shape[-1] < 2:
            continue
        h = CROSSING_SLACK * np.diff(times[first : a + C])
        falling = D * Dd < 0
        cross = falling[:, :-1] & ~falling[:, 1:] & (tau[:, :-1] + tau[:, 1:] <= h)
        for i in np.flatnonzero(cross.any(axis=-1)):
            k = first + int(cross[i].argmax()) + 1
            if k < a + C:
                stops.record(s0 + i, k, j, "branch_jump", "crossing", float(np.broadcast_to(cond, shape)[i, k - a]))
    return nearest


def _extrapolation_weights(times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(alpha, beta, spacing) per sample k: q_k - prediction = d_k + alpha_k d_(k-2) + beta_k d_(k-1),
    d_k = q_k - q_(k-1), for Newton's quadratic Lagrange extrapolation through samples k - 3, k - 2,
    k - 1 (weights w0, w1, w2 summing to 1: alpha = w0, beta = w0 + w1; at k = 2 linear through
    samples 0 and 1); spacing_k the longer of the steps either side of sample k."""
    t = times
    gaps = np.diff(t)
    spacing = np.fmax(np.append(gaps, 0.0), np.insert(gaps, 0, 0.0)) if len(t) > 1 else np.zeros(len(t))
    alpha, beta = np.zeros(len(t)), np.zeros(len(t))
    if len(t) > 2:
        beta[2] = -(t[2] - t[1]) / (t[1] - t[0])
    if len(t) > 3:
        t0, t1, t2, tk = t[:-3], t[1:-2], t[2:-1], t[3:]
        w0 = (tk - t1) * (tk - t2) / ((t0 - t1) * (t0 - t2))
        w1 = (tk - t0) * (tk - t2) / ((t1 - t0) * (t1 - t2))
        alpha[3:], beta[3:] = w0, w0 + w1
    return alpha, beta, spacing


def _continuity(block: np.ndarray, sets: slice, samples: slice, times: np.ndarray, weights, ratio: float,
                size: np.ndarray, nearest: np.ndarray, checks, stops: _Stops, s0: int) -> None:
    """Newton's continuation predicts each sample from the ones before it (quadratic Lagrange
    extrapolation of the last three, `_extrapolation_weights`; sample 1 from sample 0's velocity)
    and takes a Newton correction larger than `ratio` of the step (max-norms, angles times the
    mechanism's size) for a jump to another branch. Next to a dead point a pose moves that far from
    its extrapolation while staying on its branch, so Newton stops there; this stops the sets at the
    same samples, which keeps a run's stop the same whichever solver gives it. The test runs where a
    dyad is within NEAR_DEAD_POINT samples of a dead point (`nearest`, |D| / |D'|: the pose moves
    like the square root of the time to it, and the test fires within about two samples of it);
    elsewhere the motion is smooth on the scale of the samples, and where a coarse grid does miss
    the extrapolation further out (a four-bar near its change point at 5 degrees a sample) Newton's
    batched pass, which steps from the rates, goes on, and so does this solver. The step blamed is the one nearest
    to its dead point (the smallest conditioning)."""
    a, b = samples.start, samples.stop
    alpha, beta, spacing = weights
    ii, m = np.nonzero(nearest <= NEAR_DEAD_POINT * spacing[a:b])
    k = a + m
    ii, k = ii[k >= 1], k[k >= 1]
    if not k.size:
        return
    Q = block[0, sets]  # (S, n, N)
    G = Q[ii[:, None], :, np.clip(k[:, None] + np.arange(-3, 1), 0, None)]  # (M, 4, n): q_(k-3) .. q_k
    d = np.diff(G, axis=1)  # d_(k-2), d_(k-1), d_k
    e = d[:, 2] + alpha[k, None] * d[:, 0] + beta[k, None] * d[:, 1]
    one = k == 1
    if one.any() and block.shape[0] > 1:  # sample 1: from sample 0's velocity
        e[one] = d[one, 2] - (times[1] - times[0]) * block[1, sets][ii[one], :, 0]
    sz = size[ii, None]
    e, step = np.abs(e), np.abs(d[:, 2])
    e[:, 2::3] *= sz
    step[:, 2::3] *= sz
    corr, step = e.max(axis=1), step.max(axis=1)
    for n in np.flatnonzero(corr > ratio * step + 1e-9 * size[ii]):
        i, sample = int(ii[n]), int(k[n])
        near = sorted((float(np.broadcast_to(c, nearest.shape)[i, sample - a]), j) for j, _, _, c in checks)
        near = [x for x in near if x[0] == x[0]]
        c, j = near[0] if near else (float("nan"), 0)
        stops.record(s0 + i, sample, j, "branch_jump", "continuity", c, (float(corr[n]), float(step[n])))


# --------------------------------------------------------------------------- the residual guard
def residual_guard(model: Model, ws: GuardBuffers, sol: Solution, i: int, f, fd, fdd, settings: NR.KinematicSettings):
    """Newton's residual guard on set i's samples before its stop, its rotors in ws.data.rotor:
    every constraint row within `settings.tolerance`, scaled as Newton scales its convergence test
    (positions in m, angles in rad, distance rows as |d| - f), from the family kernels. A sample that
    misses it is polished by batched Newton from the closed-form pose (one step does it). Returns
    (the number polished, the first sample Newton could not converge, or None)."""
    n = int(sol.stop[i])
    if n == 0:
        return 0, None
    data, arms, rows = ws.head(n)
    fi = f[i] if f.ndim == 3 else f
    update_positions(model, data, sol.q[i, :n], rotor=data.rotor, scratch=arms, table=ws.arm_table(model, n))
    data.f[...] = fi[:n]
    err = np.abs(C.evaluate_residual(model, data), out=rows)
    scale = J.row_scales(model, fi[:n], angle=1.0)
    if not np.all(scale == 1.0):  # distance rows, read as |d| - f
        err *= scale
    if not err.size or err.max() <= settings.tolerance:  # the common case, without a reduction per sample
        return 0, None
    bad = np.flatnonzero(~(err <= settings.tolerance).all(axis=1))

    def rows(x):
        return None if x is None else (x[i] if x.ndim == 3 else x)[bad]

    fix = NR.solve_batch(model, None, sol.q[i, bad], rows(f), rows(fd), rows(fdd), replace(settings, max_iterations=3),
                        conditioning=False)
    sol.q[i, bad] = fix.q
    if fix.qd is not None:
        sol.qd[i, bad] = fix.qd
    if fix.qdd is not None:
        sol.qdd[i, bad] = fix.qdd
    failed = bad[~fix.converged]
    return len(bad), (int(failed[0]) if failed.size else None)


def multipliers(model: Model, ws: Workspace, data, sol: Solution, i: int, n: int, fd, fdd, gravity,
                polished: int) -> np.ndarray:
    """Set i's multipliers of inverse dynamics at its n valid samples, Phi_q^T lambda = Q - M qdd,
    by the model's batched transposed LU (`jacobian.solve_transposed`) on the guard's Data, whose
    pose (and driver values) the guard has evaluated: the applied forces and the Jacobian come from
    that one evaluation. In chunks of MULTIPLIER_CHUNK samples, whose LU's arrays the allocator
    reuses (a whole run's would be fresh pages each call, three times the cost)."""
    q, qd, qdd = sol.q[i, :n], sol.qd[i, :n], sol.qdd[i, :n]
    if polished:  # the guard moved some poses: evaluate them all again
        update_positions(model, data, q)
    if model.needs_point_velocities:
        update_velocities(model, data, qd)
    else:  # the forces read the body rates at most (the centripetal terms are gamma's)
        data.qd[...] = qd
    set_drivers(data, None, (fd[i] if fd.ndim == 3 else fd)[:n], (fdd[i] if fdd.ndim == 3 else fdd)[:n])
    data.gravity = np.asarray(gravity, dtype=float)
    rhs = evaluate_forces(model, data) - mass_diagonal(model) * qdd
    lam = np.empty((n, model.n_rows))
    for a in range(0, n, MULTIPLIER_CHUNK):
        b = min(n, a + MULTIPLIER_CHUNK)
        lam[a:b] = solve_transposed(model, ws, q[a:b], data.f[a:b], rhs[a:b], data=data.part(a, b))
    return lam


def start_angles(decomposition: Decomposition, models: Sequence[Model], f0: np.ndarray,
                 settings: NR.KinematicSettings | None = None, geom: Geometry | None = None) -> np.ndarray | None:
    """(S, n_b) every set's body angles continued from its reference pose (where they are 0) to
    the driver values f0 ((n_drivers,), or (S, n_drivers)), the drivers moved in the steps Newton's
    assembly takes (`newton.continue_drivers`): a body that turns more than half a turn on the
    way keeps its whole turns, as it does there. None when the way is one step (the angles are then
    atan2's, within half a turn of 0). Raises ModelError when a set does not assemble at its
    reference pose, LockupError when the way there locks up. `geom`: the models' geometry, if made."""
    settings = settings or NR.KinematicSettings()
    f_ref = np.array([C.driver_values(m, m.q_ref[None])[0] for m in models])
    delta = np.asarray(f0, dtype=float) - f_ref  # (S, n_drivers)
    steps = 1
    for d in models[0].drivers:
        limit = settings.max_angle_step if d.unit == "rad" else settings.max_length_step
        steps = max(steps, int(math.ceil(np.max(np.abs(delta[:, d.column])) / limit - 1e-12)))
    if steps == 1:
        return None
    path = f_ref[:, None, :] + delta[:, None, :] * (np.arange(steps + 1) / steps)[None, :, None]
    sol = evaluate(decomposition, geom or geometry(decomposition, models), path, lockup=settings.lockup_rcond)
    for i, n in enumerate(sol.stop):
        fail = sol.failures[i]
        if n == 0:
            raise ModelError(f"the mechanism does not assemble at its reference pose: the dyad at {fail.point} "
                             "does not close", details=[f"look at: {', '.join(fail.joints)}"])
        if n <= steps:
            raise LockupError("cannot move the drivers from the reference pose to their values at t = 0: the dyad "
                              f"at {fail.point} does not close at {NR.describe_drivers(models[i], path[i, n])}",
                              details=[f"joints involved: {', '.join(fail.joints)}"])
    return sol.q[:, -1, 2::3]


def solve_sets(decomposition: Decomposition, models: Sequence[Model], f, fd=None, fdd=None, *, times=None,
               settings: NR.KinematicSettings | None = None, unwrap: bool = True,
               workspace: Workspace | None = None, angles: np.ndarray | None = None, out: np.ndarray | None = None,
               gravity: np.ndarray | None = None, workspaces: Sequence[Workspace] | None = None) -> Solution:
    """`evaluate` for the parameter sets of `models` (one each, all of the decomposition's
    structure), then Newton's residual guard on every set's valid samples, with a Newton polish
    where it fails (a sample Newton cannot converge then stops its set as a lock-up). `workspace`:
    a workspace of the first model (or of a model of its structure), whose guard buffers serve every
    set (`core.workspace.Workspace.guard`; None: buffers for this call). With `times` (samples in
    time order) the sets stop where Newton's continuation would, and the body angles continue from
    `angles` (S, n_b), the continued angles of a pose just before sample 0, else from the reference
    pose (`start_angles`; see `evaluate`). `out`: the coordinates' block, as `evaluate`'s. With
    `gravity` ((2,), or (S, 2): each set's) and fd, fdd also the multipliers of inverse dynamics at
    every valid sample (`sol.lam`, (S, N, m), NaN after a set's stop), by each model's workspace in
    `workspaces` (default `workspace` for every set: the models are then one)."""
    settings = settings or NR.KinematicSettings()
    models = list(models)
    S, N = len(models), np.shape(f)[-2]
    geom = geometry(decomposition, models)
    if angles is None and times is not None:
        angles = start_angles(decomposition, models, np.asarray(f)[..., 0, :], settings, geom)
    ws = (workspace if workspace is not None else Workspace(models[0])).guard(N, models[0])
    rotors = ws.data.rotor[None, :N] if S == 1 else np.empty((S, N, decomposition.n_bodies + 1), complex)
    rotors[..., -1] = 1.0
    sol = evaluate(decomposition, geom, f, fd, fdd, times=times,
                   lockup=settings.lockup_rcond, branch_ratio=settings.branch_ratio if times is not None else None,
                   unwrap=unwrap, angles=angles, out=out, rotor_out=rotors)
    f = _driver_values(f, S)
    fd = None if fd is None else _driver_values(fd, S)
    fdd = None if fdd is None else _driver_values(fdd, S)
    sol.polished = np.zeros(S, dtype=np.int64)
    if gravity is not None:
        sol.lam = np.full((S, N, models[0].n_rows), np.nan)
        workspaces = [workspace_for(m, w) for m, w in zip(models, workspaces or [workspace] * S, strict=True)]
    for i, model in enumerate(models):
        if S > 1:
            ws.data.rotor[:N] = rotors[i]
        sol.polished[i], failed = residual_guard(model, ws, sol, i, f, fd, fdd, settings)
        if failed is not None and failed < sol.stop[i]:
            sol.stop[i] = failed
            sol.failures[i] = Failure("lockup", "newton", failed, -1, "", (), float("nan"))
        n = int(sol.stop[i])
        if gravity is not None and n:
            g = gravity[i] if np.ndim(gravity) == 2 else gravity
            sol.lam[i, :n] = multipliers(model, workspaces[i], ws.head(n)[0], sol, i, n, fd, fdd, g,
                                          int(sol.polished[i]))
    return sol


def solve_runs(decomposition: Decomposition, models: Model | Sequence[Model], times: np.ndarray,
               functions: Sequence[DriverFunctions | None], *, settings: NR.KinematicSettings | None = None,
               starts: Sequence[np.ndarray | None] | None = None, gravity: np.ndarray | None = None,
               workspaces: Workspace | Sequence[Workspace | None] | None = None,
               out: np.ndarray | None = None, angles: np.ndarray | None = None) -> list[Trajectory | NumericalError]:
    """The trajectories `kinematics.solve_kinematics` gives for S runs of one structure over one
    time grid, in one vectorised call: the batch entry point of a sweep group (one model, S driver
    settings), and of an optimiser's candidates or its finite-difference probes (S models).

    `models`: one model for every run, or one per run (all of the decomposition's structure);
    `functions`: each run's driver functions (None: its model's); `starts`: each run's pose at
    times[0] (Newton's assembly and continuation to t = 0, whose angles the run continues), None
    to continue from the reference pose here (or `angles` (S, n_b): each run's continued body angles
    at t = 0, as `start_angles` gives them); `gravity`: the multipliers of inverse dynamics too
    (traj.lam; by each model's batched transposed solve); `workspaces`: each model's workspace (one
    for all when the models are one), None for fresh ones. Returns per run its Trajectory, or the
    NumericalError it stops with, the samples before the stop in `exc.partial`. `gravity` may also
    be one per run, (S, 2)."""
    settings = settings or NR.KinematicSettings()
    times = np.asarray(times, dtype=float)
    S = len(functions)
    models = [models] * S if isinstance(models, Model) else list(models)
    if isinstance(workspaces, Workspace) or workspaces is None:
        shared = workspace_for(models[0], workspaces)
        workspaces = [shared if m is models[0] else None for m in models]
    workspaces = [workspace_for(m, w) for m, w in zip(models, workspaces, strict=True)]
    values = [(fn or m.functions).evaluate(times) for m, fn in zip(models, functions, strict=True)]
    F, Fd, Fdd = (np.stack([v[k] for v in values]) for k in range(3))
    if S == 1:
        F, Fd, Fdd = F[0], Fd[0], Fdd[0]
    if starts is not None and all(q is not None for q in starts):
        angles = np.stack([np.asarray(q, dtype=float)[2::3] for q in starts])
    sol = solve_sets(decomposition, models, F, Fd, Fdd, times=times, settings=settings, workspace=workspaces[0],
                     angles=angles, out=out, gravity=gravity, workspaces=workspaces)
    results: list[Trajectory | NumericalError] = []
    for i, model in enumerate(models):
        f, fd, fdd = values[i]
        traj = Trajectory(times, sol.q[i], sol.qd[i], sol.qdd[i], f, fd, fdd)
        traj.stats = {"method": "constructive", "steps": len(decomposition.steps),
                      "polished_samples": int(sol.polished[i])}
        if gravity is not None:
            traj.lam = sol.lam[i]
        failure = sol.failures[i]
        results.append(traj if failure is None else stop_error(model, settings, failure, traj))
    return results


class ConstructiveSolver:
    """Closed-form kinematic runs of one model: `solve` gives what `kinematics.solve_kinematics`
    gives (positions, velocities, accelerations of every sample, the multipliers with gravity; the
    same errors, with the samples before a stop in `exc.partial`). It holds the model's
    decomposition and its workspace (`core.workspace.Workspace`: the guard's buffers, the LU plan of
    the multipliers), state its caller owns."""

    def __init__(self, model: Model, decomposition: Decomposition | NotDecomposable | None = None,
                 settings: NR.KinematicSettings | None = None, workspace: Workspace | None = None):
        settings = settings or NR.KinematicSettings()
        self.workspace = workspace_for(model, workspace)
        d = self.workspace.decomposition if decomposition is None else decomposition
        if not d.decomposable:
            raise ModelError(f"no closed-form solution: {d.message}", details=[f"at: {', '.join(d.joints)}"])
        NR.require_fully_driven(model)
        self.model, self.decomposition, self.settings = model, d, settings

    def solve(self, times: np.ndarray, functions: DriverFunctions | None = None, progress=None,
              out: np.ndarray | None = None, q_start: np.ndarray | None = None,
              gravity: np.ndarray | None = None) -> Trajectory:
        """The trajectory at `times` (functions: the driver functions, default the model's), the body
        angles continued from `q_start` (the pose at times[0]) when given, else from the reference
        pose; with `gravity` the multipliers too. `out`: a (3, 1, n, N) block for the coordinates,
        reused by a caller that is done with the last trajectory (fresh memory costs a page fault
        per 4 KB, on this machine more than the arithmetic)."""
        result = solve_runs(self.decomposition, self.model, times, [functions], settings=self.settings,
                            starts=None if q_start is None else [q_start], gravity=gravity,
                            workspaces=self.workspace, out=out)[0]
        traj = result.partial if isinstance(result, NumericalError) else result
        if progress is not None:
            try:
                progress(len(traj), len(times))
            except KeyboardInterrupt:
                traj.status = "interrupted"
                traj.message = f"interrupted at t = {times[max(0, len(traj) - 1)]:.6g} s"
                raise RunInterrupted(traj.message, partial=traj) from None
        if isinstance(result, NumericalError):
            raise result
        return result


def stop_error(model: Model, settings: NR.KinematicSettings, failure: Failure, traj: Trajectory) -> NumericalError:
    """The error `solve_kinematics` raises for a stop of the closed-form solver, with the samples
    before it in `exc.partial`."""
    s, k = settings, failure.sample
    t, drivers = traj.time[k], NR.describe_drivers(model, traj.f[k])
    joints = [f"joints involved: {', '.join(failure.joints)}"]
    if failure.cause == "newton":
        exc = LockupError(f"lock-up at t = {t:.6g} s ({drivers}): Newton did not converge from the "
                          "closed-form pose")
    elif failure.cause == "apart":
        exc = LockupError(f"lock-up at t = {t:.6g} s ({drivers}): the dyad at {failure.point} does not close: "
                          "its loci no longer meet", details=joints)
    elif failure.cause == "singular":
        exc = LockupError(f"lock-up at t = {t:.6g} s ({drivers}): the dyad at {failure.point} is singular (its "
                          f"loci meet at an angle of sine {failure.conditioning:.2g} < {s.lockup_rcond:g})",
                          details=joints)
    elif failure.cause == "crossing":
        exc = BranchJumpError(
            f"the mechanism passed through a singular pose and changed assembly branch at t = {t:.6g} s "
            f"({drivers}): the two branches of the dyad at {failure.point} cross between "
            f"t = {traj.time[k - 1]:.6g} and {t:.6g} s", details=joints)
    else:
        moved, step = failure.moved
        exc = BranchJumpError(
            f"the motion at t = {t:.6g} s ({drivers}) is too fast for continuation on the assembly branch: "
            f"the pose lies {moved:.3g} m from its extrapolation from the samples before, for a step of "
            f"{step:.3g} m", details=[
                f"the dyad at {failure.point} is near its dead point (its loci meet at an angle of sine "
                f"{failure.conditioning:.2g})", *joints,
                "near a dead point (two links close to straight) this is the geometry locking up; "
                "otherwise take a smaller time step"])
    exc.partial = traj.truncated(k)
    exc.partial.status, exc.partial.message, exc.partial.details = exc.status, exc.message, exc.details
    exc.partial.stats = traj.stats
    return exc
