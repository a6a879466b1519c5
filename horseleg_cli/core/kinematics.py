"""Kinematic analysis: assembly, continuation to t = 0, and the time loop of a fully driven
mechanism (no degree of freedom left after the drivers).

A fully driven mechanism has nothing to integrate: every coordinate is a function of the driver
values, so the samples are solved together (`solve_kinematics`, method "batched", the default):
- a sequential pass over a coarse grid of driver values (every 15 degrees of crank, 2 % of the
  mechanism's size of a distance driver; steps halved where Newton or the guards object) fixes the
  assembly branch;
- batched Newton-Raphson (`solve_batch`: stacked residuals and Jacobians, one batched sparse LU of
  the scaled Jacobian per iteration, `linsolve.BatchedSparseLU`) solves a finer grid (2.5 degrees)
  seeded by cubic Hermite interpolation of the coarse pass, then every sample seeded by quintic
  Hermite interpolation of the finer grid (positions, velocities, accelerations), in batches;
- velocities from Phi_q qd = -Phi_t and accelerations from Phi_q qdd = gamma, with the LU at the
  converged positions.
Every sample must pass the guards of the sequential pass; the first that does not (Newton, the
sign of det Phi_q, continuity with its neighbour and its seed, conditioning) and the samples after
it up to the next coarse knot are solved again by the sequential pass from the last good sample,
which then stops the run exactly as method "sequential" would: each position by Newton-Raphson
warm-started by extrapolation and iterated with the previous step's factorised Jacobian.

Two guards keep a run on its assembly branch, and stop it honestly otherwise:
- lock-up: the reciprocal condition number of the scaled Jacobian (positions in m, angles times the
  mechanism's size, distance rows divided by their length) falls below `lockup_rcond`, or Newton
  does not converge; the joints involved are read off the singular vector of the smallest singular
  value. The batch computes a guaranteed lower bound of that number for every sample and LAPACK's
  estimate where the bound does not clear the threshold;
- branch jump: the sign of det(Phi_q) is invariant along a branch of a fully driven mechanism (it
  can change only through a singular configuration), and Newton's correction of the predictor (the
  seed, in a batch) must stay small beside the step from the previous sample.
Both methods converge every sample to round-off (the tolerance, 1e-13, is the guarantee), so they
agree to ~1e-13.

Every solver takes the model's workspace second (`core.workspace.Workspace`: the single-sample and
batched evaluators and the batched LU plan; None makes one for the call). The scaling of the
Jacobian and the LU at one pose are `core.jacobian`'s; the forces of an inverse run `core.forces`'.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from horseleg_cli.core import constraints as C
from horseleg_cli.core.data import Trajectory, set_drivers, update_positions, update_velocities
from horseleg_cli.core.forces import applied_forces, evaluate_forces, mass_diagonal
from horseleg_cli.core.jacobian import ScaledLU, column_scale, involved_owners, row_scales, solve_transposed
from horseleg_cli.core.linsolve import DenseLU, min_norm_step
from horseleg_cli.core.workspace import Workspace, workspace_for
from horseleg_cli.errors import BranchJumpError, LockupError, ModelError, NumericalError, RunInterrupted
from horseleg_cli.model.functions import DriverFunctions

Progress = Callable[[int, int], None]


@dataclass(frozen=True)
class KinematicSettings:
    tolerance: float = 1e-13  # converged when every residual row is below this (m, or rad)
    assembly_tolerance: float = 1e-10  # the paper's ||Phi|| < 1e-10 for the initial assembly
    max_iterations: int = 30
    lockup_rcond: float = 1e-9  # relative, 1-norm estimate on the scaled Jacobian
    max_angle_step: float = math.radians(5.0)  # continuation from the reference pose to t = 0
    max_length_step: float = 1e-3
    branch_ratio: float = 0.25  # a Newton correction larger than this fraction of the step is a jump
    # batched runs: the sequential pass on a coarse grid, then a finer batched grid, then every sample
    coarse_angle_step: float = math.radians(15.0)
    coarse_length_step: float = 0.02  # times the mechanism's size
    coarse_tolerance: float = 1e-7  # times the size: the finer grid re-solves the knots to `tolerance`
    refine_angle_step: float = math.radians(2.5)
    refine_length_step: float = 0.005  # times the mechanism's size


def _lockup(model, J: np.ndarray, f: np.ndarray, message: str) -> LockupError:
    """A lock-up error naming the joints of the near-dependency of J."""
    return LockupError(message, details=[f"joints involved: {', '.join(involved_owners(model, J, f))}"])


def describe_drivers(model, f: np.ndarray) -> str:
    """The drivers at values f, for a message: "crank = 90.000 deg, L3 = 0.1057 m"."""
    parts = []
    for d in model.drivers:
        v = f[d.column]
        parts.append(f"{d.name} = {math.degrees(v):.3f} deg" if d.unit == "rad" else f"{d.name} = {v:.6g} m")
    return ", ".join(parts)


# ------------------------------------------------------------------------------------- newton
def newton(model, ws: Workspace | None, q: np.ndarray, f: np.ndarray, tol: float, max_iter: int
           ) -> tuple[np.ndarray, int, float]:
    """Solve Phi(q) = 0 for drivers held at f; square systems by LU, others by the minimum-norm
    step. Returns (q, iterations, final scaled residual)."""
    q = q.copy()
    pose = workspace_for(model, ws).pose
    square = model.n_rows == model.n_coords
    for it in range(max_iter + 1):
        r = pose.residual(q, f)
        err = pose.error(r, f)
        if not np.isfinite(err):
            return q, it, err
        if err <= tol:
            return q, it, err
        if it == max_iter:
            break
        J = pose.jacobian(q)
        if square:
            try:
                dq = -DenseLU(J).solve(r)
            except (np.linalg.LinAlgError, ValueError):
                dq = min_norm_step(J, r)
        else:
            dq = min_norm_step(J, r)
        if not np.all(np.isfinite(dq)):
            return q, it, float("inf")
        q += dq
    return q, max_iter, err


def _rate_solve(model, ws: Workspace, q: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    J = ws.pose.jacobian(q)
    if model.n_rows == model.n_coords:
        return DenseLU(J).solve(rhs)
    return -min_norm_step(J, -rhs)


# --------------------------------------------------------------------------- assembly and start
def assemble_reference(model, ws: Workspace | None, settings: KinematicSettings = KinematicSettings()
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Assemble at the reference pose with each driver at the value that pose implies.
    Returns (q, driver values)."""
    f_ref = C.driver_values(model, model.q_ref[None])[0]
    q, it, err = newton(model, ws, model.q_ref, f_ref, settings.assembly_tolerance, 4 * settings.max_iterations)
    if not err <= settings.assembly_tolerance:
        J = C.jacobian(model, q[None])[0]
        owners = involved_owners(model, J, f_ref)
        raise ModelError(
            "the mechanism does not assemble at its reference pose "
            f"(residual {err:.3g} m after {it} Newton iterations)",
            details=[f"look at: {', '.join(owners)}" if owners else "check the link lengths and point coordinates"],
        )
    return q, f_ref


