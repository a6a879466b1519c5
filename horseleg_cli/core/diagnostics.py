"""Structural checks at one pose: rank of Phi_q, redundant and missing constraints, singular poses."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from horseleg_cli.core import constraints as C
from horseleg_cli.core.jacobian import involved_owners, scaled_jacobian
from horseleg_cli.core.newton import KinematicSettings
from horseleg_cli.errors import LockupError

RANK_TOL = 1e-9  # singular values below this fraction of the largest count as zero


@dataclass
class RankReport:
    rows: int
    coords: int
    rank: int
    mobility: int  # Eq. (1): 3 n_b - joint rows
    dof_after_drivers: int  # coordinates - rank, with drivers
    redundant: list[str] = field(default_factory=list)  # owners of rows that depend on others
    free_bodies: list[str] = field(default_factory=list)  # bodies that move in an unconstrained motion

    def to_json(self) -> dict:
        return self.__dict__.copy()


def rank_report(model, q: np.ndarray, f: np.ndarray) -> RankReport:
    """Rank of the scaled Jacobian at q; names dependent rows (by QR with column pivoting of
    Phi_q^T) and the bodies of the free motions (null space of Phi_q)."""
    n, m = model.n_coords, model.n_rows
    if m == 0:
        return RankReport(0, n, 0, model.mobility, n, [], list(model.body_names))
    Js = scaled_jacobian(model, q, f)
    s = np.linalg.svd(Js, compute_uv=False)
    rank = int(np.sum(s > RANK_TOL * s[0])) if s.size else 0
    redundant: list[str] = []
    if rank < m:
        import scipy.linalg as sla  # QR with column pivoting

        _, _, piv = sla.qr(Js.T, pivoting=True, mode="economic")
        for row in sorted(piv[rank:]):
            owner = model.row_owner[row]
            if owner not in redundant:
                redundant.append(owner)
    free: list[str] = []
    if rank < n:
        _, _, Vt = np.linalg.svd(Js)
        null = Vt[rank:]  # rows span the free motions (scaled coordinates)
        motion = np.abs(null).reshape(null.shape[0], model.n_bodies, 3).max(axis=(0, 2))
        free = [model.body_names[i] for i in np.flatnonzero(motion > 1e-6 * max(motion.max(), 1e-300))]
    return RankReport(m, n, rank, model.mobility, n - rank, redundant, free)


def singular_pose(model, q: np.ndarray, f: np.ndarray, where: str,
                  lockup_rcond: float = KinematicSettings.lockup_rcond) -> LockupError | None:
    """A lock-up error when the square Jacobian of a fully driven mechanism is singular at q (its
    scaled reciprocal condition below the lock-up threshold): a toggle or dead point, where Newton
    cannot start. None otherwise (or when the mechanism is not square)."""
    if model.n_rows != model.n_coords or model.n_rows == 0:
        return None
    Js = scaled_jacobian(model, q, f)
    s = np.linalg.svd(Js, compute_uv=False)
    rcond = float(s[-1] / s[0]) if s[0] > 0 else 0.0
    if rcond >= lockup_rcond:
        return None
    J = C.jacobian(model, q[None])[0]
    return LockupError(
        f"the mechanism is at a singular pose {where} (a toggle or dead point: the constraint Jacobian "
        f"loses rank there, reciprocal condition {rcond:.2g}), so the assembly cannot start from it",
        details=[f"joints involved: {', '.join(involved_owners(model, J, f))}",
                 "move a point of the reference pose off the line (that also picks the assembly branch), "
                 "or start the driver away from the toggle"],
    )
