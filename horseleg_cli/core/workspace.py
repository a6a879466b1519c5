"""The workspace of one model's solves: the buffers, evaluators and LU plan that the solvers reuse
from one call to the next. The caller owns it and passes it in, as MuJoCo's mjData is passed beside
its mjModel; the core keeps nothing between calls.

A `Workspace` belongs to one model and holds:
- `pose`, the single-sample evaluator (`Pose`: a single-state Data with the family kernels bound
  to it) of the assembly, the continuation to t = 0, and the coarse and sequential passes;
- `motion`, the single-state Data and kernels of the equations of motion (a Data of its own: the
  pose's remembers which q it holds);
- `batches`, the batched evaluator (`Batches`): one Data of the largest batch asked for, each
  smaller batch a view of its first states (`Data.head`), with the kernels bound to the last
  `SIZES` sizes asked for;
- the batched LU plan of the scaled Jacobian (`factor`), chosen on the first values factorised;
- `decomposition`, the model's closed-form decomposition (`model.decompose`), read once: whether
  `kinematics.solve_kinematics` takes the closed-form solver (`core.constructive`) or Newton;
- the closed-form solver's residual-guard buffers (`guard`: a Data of the largest number of
  samples asked for, a smaller run a view of its first states).

Memory is bounded by construction: two single-state Data, one batched Data of the largest batch
size asked for (at most the solver's chunk, 1024 samples, unless a caller asks `solve_batch` for
more), at most `SIZES` sets of kernels over views of it, a plan with at most
2 x `PLAN_REFERENCES` reference matrices, and one set of guard buffers of the longest closed-form
solve asked for (a run's segment: at most `simulation.run.SEGMENT` samples). Nothing in the core
refers to a workspace after a call returns, so dropping it (with its model) frees all of it.

The pivot order of a plan depends on the values it was chosen on, so a run's last bits depend on
what ran before it on the same workspace, and on nothing else in the process. Runs that share a
workspace are therefore always the same runs in the same order, whatever the mode: a sweep group,
the driver levels of one fit candidate, of `classify` or of `validate`'s cycle check; `--jobs N`
gives the same bits as a serial sweep. The buffers never change a result: a solver writes every
buffer before it reads it. A workspace serves one solve at a time (one thread; the equations of
motion made last own its `motion` Data).

The solvers take the workspace second, `f(model, ws, ...)`, and accept None in its place: a fresh
workspace for that call (`workspace_for`). That is not hidden state: it lives and dies within the
call and gives the numbers any fresh workspace gives, so a one-off solve (a check's assembly, a
fit's reference pose, a test) need not manage one; a caller that solves the same model again
passes its workspace, to reuse the buffers and the plan (4 to 24 ms to build). The building
blocks of `core.jacobian` take a workspace and never make one.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from horseleg_cli.core import constraints as C
from horseleg_cli.core.data import Data, set_drivers, update_positions, update_velocities
from horseleg_cli.core.jacobian import column_scale, row_scale
from horseleg_cli.core.linsolve import BatchedFactor, BatchedSparseLU
from horseleg_cli.model.decompose import Decomposition, NotDecomposable, decompose, structure_key

SIZES = 8  # batch sizes whose kernels a workspace keeps bound (a run asks for about five)
PLAN_REFERENCES = 48  # reference matrices a plan is chosen on (twice as many once refreshed)


class Pose:
    """One sample of one model evaluated in place (a single-state Data and its bound kernels): the
    lean path of every single-sample solve (assembly, continuation, the coarse and the sequential
    passes), about a third of the cost of the batched API called with one sample. Results are fresh
    arrays; the buffers are reused."""

    def __init__(self, model):
        self.model = model
        self.data = Data(model, None)
        self.kernels = C.Kernels(model, self.data)
        self.dc = column_scale(model)
        self._rows = {a: row_scale(model, np.ones(model.functions.count), a)
                      for a in (1.0, float(model.length_scale))}
        self._distance = (model.distance_rows, model.distance_columns) if len(model.distance_rows) else None
        self._at: np.ndarray | None = None  # the q whose pose the Data holds

    def _positions(self, q: np.ndarray) -> None:
        if self._at is None or not np.array_equal(self._at, q):
            update_positions(self.model, self.data, q)
            self._at = self.data.q

    def row_scale(self, f: np.ndarray, angle: float | None = None) -> np.ndarray:
        """`jacobian.row_scale(model, f, angle)`."""
        base = self._rows.get(float(self.model.length_scale if angle is None else angle))
        if base is None:
            return row_scale(self.model, f, angle)
        if self._distance is None:
            return base
        s = base.copy()
        rows, cols = self._distance
        s[rows] = 1.0 / np.maximum(np.abs(f[cols]), 1e-12)
        return s

    def error(self, r: np.ndarray, f: np.ndarray) -> float:
        """`jacobian.scaled_residual_norm(model, r, f)`."""
        return float(np.max(np.abs(r * self.row_scale(f, 1.0)))) if r.size else 0.0

    def residual(self, q: np.ndarray, f: np.ndarray) -> np.ndarray:
        self._positions(q)
        self.data.f[...] = f
        return self.kernels.residual().copy()

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        self._positions(q)
        return self.kernels.dense_jacobian().copy()

    def velocity_rhs(self, f: np.ndarray, fd: np.ndarray) -> np.ndarray:
        set_drivers(self.data, f, fd)
        return self.kernels.velocity_rhs().copy()

    def gamma(self, q: np.ndarray, qd: np.ndarray, f: np.ndarray, fd: np.ndarray, fdd: np.ndarray) -> np.ndarray:
        self._positions(q)
        update_velocities(self.model, self.data, qd)
        set_drivers(self.data, f, fd, fdd)
        return self.kernels.gamma().copy()


class Batches:
    """Batched evaluations of one model with reused buffers: one Data of the largest batch asked for
    (a smaller batch is a view of its first states), the kernels bound to each of the last `SIZES`
    sizes (a run's sizes repeat: its chunks, and the samples a second Newton step takes), and the
    column scale of the Jacobian's entries."""

    def __init__(self, model):
        self.model = model
        self._full: Data | None = None
        self._sizes: dict[int, tuple[Data, C.Kernels]] = {}  # the most recently asked last
        self.keep = np.flatnonzero(model.jac_keep)
        self.dc_entries = column_scale(model)[model.jac_cols]

    @property
    def sizes(self) -> list[int]:
        """The batch sizes whose kernels are bound now (at most `SIZES`)."""
        return list(self._sizes)

    @property
    def largest(self) -> int:
        """The number of states of the one batched Data (0 before the first batch)."""
        return 0 if self._full is None else self._full.shape[0]

    def state(self, B: int) -> tuple[Data, C.Kernels]:
        """A Data of B states (the first B of the largest one) and its bound kernels."""
        entry = self._sizes.pop(B, None)
        if entry is None:
            if self._full is None or B > self._full.shape[0]:
                self._full = Data(self.model, B)
                self._sizes.clear()  # views of the Data it replaces
            data = self._full if B == self._full.shape[0] else self._full.head(B)
            entry = (data, C.Kernels(self.model, data))
        self._sizes[B] = entry
        while len(self._sizes) > SIZES:
            del self._sizes[next(iter(self._sizes))]
        return entry

    def _scaled_values(self, kernels: C.Kernels, s_rows: np.ndarray) -> np.ndarray:
        return self.scaled_values(kernels.jacobian_slots(), s_rows)

    def scaled_values(self, slots: np.ndarray, s_rows: np.ndarray) -> np.ndarray:
        """The scaled Jacobian's values Dr Phi_q Dc (B, nnz) from Jacobian slots (B, slots) (a
        Data's `jac_slots`, filled), with `s_rows` the row scales (B, m) or (1, m)."""
        vals = slots.take(self.keep, axis=-1)
        rows = s_rows.take(self.model.jac_rows, axis=-1) if s_rows.shape[0] > 1 else s_rows[0].take(self.model.jac_rows)
        vals *= rows * self.dc_entries
        return vals

    def residual_and_jacobian(self, q: np.ndarray, f: np.ndarray, s_rows: np.ndarray):
        """(Phi (B, m), the scaled Jacobian's values Dr Phi_q Dc (B, nnz), the Data) at q, from one
        pose evaluation, with `s_rows` the row scales (B, m) or (1, m); the arrays are fresh, the
        Data is the size's buffer."""
        data, kernels = self.state(len(q))
        update_positions(self.model, data, q)
        data.f[...] = f
        r = kernels.residual().copy()
        return r, self._scaled_values(kernels, s_rows), data

    def scaled_jacobian_values(self, q: np.ndarray, s_rows: np.ndarray) -> np.ndarray:
        """Values of the scaled Jacobian Dr Phi_q Dc at q, (B, nnz), in the pattern's order."""
        data, kernels = self.state(len(q))
        update_positions(self.model, data, q)
        return self._scaled_values(kernels, s_rows)


class GuardBuffers:
    """What the closed-form solver's residual guard fills (`constructive`): a Data of n states (its
    rotors are where the solver writes every body's cos and sin), the model's arm table repeated
    for every sample (one long product, not n short ones) and scratch for the rotated arms and the
    scaled residual. They serve any model of the structure they were made for (a sweep group's, a
    fit's candidates): `arm_table` refills the table when the model changes."""

    def __init__(self, model, n: int):
        self.n = n
        self.key = structure_key(model)
        self.data = Data(model, n)
        self.arms = np.empty((n, len(model.arm_body)), complex)
        self.local = np.empty_like(self.arms)
        self._local_of = None
        self.rows = np.empty((n, model.n_rows))

    def head(self, n: int) -> tuple[Data, np.ndarray, np.ndarray]:
        """The Data, the arm scratch and the residual scratch of the first n samples."""
        data = self.data if n == self.n else self.data.head(n)
        return data, self.arms[:n], self.rows[:n]

    def arm_table(self, model, n: int) -> np.ndarray:
        """The model's arm table repeated for the first n samples."""
        if self._local_of is not model:
            self.local[...] = model.arm_local
            self._local_of = model
        return self.local[:n]


class Workspace:
    """The mutable state of one model's solves (see the module's docstring). Made empty; each part
    is made the first time a solver asks for it."""

    def __init__(self, model):
        self.model = model
        self._plan: BatchedSparseLU | None = None

    @cached_property
    def pose(self) -> Pose:
        """The single-sample evaluator."""
        return Pose(self.model)

    @cached_property
    def motion(self) -> tuple[Data, C.Kernels]:
        """The single-state Data of the equations of motion and its bound kernels."""
        data = Data(self.model, None)
        return data, C.Kernels(self.model, data)

    @cached_property
    def batches(self) -> Batches:
        """The batched evaluator."""
        return Batches(self.model)

    @cached_property
    def decomposition(self) -> Decomposition | NotDecomposable:
        """The model's closed-form decomposition, or why it has none (read once)."""
        return decompose(self.model)

    def guard(self, n: int, model=None) -> GuardBuffers:
        """Residual-guard buffers for n samples of `model` (default the workspace's; another model
        of its structure may borrow them): the ones kept when they are long enough, else new ones
        of n samples, which replace them."""
        model = self.model if model is None else model
        g = self.__dict__.get("_guard")
        if g is None or g.n < n or g.key != structure_key(model):
            g = self.__dict__["_guard"] = GuardBuffers(model, n)
        return g

    @property
    def plan(self) -> BatchedSparseLU | None:
        """The batched LU plan of the scaled Jacobian's pattern (None before the first `factor`)."""
        return self._plan

    def factor(self, values: np.ndarray) -> BatchedFactor:
        """The batched LU of scaled Jacobian values (B, nnz) by this workspace's plan. The plan is
        made from the first values given (every len // PLAN_REFERENCES-th sample as a reference
        matrix, so that its pivots suit a whole run, not one pose), and made again with the samples
        it left to dense LAPACK among its references when those are more than a few (4, or 2 %)."""
        model = self.model
        if self._plan is None:
            step = max(1, len(values) // PLAN_REFERENCES)
            self._plan = BatchedSparseLU(model.jac_rows, model.jac_cols, model.n_coords, values[::step])
        fac = self._plan.factor(values)
        if len(fac.unstable) > max(4, len(values) // 50):
            ref = np.concatenate([self._plan.reference, values[fac.unstable][: PLAN_REFERENCES // 2]])
            self._plan = BatchedSparseLU(model.jac_rows, model.jac_cols, model.n_coords, ref[-2 * PLAN_REFERENCES :])
            fac = self._plan.factor(values)
        return fac


def workspace_for(model, ws: Workspace | None) -> Workspace:
    """`ws`, checked to belong to `model`, or a fresh workspace of `model` when None (the call's own)."""
    if ws is None:
        return Workspace(model)
    if not isinstance(ws, Workspace):
        raise TypeError(f"expected a Workspace (or None), got {type(ws).__name__}")
    if ws.model is not model:
        raise ValueError("the workspace belongs to another model: make one per model, Workspace(model)")
    return ws