def continue_drivers(
    model, ws: Workspace | None, q: np.ndarray, f_from: np.ndarray, f_to: np.ndarray,
    settings: KinematicSettings = KinematicSettings(),
) -> np.ndarray:
    """Move the drivers from f_from to f_to in steps of at most 5 degrees / 1 mm, on the branch."""
    ws = workspace_for(model, ws)
    delta = f_to - f_from
    steps = 0
    for d in model.drivers:
        limit = settings.max_angle_step if d.unit == "rad" else settings.max_length_step
        steps = max(steps, int(math.ceil(abs(delta[d.column]) / limit - 1e-12)))
    if steps == 0:
        return q
    sign = _det_sign(model, ws, q)
    for k in range(1, steps + 1):
        f_prev = f_from + delta * (k - 1) / steps
        f = f_from + delta * k / steps
        dq_ds = _rate_solve(model, ws, q, ws.pose.velocity_rhs(f_prev, delta / steps))
        q_pred = q + dq_ds
        q_new, it, err = newton(model, ws, q_pred, f, settings.tolerance, settings.max_iterations)
        if not err <= settings.tolerance:
            raise _lockup(model, C.jacobian(model, q_new[None])[0], f,
                          "cannot move the drivers from the reference pose to their values at t = 0: "
                          f"Newton fails at {describe_drivers(model, f)}")
        _check_branch(model, ws, q, q_pred, q_new, sign, f, "moving from the reference pose to t = 0")
        q = q_new
    return q


def _det_sign(model, ws: Workspace, q: np.ndarray) -> int | None:
    if model.n_rows != model.n_coords:
        return None
    return DenseLU(ws.pose.jacobian(q)).det_sign()


def _check_branch(model, ws: Workspace, q_old, q_pred, q_new, sign, f, when: str, ratio: float = 0.25,
                  lu: DenseLU | None = None):
    cs = column_scale(model)
    step = float(np.max(np.abs((q_new - q_old) * cs))) if q_new.size else 0.0
    corr = float(np.max(np.abs((q_new - q_pred) * cs))) if q_new.size else 0.0
    if corr > ratio * step + 1e-9 * model.length_scale:
        raise BranchJumpError(
            f"the solution jumped to another assembly branch while {when} (at {describe_drivers(model, f)})",
            details=[
                f"Newton moved the predicted pose by {corr:.3g} m for a step of {step:.3g} m",
                f"joints involved: {', '.join(involved_owners(model, C.jacobian(model, q_new[None])[0], f))}",
                "near a dead point (two links close to straight) this is the geometry locking up; "
                "otherwise take a smaller time step",
            ],
        )
    if sign is not None:
        s = (lu or DenseLU(ws.pose.jacobian(q_new))).det_sign()
        if s != sign:
            J = C.jacobian(model, q_new[None])[0]
            raise BranchJumpError(
                f"the mechanism passed through a singular pose and changed assembly branch while {when} "
                f"(at {describe_drivers(model, f)})",
                details=[f"joints involved: {', '.join(involved_owners(model, J, f))}"],
            )


