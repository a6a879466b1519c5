"""The scaled constraint Jacobian Js = Dr Phi_q Dc, and the solves by its LU.

Positions are in metres and angles in radians, so a raw Jacobian mixes units and its conditioning
says little. The scaled one reads every coordinate in metres (angle columns times the mechanism's
size, `column_scale`) and every row in metres (angle rows times the size, distance rows divided by
their length, `row_scale`): the lock-up test, the branch test and the tolerances all read it.

- `row_scale` (one sample), `row_scales` (a batch), `column_scale`, `scaled_residual_norm` (the
  residual norm the tolerances are written in) and `scaled_jacobian` (dense, one pose);
- `involved_owners`: the joints and drivers of a near-dependency (a lock-up's message);
- `ScaledLU`: the dense LU of Js at one pose (solves, conditioning, the sign of det);
- `solve_transposed`: Phi_q^T x = rhs at many poses by the workspace's batched sparse LU (the
  multipliers of inverse dynamics).

The functions that factorise take the model's `Workspace` (`core.workspace`): its single-sample
evaluator and its batched LU plan.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from horseleg_cli.core import constraints as C
from horseleg_cli.core.linsolve import DenseLU

if TYPE_CHECKING:
    from horseleg_cli.core.workspace import Workspace


def column_scale(model) -> np.ndarray:
    """Multiplies angle coordinates by the mechanism's size so every coordinate reads in metres."""
    s = np.ones(model.n_coords)
    s[2::3] = model.length_scale
    return s


def row_scale(model, f: np.ndarray, angle: float | None = None) -> np.ndarray:
    """Brings every constraint row to metres: angle rows times `angle` (default the mechanism's
    size; 1 keeps them in rad), distance rows over f (so they read |d| - f)."""
    angle = model.length_scale if angle is None else angle
    s = np.ones(model.n_rows)
    s[model.row_angle] = angle
    s[model.distance_rows] = 1.0 / np.maximum(np.abs(f[model.distance_columns]), 1e-12)
    return s


def row_scales(model, F: np.ndarray, angle: float | None = None) -> np.ndarray:
    """`row_scale` for every sample of F (B, n_drivers): (B, m), or (1, m) when one scale serves
    every sample (no distance driver, or every one held at one value)."""
    F = np.asarray(F, dtype=float)
    cols = [d.column for d in model.drivers if d.kind == "distance"]
    if len(F) == 0 or not cols or np.all(F[:, cols] == F[0, cols]):
        return row_scale(model, F[0] if len(F) else np.zeros(model.functions.count), angle)[None]
    key, first, inverse = np.unique(F[:, cols], axis=0, return_index=True, return_inverse=True)
    return np.array([row_scale(model, F[i], angle) for i in first])[inverse.ravel()]


def scaled_residual_norm(model, r: np.ndarray, f: np.ndarray) -> float:
    """Max-norm of the residual, positions in m and angles in rad, distance rows as |d| - f."""
    return float(np.max(np.abs(r * row_scale(model, f, angle=1.0)))) if r.size else 0.0


def scaled_jacobian(model, q: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Js = Dr Phi_q Dc at one pose q with the drivers at f, dense (m, n)."""
    J = C.jacobian(model, q[None])[0]
    return row_scale(model, f)[:, None] * J * column_scale(model)[None, :]


def involved_owners(model, J: np.ndarray, f: np.ndarray, limit: int = 6) -> list[str]:
    """Joints and drivers whose rows make up the near-dependency of the scaled Jacobian."""
    Js = row_scale(model, f)[:, None] * J * column_scale(model)[None, :]
    try:
        U, S, _ = np.linalg.svd(Js)
    except np.linalg.LinAlgError:
        return []
    u = np.abs(U[:, -1]) if Js.shape[0] <= Js.shape[1] else np.abs(U[:, Js.shape[1] - 1])
    order = np.argsort(-u)
    owners: list[str] = []
    for row in order:
        if u[row] < 0.1 * u[order[0]]:
            break
        name = model.row_owner[row]
        if name not in owners:
            owners.append(name)
        if len(owners) >= limit:
            break
    return owners


class ScaledLU:
    """LU of the scaled Jacobian Js = Dr J Dc at one pose, used to solve J x = b, to estimate the
    conditioning (lock-up) and to read the sign of det J (branch; Dr, Dc are positive). `J` is the
    unscaled Jacobian at the pose."""

    def __init__(self, model, ws: Workspace, q: np.ndarray, f: np.ndarray):
        pose = ws.pose
        self.J = pose.jacobian(q)
        self.dr = pose.row_scale(f)
        self.dc = pose.dc
        self.lu = DenseLU(self.dr[:, None] * self.J * self.dc[None, :])

    def solve(self, b: np.ndarray) -> np.ndarray:
        return self.dc * self.lu.solve(self.dr * b)


def solve_transposed(model, ws: Workspace, q: np.ndarray, f: np.ndarray, rhs: np.ndarray, data=None) -> np.ndarray:
    """x with Phi_q^T x = rhs at each of the poses q (B, n) (the multipliers of inverse dynamics), by
    the workspace's batched LU of the scaled Jacobian Js = Dr Phi_q Dc: Phi_q^T x = rhs is
    Js^T (x / Dr) = Dc rhs. A singular sample gives NaN. `data`: a Data of the B poses, evaluated
    already (`data.update_positions`), whose Jacobian slots are then filled in place."""
    s_jac = row_scales(model, f)
    if data is None:
        values = ws.batches.scaled_jacobian_values(q, s_jac)
    else:
        values = ws.batches.scaled_values(C.evaluate_jacobian(model, data), s_jac)
    fac = ws.factor(values)
    with np.errstate(invalid="ignore", over="ignore"):
        return fac.solve_transposed(rhs * column_scale(model)) * s_jac
