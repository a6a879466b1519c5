"""Mass, applied forces, and the constrained equations of motion M qdd + Phi_q^T lambda = Q.

- `applied_forces` evaluates Q for every sample at once: gravity, constant body forces,
  point-to-point spring-damper-actuators, rotational spring-dampers and viscous pin friction.
- `inverse_dynamics`: for a fully driven mechanism, Phi_q^T lambda = Q - M qdd from the kinematic
  solution, batched over all samples.
- `forward_dynamics`: the paper's method, [M Phi_q^T; Phi_q 0][qdd; lambda] = [Q; gamma - 2 alpha
  Phi' - beta^2 Phi] (Baumgarte), integrated by explicit Euler, semi-implicit Euler, RK4 or an
  adaptive scipy method.
Sign convention: the constraint forces on the bodies are -Phi_q^T lambda.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from horseleg_cli.core import constraints as C
from horseleg_cli.core.data import Trajectory
from horseleg_cli.core.linsolve import SparseLU, choose
from horseleg_cli.errors import LockupError, NumericalError, RunInterrupted
from horseleg_cli.model.functions import DriverFunctions

INTEGRATORS = ("euler", "semi-implicit-euler", "rk4", "RK45", "DOP853", "Radau", "BDF", "LSODA")
FIXED_STEP = ("euler", "semi-implicit-euler", "rk4")


def mass_diagonal(model) -> np.ndarray:
    """diag(M) = (m, m, J) per body, (n,)."""
    return np.stack([model.mass, model.mass, model.inertia], axis=1).reshape(-1)


def _scatter(model, B: int, bodies: np.ndarray, gen: np.ndarray) -> np.ndarray:
    """Sum generalised forces gen (B, k, 3) on `bodies` (k,) into (B, n); ground entries dropped."""
    out = np.zeros((B, model.n_bodies + 1, 3))
    np.add.at(out, (slice(None), bodies), gen)
    return out[:, : model.n_bodies].reshape(B, -1)


def applied_forces(model, q: np.ndarray, qd: np.ndarray, gravity: np.ndarray) -> np.ndarray:
    """Q (B, n): the generalised applied forces (forces and torques about each centre of mass)."""
    B = q.shape[0]
    nb = model.n_bodies
    Q = np.zeros((B, nb, 3))
    Q[:, :, 0] = model.mass * gravity[0]
    Q[:, :, 1] = model.mass * gravity[1]
    Q = Q.reshape(B, -1)
    qe, qde = C.extend(model, q), C.extend(model, qd)
    bf = model.body_forces
    if bf.count:  # the force stays fixed in direction; its point turns with the body
        arm = C.rotate(qe[:, bf.body, 2], bf.local)
        F = np.broadcast_to(bf.force, arm.shape)
        gen = np.concatenate([F, (C.cross(arm, F) + bf.torque)[..., None]], axis=-1)
        Q += _scatter(model, B, bf.body, gen)
    sp = model.springs
    if sp.count:
        tension, u, arm_i, arm_j = _spring_state(model, qe, qde)
        F_j = -tension[..., None] * u
        gen_j = np.concatenate([F_j, C.cross(arm_j, F_j)[..., None]], axis=-1)
        gen_i = np.concatenate([-F_j, C.cross(arm_i, -F_j)[..., None]], axis=-1)
        Q += _scatter(model, B, sp.bj, gen_j) + _scatter(model, B, sp.bi, gen_i)
    to = model.torsions
    if to.count:
        rel = qe[:, to.bj, 2] - qe[:, to.bi, 2] - to.free_angle
        rel_rate = qde[:, to.bj, 2] - qde[:, to.bi, 2]
        torque = -to.stiffness * rel - to.damping * rel_rate
        Q += _torque_pair(model, B, to.bi, to.bj, torque)
    pins = model.pins
    if pins.count and np.any(pins.friction > 0):
        rel_rate = qde[:, pins.bj, 2] - qde[:, pins.bi, 2]
        Q += _torque_pair(model, B, pins.bi, pins.bj, -pins.friction * rel_rate)
    return Q


def _torque_pair(model, B, bi, bj, torque_on_j):
    gen = np.zeros((B, len(bi), 3))
    gen[..., 2] = torque_on_j
    return _scatter(model, B, bj, gen) - _scatter(model, B, bi, gen)


def _spring_state(model, qe, qde):
    sp = model.springs
    phi_i, phi_j = qe[:, sp.bi, 2], qe[:, sp.bj, 2]
    arm_i, arm_j = C.rotate(phi_i, sp.si), C.rotate(phi_j, sp.sj)
    d = qe[:, sp.bj, :2] + arm_j - qe[:, sp.bi, :2] - arm_i
    dd = (
        qde[:, sp.bj, :2]
        + qde[:, sp.bj, 2][..., None] * C.perp(arm_j)
        - qde[:, sp.bi, :2]
        - qde[:, sp.bi, 2][..., None] * C.perp(arm_i)
    )
    L = np.hypot(d[..., 0], d[..., 1])
    u = d / np.maximum(L, 1e-15)[..., None]
    tension = sp.stiffness * (L - sp.free_length) + sp.damping * C.dot(u, dd) - sp.actuator
    return tension, u, arm_i, arm_j


def energies(model, q: np.ndarray, qd: np.ndarray, gravity: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Kinetic and potential energy (B,), J. V: gravity, springs (1/2 k x^2), actuators (-F L),
    constant body forces (-F . r_P; their constant torques do work but have no potential)."""
    Md = mass_diagonal(model)
    T = 0.5 * np.einsum("bn,n,bn->b", qd, Md, qd)
    B = q.shape[0]
    r = q.reshape(B, model.n_bodies, 3)[:, :, :2]
    V = -np.einsum("bkc,k,c->b", r, model.mass, gravity)
    qe = C.extend(model, q)
    sp = model.springs
    if sp.count:
        d = qe[:, sp.bj, :2] + C.rotate(qe[:, sp.bj, 2], sp.sj) - qe[:, sp.bi, :2] - C.rotate(qe[:, sp.bi, 2], sp.si)
        L = np.hypot(d[..., 0], d[..., 1])
        V = V + (0.5 * sp.stiffness * (L - sp.free_length) ** 2 - sp.actuator * L).sum(axis=1)
    to = model.torsions
    if to.count:
        rel = qe[:, to.bj, 2] - qe[:, to.bi, 2] - to.free_angle
        V = V + (0.5 * to.stiffness * rel**2).sum(axis=1)
    bf = model.body_forces
    if bf.count:
        r_p = qe[:, bf.body, :2] + C.rotate(qe[:, bf.body, 2], bf.local)
        V = V - (r_p * bf.force).sum(axis=(1, 2))
    return T, V