def initial_position(
    model,
    ws: Workspace | None,
    functions: DriverFunctions | None = None,
    t0: float = 0.0,
    settings: KinematicSettings = KinematicSettings(),
    assembled: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """The assembled pose at time t0: reference assembly (or the one given), then continuation of
    the drivers."""
    ws = workspace_for(model, ws)
    functions = functions or model.functions
    q, f_ref = assembled if assembled is not None else assemble_reference(model, ws, settings)
    f0 = functions.evaluate(t0)[0][0]
    return continue_drivers(model, ws, q, f_ref, f0, settings)


# ----------------------------------------------------------------------------------- time loop
def time_grid(t_end: float, dt: float, t0: float = 0.0) -> np.ndarray:
    """t0, t0 + dt, ... up to t_end; when t_end is not a whole number of steps the last step is
    shorter, so the run always ends exactly at t_end."""
    span = t_end - t0
    if not dt > 0 or not span > 0:
        raise ValueError(f"need t_end > t0 and dt > 0 (got t_end = {t_end}, dt = {dt})")
    n = int(math.floor(span / dt + 1e-9))
    times = t0 + dt * np.arange(n + 1)
    if span - n * dt > 1e-9 * dt:
        times = np.append(times, t_end)
    return times


def require_fully_driven(model) -> None:
    if model.mobility_after_drivers > 0:
        raise ModelError(
            f"kinematic analysis needs a fully driven mechanism, but {model.mobility_after_drivers} degree(s) "
            f"of freedom remain after the drivers (mobility {model.mobility} by Eq. 1, "
            f"{model.n_driver_rows} driver(s))",
            details=["add drivers, or run --analysis dynamic"],
        )
    if model.mobility_after_drivers < 0:
        raise ModelError(
            f"the mechanism has {-model.mobility_after_drivers} more constraint(s) than coordinates "
            f"({model.n_rows} rows, {model.n_coords} coordinates); remove redundant joints or drivers"
        )


def _chord(model, ws: Workspace, q: np.ndarray, f: np.ndarray, lu: ScaledLU, tol: float, max_iter: int):
    """Newton iterations with a fixed (previous-step) Jacobian: cheap, linear convergence at a rate
    of order h. Returns (q, iterations, converged, the residual at q)."""
    pose = ws.pose
    for it in range(max_iter + 1):
        r = pose.residual(q, f)
        err = pose.error(r, f)
        if err <= tol:
            return q, it, True, r
        if not np.isfinite(err) or it == max_iter:
            return q, it, False, r
        q = q - lu.solve(r)
    return q, max_iter, False, r


def _extrapolate(times: np.ndarray, Q: np.ndarray, k: int) -> np.ndarray:
    """Quadratic Lagrange extrapolation of the positions to times[k] from the last three samples."""
    t = times[k]
    if k == 1:
        return Q[0]
    ts = times[max(0, k - 3) : k]
    qs = Q[max(0, k - 3) : k]
    w = np.ones(len(ts))
    for i in range(len(ts)):
        for j in range(len(ts)):
            if i != j:
                w[i] *= (t - ts[j]) / (ts[i] - ts[j])
    return w @ qs


# ------------------------------------------------------------------------------- batched solves
def _take(S: np.ndarray, idx) -> np.ndarray:
    return S if S.shape[0] == 1 else S[idx]


@dataclass
class BatchSolution:
    """Positions solved for a batch of samples, with what the run's guards need. `rcond` is a
    guaranteed lower bound of the reciprocal condition number of the scaled Jacobian where that
    bound clears `lockup_rcond`, and LAPACK's estimate (as in the sequential pass) where it does not."""

    q: np.ndarray  # (B, n)
    qd: np.ndarray | None  # (B, n), when fd was given
    qdd: np.ndarray | None  # (B, n), when fd and fdd were given
    error: np.ndarray  # (B,) scaled residual max-norm (m, rad; distance rows as |d| - f)
    converged: np.ndarray  # (B,) error <= tolerance
    det_sign: np.ndarray  # (B,) sign of det Phi_q
    rcond: np.ndarray | None  # (B,), when conditioning was asked for
    iterations: np.ndarray  # (B,) Newton iterations
    dense_samples: int  # samples the static pivot order did not suit (solved by dense LAPACK)
    lam: np.ndarray | None = None  # (B, m) the multipliers of inverse dynamics, when gravity was given


def solve_batch(
    model,
    ws: Workspace | None,
    q_seed: np.ndarray,
    f: np.ndarray,
    fd: np.ndarray | None = None,
    fdd: np.ndarray | None = None,
    settings: KinematicSettings = KinematicSettings(),
    conditioning: bool = True,
    polish: float = 0.01,
    gravity: np.ndarray | None = None,
) -> BatchSolution:
    """Newton-Raphson for many samples at once: seeds q_seed (B, n), driver values f (B, n_drivers),
    one sample per row with nothing shared between rows but the model's topology (time samples,
    sweep members, or both). Stacked residuals and Jacobians, one batched sparse LU per iteration
    (only the samples not yet converged iterate). With fd (and fdd), velocities (and accelerations)
    from the factorisation at the converged positions; `conditioning` adds the lock-up measure; with
    fd, fdd and `gravity` also the multipliers of inverse dynamics (Phi_q^T lambda = Q - M qdd) by a
    transposed solve with the same factorisation.
    A sample stops iterating when its residual is below `polish` x the tolerance, or below the
    tolerance and no longer falling (round-off), so every result is at round-off whatever its seed
    (`converged` is the tolerance test)."""
    q = np.array(q_seed, dtype=float)
    f = np.asarray(f, dtype=float)
    B = len(q)
    s_jac = row_scales(model, f)
    s_res = row_scales(model, f, angle=1.0)
    dc = column_scale(model)
    tol = settings.tolerance
    ws = workspace_for(model, ws)
    ev = ws.batches
    # each evaluation gives the residual and the Jacobian of one pose, so the Jacobian of the last
    # iterate (the converged pose) is there for the rates without another evaluation
    r, vals, data = ev.residual_and_jacobian(q, f, s_jac)
    err = np.abs(r * s_res).max(axis=1) if r.shape[1] else np.zeros(B)
    iterations = np.zeros(B, dtype=np.int64)
    active = np.flatnonzero(~(err <= polish * tol) & np.isfinite(err))
    posed = None  # samples whose last pose was evaluated in another (smaller) Data
    dense = 0
    for _ in range(settings.max_iterations):
        if not active.size:
            break
        # most samples still iterating: step them all (a step at round-off stays there), which is
        # cheaper than gathering and scattering a subset and evaluating the batch's pose again
        whole = 2 * len(active) >= B
        rows = slice(None) if whole else active
        fac = ws.factor(vals[rows])
        dense += len(fac.unstable)
        with np.errstate(invalid="ignore", over="ignore"):
            qa = q[rows] - fac.solve(_take(s_jac, rows) * r[rows]) * dc
        ra, va, sub = ev.residual_and_jacobian(qa, f[rows], _take(s_jac, rows))
        if whole:
            q, r, vals, data, posed = qa, ra, va, sub, None
        else:
            q[active], r[active], vals[active] = qa, ra, va
            posed = active if posed is None else np.union1d(posed, active)
        before = err[active]
        err[rows] = np.abs(ra * _take(s_res, rows)).max(axis=1)
        e = err[active]
        iterations[active] += 1
        done = (e <= polish * tol) | ((e <= tol) & (e >= 0.5 * before))
        active = active[~done & np.isfinite(e)]
    converged = err <= tol
    fac = ws.factor(vals)
    dense += len(fac.unstable)
    qd = qdd = lam = None
    if fd is not None:
        full, kernels = ev.state(B)
        if posed is not None or full is not data:  # that Data does not hold every final pose
            update_positions(model, full, q)
        qd, qdd, lam = _rates(model, fac, kernels, f, fd, fdd, s_jac, gravity)
    rcond = None
    if conditioning:
        rcond = fac.rcond_lower_bound()
        for i in np.flatnonzero(~(rcond >= settings.lockup_rcond)):
            A = np.zeros((model.n_rows, model.n_coords))
            np.add.at(A, (model.jac_rows, model.jac_cols), vals[i])
            rcond[i] = DenseLU(A).rcond() if np.all(np.isfinite(A)) else 0.0
    return BatchSolution(q, qd, qdd, err, converged, fac.det_sign(), rcond, iterations, dense, lam)


def _rates(model, fac, kernels: C.Kernels, f, fd, fdd, s_jac, gravity=None):
    """qd, qdd (when fdd is given) and lambda (when gravity is given too) of a batch whose poses
    kernels.data holds and whose scaled Jacobians `fac` has factorised: Phi_q qd = -Phi_t,
    Phi_q qdd = gamma, Phi_q^T lambda = Q - M qdd, with Phi_q = Dr^-1 Js Dc^-1."""
    data = kernels.data
    dc = column_scale(model)
    set_drivers(data, f, fd, fdd)
    qdd = lam = None
    with np.errstate(invalid="ignore", over="ignore"):
        qd = fac.solve(s_jac * kernels.velocity_rhs()) * dc
        if fdd is not None:
            update_velocities(model, data, qd)
            qdd = fac.solve(s_jac * kernels.gamma()) * dc
            if gravity is not None and model.n_rows == model.n_coords:
                data.gravity = np.asarray(gravity, dtype=float)
                rhs = evaluate_forces(model, data) - mass_diagonal(model) * qdd
                lam = fac.solve_transposed(rhs * dc) * s_jac
    return qd, qdd, lam


def batch_rates(model, ws: Workspace | None, q: np.ndarray, f: np.ndarray, fd: np.ndarray, fdd: np.ndarray,
                gravity=None):
    """Velocities (Phi_q qd = -Phi_t) and accelerations (Phi_q qdd = gamma) of a batch of solved
    positions q (B, n), by one batched LU of the scaled Jacobian; with `gravity` also the
    multipliers of inverse dynamics (else None). Returns (qd, qdd, lambda)."""
    s_jac = row_scales(model, f)
    ws = workspace_for(model, ws)
    ev = ws.batches
    _, vals, data = ev.residual_and_jacobian(q, f, s_jac)
    return _rates(model, ws.factor(vals), ev.state(len(q))[1], f, fd, fdd, s_jac, gravity)


def solve_rates(model, ws: Workspace | None, traj: Trajectory, chunk: int = 1024, upto: int | None = None,
                start: int = 0, gravity: np.ndarray | None = None) -> None:
    """Velocities and accelerations of the samples [start, upto) of a trajectory whose positions are
    solved, in batches of `chunk` samples; with `gravity`, the multipliers into traj.lam too."""
    ws = workspace_for(model, ws)
    N = len(traj) if upto is None else upto
    for a in range(start, N, chunk):
        b = min(N, a + chunk)
        traj.qd[a:b], traj.qdd[a:b], lam = batch_rates(model, ws, traj.q[a:b], traj.f[a:b], traj.fd[a:b],
                                                       traj.fdd[a:b], gravity)
        if lam is not None:
            traj.lam[a:b] = lam


# -------------------------------------------------------------------------------- interpolation
def _rows(a: np.ndarray | None, start: int, stop: int | None) -> np.ndarray | None:
    return None if a is None else a[start:stop]


def hermite(tn: np.ndarray, qn: np.ndarray, vn: np.ndarray, an: np.ndarray | None, ts: np.ndarray,
            nodes: int = 2) -> np.ndarray:
    """Piecewise Hermite interpolation through nodes (times tn, values qn, rates vn and, if given,
    second rates an) at the times ts: on each interval, the polynomial that matches the values and
    rates at the `nodes` nodes around it (the interval's two ends and, with more, as many on each
    side as there are; near the ends of tn, the nearest ones). Two nodes give the cubic (without an)
    or quintic Hermite polynomial of the interval. More give a higher degree, 3 nodes - 1 with an:
    its error is f^(3 nodes)(xi) / (3 nodes)! times the product of (t - node)^3, about 1e-15 of the
    quintic's on a smooth motion sampled 50 or more times a period (a four-bar's coupler point at 2
    rad/s and dt 0.02 s: quintic 6e-10 m, four nodes 6e-15 m)."""
    if nodes == 2:
        j = np.clip(np.searchsorted(tn, ts, side="right") - 1, 0, len(tn) - 2)
        h = (tn[j + 1] - tn[j])[:, None]
        u = ((ts - tn[j])[:, None]) / h
        u2 = u * u
        u3 = u2 * u
        if an is None:
            return ((2 * u3 - 3 * u2 + 1) * qn[j] + (u3 - 2 * u2 + u) * h * vn[j]
                    + (3 * u2 - 2 * u3) * qn[j + 1] + (u3 - u2) * h * vn[j + 1])
        u4 = u3 * u
        u5 = u4 * u
        hh = h * h
        return ((1 - 10 * u3 + 15 * u4 - 6 * u5) * qn[j] + (u - 6 * u3 + 8 * u4 - 3 * u5) * h * vn[j]
                + (0.5 * u2 - 1.5 * u3 + 1.5 * u4 - 0.5 * u5) * hh * an[j]
                + (10 * u3 - 15 * u4 + 6 * u5) * qn[j + 1] + (-4 * u3 + 7 * u4 - 3 * u5) * h * vn[j + 1]
                + (0.5 * u3 - u4 + 0.5 * u5) * hh * an[j + 1])
    return _hermite_stencil(tn, qn, vn, an, ts, nodes)


def _hermite_stencil(tn, qn, vn, an, ts, nodes: int) -> np.ndarray:
    """`hermite` over `nodes` nodes: Newton's divided differences on the nodes each repeated r
    times (r = 3 with second rates, else 2), where a difference over a repeated node is its rate
    (or half its second rate), evaluated in Newton's form; vectorised over ts, a loop over the
    polynomial's degree only."""
    n = len(tn)
    m = min(nodes, n)
    r = 2 if an is None else 3
    k = np.clip(np.searchsorted(tn, ts, side="right") - 1, 0, n - 2)  # the interval of each time
    first = np.clip(k - (m - 2) // 2, 0, n - m)
    idx = first[:, None] + np.arange(m)[None, :]  # (times, m) nodes around each time
    shape = qn.shape[1:]
    flat = [None if a is None else np.asarray(a, dtype=float).reshape(n, -1) for a in (qn, vn, an)]
    z = np.repeat(tn[idx], r, axis=1)  # (times, r m)
    rates = [np.repeat(a[idx], r, axis=1) for a in flat if a is not None]  # value, rate, second rate
    size = r * m
    repeat = np.arange(size) % r  # how far into its node's repeats each entry is
    column = rates[0]
    coefficients = [column[:, 0]]
    for order in range(1, size):
        span = (z[:, order:] - z[:, :size - order])[..., None]
        same = span == 0.0
        column = (column[:, 1:] - column[:, :-1]) / np.where(same, 1.0, span)
        if order < r:  # over one node repeated order + 1 times: its order-th rate / order!
            within = (repeat[:size - order] + order < r)[None, :, None]
            column = np.where(within, rates[order][:, :size - order] / math.factorial(order), column)
        coefficients.append(column[:, 0])
    out = coefficients[-1]
    for order in range(size - 2, -1, -1):
        out = coefficients[order] + (ts - z[:, order])[:, None] * out
    return out.reshape(len(ts), *shape)


# ----------------------------------------------------------------------------------- the run
def solve_kinematics(
    model,
    ws: Workspace | None,
    times: np.ndarray,
    functions: DriverFunctions | None = None,
    settings: KinematicSettings = KinematicSettings(),
    progress: Progress | None = None,
    q_start: np.ndarray | None = None,
    chunk: int = 1024,
    method: str = "batched",
    gravity: np.ndarray | None = None,
) -> Trajectory:
    """Positions, velocities and accelerations at every time in `times`; with `gravity`, also the
    multipliers of inverse dynamics (traj.lam: Phi_q^T lambda = Q - M qdd) from the factorisations
    that gave the rates.

    method "batched" (the default): a sequential pass on a coarse grid of driver values fixes the
    branch, batched Newton refines a finer grid and then every sample (seeded by Hermite
    interpolation of the level above), `chunk` samples per batch; any sample that fails a guard
    (convergence, the sign of det Phi_q, continuity with its neighbour and its seed, conditioning)
    is solved again by the sequential pass from the last good sample, which then raises the same
    error the sequential method would. method "sequential": every sample in time order, each Newton
    warm-started by extrapolation and iterated with the previous step's factorised Jacobian."""
    if method not in ("batched", "sequential"):
        raise ValueError(f"unknown kinematic method '{method}' (allowed: batched, sequential)")
    require_fully_driven(model)
    ws = workspace_for(model, ws)
    functions = functions or model.functions
    F, Fd, Fdd = functions.evaluate(times)
    N, n = len(times), model.n_coords
    traj = Trajectory(times, np.zeros((N, n)), np.zeros((N, n)), np.zeros((N, n)), F, Fd, Fdd,
                      None if gravity is None else np.zeros((N, model.n_rows)))
    q = initial_position(model, ws, functions, float(times[0]), settings) if q_start is None else q_start
    q, _, _ = newton(model, ws, q, F[0], settings.tolerance, settings.max_iterations)
    run = KinematicRun(model, ws, traj, settings, progress, chunk, gravity)
    try:
        run.start(q)
        if method == "sequential" or N < 8:
            run.sequential(0, N - 1)
        else:
            run.batched()
        run.rates(run.rated, N)
        run.first_multipliers()
    except NumericalError as exc:
        run.rates(run.rated, run.accepted)
        run.first_multipliers()
        exc.partial = traj.truncated(run.accepted)
        exc.partial.status, exc.partial.message, exc.partial.details = exc.status, exc.message, exc.details
        exc.partial.stats = run.stats
        raise
    except KeyboardInterrupt:
        run.rates(run.rated, run.accepted)
        run.first_multipliers()
        partial = traj.truncated(run.accepted)
        partial.status = "interrupted"
        partial.message = f"interrupted at t = {times[min(run.accepted, N - 1)]:.6g} s"
        raise RunInterrupted(partial.message, partial=partial) from None
    traj.stats = run.stats
    return traj


class KinematicRun:
    """The state of one kinematic run (`solve_kinematics`): samples [0, accepted) have their final
    positions, samples [0, rated) their rates too. Its passes can be run one by one (a benchmark
    times them): `start` (sample 0), `coarse` (the sequential pass over the coarse grid), `level1`
    and `refine` (the batched levels), `sequential` (the fallback)."""

    def __init__(self, model, ws: Workspace, traj: Trajectory, settings: KinematicSettings, progress, chunk: int,
                 gravity=None):
        self.model, self.ws, self.traj, self.settings, self.progress = model, ws, traj, settings, progress
        self.gravity = gravity
        self.chunk = max(8, int(chunk))
        self.times, self.F, self.Fd, self.Fdd = traj.time, traj.f, traj.fd, traj.fdd
        self.Q, self.QD, self.QDD = traj.q, traj.qd, traj.qdd
        self.N = len(traj)
        self.accepted = self.rated = 0
        self.cs = column_scale(model)
        self.sign: int | None = None
        self.qd0 = None
        self.every = max(1, self.N // 100)
        self.stats = {"method": "sequential", "coarse_nodes": 0, "refine_nodes": 0, "batched_samples": 0,
                      "sequential_samples": 0, "restarts": 0, "newton_iterations": 0, "full_newton_steps": 0,
                      "dense_fallback": 0}
        # cumulative driver travel in units of the coarse and the refining steps
        s = settings
        limits = np.array([
            [s.coarse_angle_step, s.refine_angle_step] if d.unit == "rad"
            else [s.coarse_length_step * model.length_scale, s.refine_length_step * model.length_scale]
            for d in model.drivers
        ]).reshape(-1, 2)
        cols = [d.column for d in model.drivers]
        travel = np.zeros((self.N, len(cols)))
        if self.N > 1 and cols:
            travel[1:] = np.cumsum(np.abs(np.diff(self.F[:, cols], axis=0)), axis=0)
        self.travel = [travel / limits[:, 0], travel / limits[:, 1]]

    def _report(self) -> None:
        if self.progress is not None:
            self.progress(self.accepted, self.N)

    def _accept(self, idx: np.ndarray, q, qd, qdd, lam=None) -> None:
        self.Q[idx], self.QD[idx], self.QDD[idx] = q, qd, qdd
        if lam is not None:
            self.traj.lam[idx] = lam
        self.accepted = self.rated = int(idx[-1]) + 1

    def rates(self, a: int, b: int) -> None:
        if b > a:
            solve_rates(self.model, self.ws, self.traj, self.chunk, upto=b, start=a, gravity=self.gravity)
        self.rated = max(self.rated, b)

    def first_multipliers(self) -> None:
        """Sample 0's multipliers (its rates come from its own LU, `start`)."""
        if self.gravity is None or self.rated < 1:
            return
        model, tr = self.model, self.traj
        rhs = applied_forces(model, tr.q[:1], tr.qd[:1], self.gravity) - mass_diagonal(model) * tr.qdd[:1]
        tr.lam[:1] = solve_transposed(model, self.ws, tr.q[:1], tr.f[:1], rhs)

    # ---------------------------------------------------------------------------- sequential
    def start(self, q: np.ndarray) -> None:
        model, F, Fd, Fdd = self.model, self.F, self.Fd, self.Fdd
        pose = self.ws.pose
        lu = ScaledLU(model, self.ws, q, F[0])
        self._check_conditioning(lu, 0)  # a start at a singular pose is a lock-up, before any step from it
        q = q - lu.solve(pose.residual(q, F[0]))  # to round-off, as later samples
        lu = ScaledLU(model, self.ws, q, F[0])
        self.sign = lu.lu.det_sign()
        self.Q[0] = q
        self.accepted = 1
        # sample 0's rates by its own LU: the batched plan is built later, on poses spread over the run
        self.qd0 = self.QD[0] = lu.solve(pose.velocity_rhs(F[0], Fd[0]))
        self.QDD[0] = lu.solve(pose.gamma(q, self.qd0, F[0], Fd[0], Fdd[0]))
        self.rated = 1
        if self.progress is not None and self.N == 1:
            self.progress(1, 1)

    def _check_conditioning(self, lu: ScaledLU, k: int) -> None:
        rc = lu.lu.rcond()
        if rc < self.settings.lockup_rcond:
            self._raise_singular(lu.J, k, rc)

    def _raise_singular(self, J, k: int, rc: float):
        t, f = self.times[k], self.F[k]
        raise _lockup(self.model, J, f,
                      f"lock-up at t = {t:.6g} s ({describe_drivers(self.model, f)}): the constraint "
                      f"Jacobian is singular (reciprocal condition {rc:.2g} < {self.settings.lockup_rcond:g})")

    def sequential(self, a: int, b: int) -> None:
        """Samples a+1 .. b in time order, sample a (and those before it) solved."""
        model, s, times, F, Q = self.model, self.settings, self.times, self.F, self.Q
        lu = ScaledLU(model, self.ws, Q[a], F[a])
        for k in range(a + 1, b + 1):
            q_pred = Q[0] + (times[1] - times[0]) * self.qd0 if k == 1 else _extrapolate(times, Q, k)
            q, it, ok, r = _chord(model, self.ws, q_pred, F[k], lu, s.tolerance, 8)
            self.stats["newton_iterations"] += it
            if not ok:
                self.stats["full_newton_steps"] += 1
                q, it, err = newton(model, self.ws, q_pred, F[k], s.tolerance, s.max_iterations)
                self.stats["newton_iterations"] += it
                if not err <= s.tolerance:
                    raise _lockup(model, C.jacobian(model, q[None])[0], F[k],
                                  f"lock-up at t = {times[k]:.6g} s ({describe_drivers(model, F[k])}): "
                                  f"Newton did not converge (residual {err:.3g})")
                r = self.ws.pose.residual(q, F[k])
            lu = ScaledLU(model, self.ws, q, F[k])
            q = q - lu.solve(r)  # one full Newton correction at the converged pose: to round-off
            # a singular pose first: there the sign of det is round-off, and the stop is a lock-up
            self._check_conditioning(lu, k)
            _check_branch(model, self.ws, Q[k - 1], q_pred, q, self.sign, F[k], f"stepping to t = {times[k]:.6g} s",
                          s.branch_ratio, lu.lu)
            Q[k] = q
            self.accepted = k + 1
            self.stats["sequential_samples"] += 1
            if self.progress is not None and (k % self.every == 0 or k == self.N - 1):
                self.progress(k + 1, self.N)

    # ------------------------------------------------------------------------------- batched
    def _stride(self, i: int, level: int) -> int:
        """The most samples from i over which no driver travels more than one step of `level`."""
        tr = self.travel[level]
        j = self.N - 1
        for d in range(tr.shape[1]):
            j = min(j, int(np.searchsorted(tr[:, d], tr[i, d] + 1.0 + 1e-9, side="right")) - 1)
        return max(1, min(j - i, self.chunk - 1))

    def _newton_lu(self, q: np.ndarray, f: np.ndarray, tol: float, max_iter: int):
        """Newton for one sample with the scaled LU; returns (q, iterations, error, the LU at the last
        iterate before q)."""
        model = self.model
        pose = self.ws.pose
        q = q.copy()
        lu = None
        for it in range(max_iter + 1):
            r = pose.residual(q, f)
            err = pose.error(r, f)
            if err <= tol or not np.isfinite(err) or it == max_iter:
                break
            lu = ScaledLU(model, self.ws, q, f)
            with np.errstate(invalid="ignore", over="ignore"):
                q -= lu.solve(r)
        if lu is None:
            lu = ScaledLU(model, self.ws, q, f)
        return q, it, err, lu

    def coarse(self, a: int):
        """The sequential pass over a coarse grid of driver values from the solved sample a: knots
        (sample indices), their positions and rates. Steps are halved where Newton fails or the
        guards object; `failed_to` is where the pass gave up (the sequential pass takes over), or None."""
        model, s, times, F, Fd = self.model, self.settings, self.times, self.F, self.Fd
        tol = max(s.tolerance, s.coarse_tolerance * model.length_scale)
        q = self.Q[a]
        lu = ScaledLU(model, self.ws, q, F[a])
        pose = self.ws.pose
        v = lu.solve(pose.velocity_rhs(F[a], Fd[a]))
        knots, qs, vs = [a], [q], [v]
        acc = None
        i, stride = a, None
        while i < self.N - 1:
            smax = self._stride(i, 0)
            smin = max(1, smax // 16)
            stride = smax if stride is None else min(stride, smax)
            while True:
                j = min(self.N - 1, i + stride)
                h = times[j] - times[i]
                pred = q + h * v if acc is None else q + h * v + (0.5 * h * h) * acc
                q_new, it, err, lu_new = self._newton_lu(pred, F[j], tol, s.max_iterations)
                ok = bool(err <= tol)
                if ok:
                    step = float(np.max(np.abs((q_new - q) * self.cs)))
                    corr = float(np.max(np.abs((q_new - pred) * self.cs)))
                    ok = corr <= s.branch_ratio * step + 1e-9 * model.length_scale and lu_new.lu.det_sign() == self.sign
                if ok:
                    break
                if stride <= smin:
                    return knots, qs, vs, min(self.N - 1, i + smax)
                stride = max(smin, stride // 2)
            v_new = lu_new.solve(pose.velocity_rhs(F[j], Fd[j]))
            acc = (v_new - v) / h
            q, v, i = q_new, v_new, j
            knots.append(j)
            qs.append(q)
            vs.append(v)
            if it <= 3 and corr <= 0.05 * step:
                stride = 2 * stride
        return knots, qs, vs, None

    def batched(self) -> None:
        self.stats["method"] = "batched"
        a = self.accepted - 1
        while a < self.N - 1:
            knots, qs, vs, failed_to = self.coarse(a)
            self.stats["coarse_nodes"] += len(knots) - 1
            knots, qs, vs = np.array(knots), np.array(qs), np.array(vs)
            level1 = self.level1(knots, qs, vs) if len(knots) > 1 else None
            restart = None
            c = 0
            while c < len(knots) - 1 and restart is None:
                d = c + 1
                while d < len(knots) - 1 and knots[d + 1] - knots[c] <= self.chunk:
                    d += 1
                restart = self.refine(knots[c : d + 1], qs[c : d + 1], level1, c)
                c = d
            if restart is not None:
                self.stats["restarts"] += 1
                a = restart
                continue
            a = knots[-1]
            if failed_to is not None:
                self.sequential(a, failed_to)
                self.rates(a + 1, failed_to + 1)
                a = failed_to

    def _continuity(self, q, seed, prev) -> np.ndarray:
        """Samples whose Newton correction of the seed is large beside the step from the previous
        sample (the sequential pass's branch test)."""
        cs = self.cs
        corr = np.abs((q - seed) * cs).max(axis=1)
        step = np.abs((q - prev) * cs).max(axis=1)
        return ~(corr <= self.settings.branch_ratio * step + 1e-9 * self.model.length_scale)

    def level1(self, knots: np.ndarray, kq: np.ndarray, kv: np.ndarray):
        """Level 1 of the batched refinement, for every interval of the coarse pass at once: a finer
        grid seeded by cubic Hermite through the knots, solved in batches. Returns (node indices,
        positions, velocities, accelerations, and which knot intervals hold a node that failed a guard)."""
        model, s, times, F, Fd, Fdd = self.model, self.settings, self.times, self.F, self.Fd, self.Fdd
        tr = self.travel[1]
        pieces = []
        for i, j in zip(knots[:-1], knots[1:], strict=True):
            parts = int(np.ceil(np.max(tr[j] - tr[i], initial=0.0) - 1e-9))
            pieces.append(np.round(np.linspace(i, j, max(1, parts) + 1)).astype(np.int64)[:-1])
        idx1 = np.unique(np.concatenate(pieces + [knots[-1:]]))
        seed1 = hermite(times[knots], kq, kv, None, times[idx1])
        q1, qd1, qdd1 = np.empty_like(seed1), np.empty_like(seed1), np.empty_like(seed1)
        bad1 = np.zeros(len(idx1), dtype=bool)
        for a in range(0, len(idx1), self.chunk):
            b = min(len(idx1), a + self.chunk)
            ix = idx1[a:b]
            sol = solve_batch(model, self.ws, seed1[a:b], F[ix], Fd[ix], Fdd[ix], s, conditioning=False)
            q1[a:b], qd1[a:b], qdd1[a:b] = sol.q, sol.qd, sol.qdd
            bad1[a:b] = ~sol.converged | (sol.det_sign != self.sign)
            self.stats["newton_iterations"] += int(sol.iterations.sum())
            self.stats["dense_fallback"] += sol.dense_samples
        prev1 = np.concatenate([self.Q[knots[0]][None], q1[:-1]])
        bad1 |= self._continuity(q1, seed1, prev1)
        bad1[0] = False  # knots[0] is solved already
        bad_interval = np.zeros(len(knots) - 1, dtype=bool)
        np.logical_or.at(bad_interval, np.clip(np.searchsorted(knots, idx1[bad1]) - 1, 0, len(knots) - 2), True)
        self.stats["refine_nodes"] += len(idx1) - 1
        return idx1, q1, qd1, qdd1, bad_interval

    def refine(self, knots: np.ndarray, kq: np.ndarray, level1, first: int) -> int | None:
        """Batched refinement of the samples after knots[0] up to knots[-1] (knot intervals `first`, ...
        of `level1`); returns the sample to restart the coarse pass from when the sequential pass left
        the knots' branch, else None."""
        model, s, times, F, Fd, Fdd = self.model, self.settings, self.times, self.F, self.Fd, self.Fdd
        nodes, q1, qd1, qdd1, bad_intervals = level1
        lo, hi = np.searchsorted(nodes, knots[0]), np.searchsorted(nodes, knots[-1], side="right")
        idx1 = nodes[lo:hi]
        bad_interval = bad_intervals[first : first + len(knots) - 1]
        # level 2: every sample, seeded by quintic Hermite through the finer grid
        idx2 = np.arange(knots[0] + 1, knots[-1] + 1)
        seed2 = hermite(times[idx1], q1[lo:hi], qd1[lo:hi], qdd1[lo:hi], times[idx2])
        sol2 = solve_batch(model, self.ws, seed2, F[idx2], Fd[idx2], Fdd[idx2], s, gravity=self.gravity)
        prev2 = np.concatenate([self.Q[knots[0]][None], sol2.q[:-1]])
        interval = np.searchsorted(knots, idx2) - 1
        bad2 = (~sol2.converged | (sol2.det_sign != self.sign) | self._continuity(sol2.q, seed2, prev2)
                | ~(sol2.rcond >= s.lockup_rcond) | bad_interval[interval])
        self.stats["newton_iterations"] += int(sol2.iterations.sum())
        self.stats["dense_fallback"] += sol2.dense_samples
        pos = 0
        while True:
            bad = np.flatnonzero(bad2[pos:])
            if not bad.size:
                self._accept(idx2[pos:], sol2.q[pos:], sol2.qd[pos:], sol2.qdd[pos:], _rows(sol2.lam, pos, None))
                self.stats["batched_samples"] += len(idx2) - pos
                self._report()
                return None
            b = pos + int(bad[0])
            if b > pos:
                self._accept(idx2[pos:b], sol2.q[pos:b], sol2.qd[pos:b], sol2.qdd[pos:b], _rows(sol2.lam, pos, b))
                self.stats["batched_samples"] += b - pos
            k = int(idx2[b])
            e = int(knots[interval[b] + 1])
            self.sequential(k - 1, e)
            self.rates(k, e + 1)
            if e == knots[-1]:
                return None
            if np.max(np.abs((self.Q[e] - kq[interval[b] + 1]) * self.cs)) > 1e-6 * model.length_scale:
                return e
            pos = e - int(idx2[0]) + 1
