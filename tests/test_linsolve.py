"""The sparse path (ordering and CSC structure reused) solves what the dense LU solves."""

import numpy as np

from horseleg_cli.core.linsolve import DenseLU, SparseLU, choose


def test_sparse_lu_matches_dense_on_a_fixed_pattern():
    rng = np.random.default_rng(1)
    n = 60
    rows = np.concatenate([np.arange(n), rng.integers(0, n, 200)])
    cols = np.concatenate([np.arange(n), rng.integers(0, n, 200)])
    pairs = np.unique(np.stack([rows, cols], 1), axis=0)  # a fixed pattern without duplicates
    rows, cols = pairs[:, 0], pairs[:, 1]
    lu = SparseLU(rows, cols, (n, n))
    for _ in range(3):  # the same pattern, new values each time
        vals = rng.normal(size=len(rows)) + np.where(rows == cols, 10.0, 0.0)
        A = np.zeros((n, n))
        A[rows, cols] = vals
        b = rng.normal(size=n)
        x = lu.factor(vals).solve(b)
        assert np.allclose(A @ x, b, atol=1e-10)
        assert np.allclose(x, DenseLU(A).solve(b), atol=1e-10)


def test_dense_lu_determinant_sign_and_condition():
    A = np.array([[0.0, 1.0], [1.0, 0.0]])  # det = -1
    assert DenseLU(A).det_sign() == -1
    assert DenseLU(np.diag([2.0, 3.0])).det_sign() == 1
    assert DenseLU(np.diag([1.0, 1e-14])).rcond() < 1e-12


def test_choice_by_size():
    assert choose(84) == "dense" and choose(2000) == "sparse" and choose(84, "sparse") == "sparse"