# --------------------------------------------------------------------------- inverse dynamics
def inverse_dynamics(model, traj: Trajectory, gravity: np.ndarray, chunk: int = 2048) -> np.ndarray:
    """lambda (N, m) from Phi_q^T lambda = Q - M qdd at every sample (fully driven mechanisms)."""
    N = len(traj)
    Md = mass_diagonal(model)
    lam = np.zeros((N, model.n_rows))
    for a in range(0, N, chunk):
        b = min(N, a + chunk)
        J = C.jacobian(model, traj.q[a:b])
        rhs = applied_forces(model, traj.q[a:b], traj.qd[a:b], gravity) - Md * traj.qdd[a:b]
        if model.n_rows == model.n_coords:
            lam[a:b] = np.linalg.solve(np.swapaxes(J, 1, 2), rhs[..., None])[..., 0]
        else:  # redundant constraints: the minimum-norm multipliers
            lam[a:b] = np.stack([np.linalg.lstsq(Jk.T, rk, rcond=None)[0] for Jk, rk in zip(J, rhs, strict=True)])
    return lam


# --------------------------------------------------------------------------- forward dynamics
@dataclass(frozen=True)
class DynamicSettings:
    integrator: str = "rk4"
    alpha: float = 15.0
    beta: float | None = None  # default sqrt(2 alpha)
    rtol: float = 1e-8
    atol: float = 1e-10
    linear_solver: str = "auto"
    divergence_limit: float = 1e6  # coordinates beyond this many mechanism sizes mean blow-up

    @property
    def beta_value(self) -> float:
        return math.sqrt(2.0 * self.alpha) if self.beta is None else self.beta


