"""Linear solvers for the constraint Jacobian and the KKT matrix.

Measured (benchmarks/README.md, 2026-12-13, medians, 1 BLAS thread): for one leg a dense LAPACK LU
beats SuperLU by a wide margin (KKT of 42 unknowns: 22 us dense against ~210 us sparse; 84: 63 us
against ~240 us), because the factorisation is tiny and scipy's sparse wrappers cost more than the
arithmetic. The whole equations-of-motion call breaks even near 200 unknowns (about 130 with the
structure precomputed as below); at 1008 unknowns sparse is 17x faster, at 2016 57x. For many small
systems at once (time samples), batched dense solves beat one block-diagonal SuperLU by 1.4-10x at
one-leg size. `choose` picks by size; `--linear-solver dense|sparse` overrides it.

The sparse path orders the columns once (COLAMD, on the fixed pattern) and then factorises with that
ordering fixed ("NATURAL" on the pre-permuted matrix), so the pattern's ordering is reused.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

SPARSE_THRESHOLD = 140  # unknowns; below it dense LU is faster (measured break-even ~136)


def choose(n_unknowns: int, requested: str = "auto") -> str:
    if requested not in ("auto", "dense", "sparse"):
        raise ValueError(f"unknown linear solver '{requested}' (allowed: auto, dense, sparse)")
    if requested != "auto":
        return requested
    return "sparse" if n_unknowns >= SPARSE_THRESHOLD else "dense"


class DenseLU:
    """LU of a square matrix with the extras the kinematic loop needs: the reciprocal condition
    number (1-norm estimate, LAPACK gecon) and the sign of the determinant (the branch invariant)."""

    def __init__(self, A: np.ndarray):
        self.lu, self.piv = sla.lu_factor(A, check_finite=False)
        self._anorm = float(np.abs(A).sum(axis=0).max())

    def solve(self, b: np.ndarray) -> np.ndarray:
        return sla.lu_solve((self.lu, self.piv), b, check_finite=False)

    def rcond(self) -> float:
        if self._anorm == 0:
            return 0.0
        rc, info = sla.lapack.dgecon(self.lu, self._anorm, norm="1")
        return float(rc)

    def det_sign(self) -> int:
        d = np.diag(self.lu)
        swaps = int(np.count_nonzero(self.piv != np.arange(len(self.piv))))
        s = (-1) ** swaps * int(np.prod(np.sign(d)))
        return int(s)


class SparseLU:
    """SuperLU with a column ordering computed once for the fixed pattern and reused, and the CSC
    structure of the column-permuted matrix computed once, so a factorisation only gathers values
    (building a scipy matrix from COO each time costs more than the ordering it saves)."""

    def __init__(self, rows: np.ndarray, cols: np.ndarray, shape: tuple[int, int]):
        rows, cols = np.asarray(rows), np.asarray(cols)
        probe = sp.csc_matrix((np.random.default_rng(0).uniform(1, 2, len(rows)), (rows, cols)), shape=shape)
        self.perm_c = spla.splu(probe, permc_spec="COLAMD").perm_c
        newcol = np.argsort(self.perm_c)[cols]  # the permuted column of every entry
        self.order = np.lexsort((rows, newcol))  # CSC order: by column, then row
        self.indices = rows[self.order].astype(np.int32)
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(newcol, minlength=shape[1]))]).astype(np.int32)
        self.shape = shape

    def factor(self, values: np.ndarray) -> _SparseFactor:
        A = sp.csc_matrix((values[self.order], self.indices, self.indptr), shape=self.shape)
        return _SparseFactor(spla.splu(A, permc_spec="NATURAL"), self.perm_c)


class _SparseFactor:
    def __init__(self, lu, perm_c):
        self.lu, self.perm_c = lu, perm_c

    def solve(self, b: np.ndarray) -> np.ndarray:
        y = self.lu.solve(b)
        x = np.empty_like(y)
        x[self.perm_c] = y
        return x


def min_norm_step(J: np.ndarray, r: np.ndarray) -> np.ndarray:
    """dq = -J^T (J J^T)^-1 r, least squares where J J^T is singular (redundant rows)."""
    JJt = J @ J.T
    try:
        c, low = sla.cho_factor(JJt, check_finite=False)
        y = sla.cho_solve((c, low), r, check_finite=False)
    except (np.linalg.LinAlgError, ValueError):
        y = np.linalg.lstsq(JJt, r, rcond=None)[0]
    return -J.T @ y
