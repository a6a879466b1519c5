"""Structural checks at the assembled pose: rank of Phi_q, redundant and missing constraints."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from horseleg_cli.core import constraints as C
from horseleg_cli.core.kinematics import column_scale, row_scale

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
    J = C.jacobian(model, q[None])[0]
    Js = row_scale(model, f)[:, None] * J * column_scale(model)[None, :]
    s = np.linalg.svd(Js, compute_uv=False)
    rank = int(np.sum(s > RANK_TOL * s[0])) if s.size else 0
    redundant: list[str] = []
    if rank < m:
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