class EquationsOfMotion:
    """The Baumgarte-stabilised KKT system of one model, with its scratch reused every call."""

    def __init__(self, model, functions: DriverFunctions, gravity: np.ndarray, settings: DynamicSettings):
        self.model, self.functions, self.gravity, self.settings = model, functions, np.asarray(gravity), settings
        n, m = model.n_coords, model.n_rows
        self.n, self.m = n, m
        self.Md = mass_diagonal(model)
        self.K = np.zeros((n + m, n + m))
        self.K[np.arange(n), np.arange(n)] = self.Md
        self.solver = choose(n + m, settings.linear_solver)
        if self.solver == "sparse":
            rows = np.concatenate([np.arange(n), n + model.jac_rows, model.jac_cols])
            cols = np.concatenate([np.arange(n), model.jac_cols, n + model.jac_rows])
            self.sparse = SparseLU(rows, cols, (n + m, n + m))
        self.a2 = 2.0 * settings.alpha
        self.b2 = settings.beta_value**2

    def accelerations(self, t: float, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """qdd and lambda at one state."""
        model, n = self.model, self.n
        f, fd, fdd = self.functions.evaluate(t)
        qb, qdb = q[None], qd[None]
        Q = applied_forces(model, qb, qdb, self.gravity)[0]
        if self.m == 0:
            return Q / self.Md, np.zeros(0)
        vals = C.jacobian_values(model, qb)[0]
        phi = C.residual(model, qb, f)[0]
        g = C.gamma(model, qb, qdb, f, fd, fdd)[0]
        if self.solver == "sparse":
            Jdense_qd = np.bincount(model.jac_rows, vals * qd[model.jac_cols], minlength=self.m)
            phid = Jdense_qd - C.velocity_rhs(model, f, fd)[0]
            rhs = np.concatenate([Q, g - self.a2 * phid - self.b2 * phi])
            kv = np.concatenate([self.Md, vals, vals])
            sol = self.sparse.factor(kv).solve(rhs)
        else:
            K = self.K
            K[n + model.jac_rows, model.jac_cols] = vals
            K[model.jac_cols, n + model.jac_rows] = vals
            J = K[n:, :n]
            phid = J @ qd - C.velocity_rhs(model, f, fd)[0]
            rhs = np.concatenate([Q, g - self.a2 * phid - self.b2 * phi])
            try:
                sol = np.linalg.solve(K, rhs)
            except np.linalg.LinAlgError:
                raise LockupError(
                    f"the equations of motion are singular at t = {t:.6g} s "
                    "(the constraints lost rank, or a body without mass is left free)"
                ) from None
        return sol[:n], sol[n:]

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        n = self.n
        qdd, _ = self.accelerations(t, y[:n], y[n:])
        return np.concatenate([y[n:], qdd])


def project_velocities(
    model, q: np.ndarray, qd: np.ndarray, functions: DriverFunctions, t: float, given: np.ndarray | None = None
) -> np.ndarray:
    """Initial velocities consistent with the constraints, Phi_q qd = -Phi_t.

    The constraints hold exactly. Within the motions they leave free, the components the file
    gives (`given`) are met as closely as possible (least squares, angular rates weighted by the
    mechanism's size); motions neither constrains is zero (minimum norm). Without given components
    the result is the projection of qd onto the constraints."""
    if model.n_rows == 0:
        return qd.copy()
    f, fd, _ = functions.evaluate(t)
    J = C.jacobian(model, q[None])[0]
    rhs = C.velocity_rhs(model, f, fd)[0]
    given = np.zeros(len(qd), bool) if given is None else np.asarray(given, bool)
    if not given.any():
        resid = J @ qd - rhs
        return qd - J.T @ np.linalg.lstsq(J @ J.T, resid, rcond=None)[0]
    cs = np.ones(len(qd))
    cs[2::3] = model.length_scale  # unknowns y = qd * cs: angular rates read in m/s at the mechanism's size
    Js = J / cs
    y_p = np.linalg.lstsq(Js, rhs, rcond=None)[0]  # satisfies the constraints (minimum norm)
    _, sv, Vt = np.linalg.svd(Js)
    rank = int(np.sum(sv > 1e-10 * sv[0])) if sv.size else 0
    N = Vt[rank:].T  # the free motions
    S = np.eye(len(qd))[given]
    z = np.linalg.lstsq(S @ N, qd[given] * cs[given] - S @ y_p, rcond=None)[0] if N.size else np.zeros(0)
    return (y_p + N @ z) / cs


def forward_dynamics(
    model,
    times: np.ndarray,
    q0: np.ndarray,
    qd0: np.ndarray,
    gravity: np.ndarray,
    settings: DynamicSettings = DynamicSettings(),
    functions: DriverFunctions | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Trajectory:
    """Integrate from (q0, qd0) and return samples at `times` (with qdd and lambda at each)."""
    functions = functions or model.functions
    eom = EquationsOfMotion(model, functions, gravity, settings)
    n, N = model.n_coords, len(times)
    Q, QD, QDD = np.zeros((N, n)), np.zeros((N, n)), np.zeros((N, n))
    LAM = np.zeros((N, model.n_rows))
    F, Fd, Fdd = functions.evaluate(times)
    traj = Trajectory(times, Q, QD, QDD, F, Fd, Fdd, LAM)
    limit = settings.divergence_limit * model.length_scale
    every = max(1, N // 100)
    method = settings.integrator
    if method not in INTEGRATORS:
        raise ValueError(f"unknown integrator '{method}' (allowed: {', '.join(INTEGRATORS)})")
    k = 0
    try:
        if method in FIXED_STEP:
            q, qd = q0.astype(float).copy(), qd0.astype(float).copy()
            for k in range(N):
                qdd, lam = eom.accelerations(times[k], q, qd)
                Q[k], QD[k], QDD[k], LAM[k] = q, qd, qdd, lam
                _check_finite(model, times[k], q, qd, limit)
                if progress is not None and (k % every == 0 or k == N - 1):
                    progress(k + 1, N)
                if k == N - 1:
                    break
                h = times[k + 1] - times[k]
                if method == "euler":
                    q, qd = q + h * qd, qd + h * qdd
                elif method == "semi-implicit-euler":
                    qd = qd + h * qdd
                    q = q + h * qd
                else:
                    y = np.concatenate([q, qd])
                    t = times[k]
                    k1 = np.concatenate([qd, qdd])
                    k2 = eom.rhs(t + h / 2, y + h / 2 * k1)
                    k3 = eom.rhs(t + h / 2, y + h / 2 * k2)
                    k4 = eom.rhs(t + h, y + h * k3)
                    y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
                    q, qd = y[:n], y[n:]
        else:
            from scipy.integrate import solve_ivp

            sol = solve_ivp(
                eom.rhs,
                (times[0], times[-1]),
                np.concatenate([q0, qd0]),
                method=method,
                t_eval=times,
                rtol=settings.rtol,
                atol=settings.atol,
            )
            if sol.status != 0 or sol.y.shape[1] != N:
                got = sol.y.shape[1]
                for k in range(got):
                    Q[k], QD[k] = sol.y[:n, k], sol.y[n:, k]
                    QDD[k], LAM[k] = eom.accelerations(times[k], Q[k], QD[k])
                k = got
                raise NumericalError(
                    f"the {method} integrator stopped at t = {sol.t[-1]:.6g} s: {sol.message}",
                    status="integrator_failed",
                )
            for k in range(N):
                Q[k], QD[k] = sol.y[:n, k], sol.y[n:, k]
                QDD[k], LAM[k] = eom.accelerations(times[k], Q[k], QD[k])
                if progress is not None and (k % every == 0 or k == N - 1):
                    progress(k + 1, N)
    except NumericalError as exc:
        exc.partial = traj.truncated(k)
        exc.partial.status, exc.partial.message = exc.status, exc.message
        raise
    except KeyboardInterrupt:
        partial = traj.truncated(k)
        partial.status, partial.message = "interrupted", f"interrupted at t = {times[k]:.6g} s"
        raise RunInterrupted(partial.message, partial=partial) from None
    return traj


def _check_finite(model, t, q, qd, limit):
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))) or np.max(np.abs(q)) > limit:
        raise NumericalError(
            f"the simulation diverged at t = {t:.6g} s (coordinates beyond {limit:.3g} m or "
            "not finite); try a smaller --dt, another --integrator, or Baumgarte stabilisation",
            status="diverged",
        )
