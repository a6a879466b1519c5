"""What every family shares: Jacobian slots, the layout a family gets at compile time, frozen arrays,
and the conventions its kernels follow.

Kernel conventions. A kernel reads the shared pose evaluation in `core.data.Data` and writes into a
view it is handed (`out`); it never allocates a Data or keeps state. Arrays carry an optional leading
batch axis (`(..., k)`), so one kernel serves one state and a batch of states: kernels index with
`take(..., axis=-1)` and `[..., a:b]`. Planar vectors are complex numbers x + i y, so a rotation is a
product, R v (the +90 degree turn) is i v, a.b = Re(conj(a) b) and a x b = Im(conj(a) b).

The data a kernel may read (see `core.data.Data`): `phi`, `omega` (..., n_b + 1) body angles and rates,
ground last and zero; `arm` (..., A) the rotated arms A s' of the model's arm table; `point` (..., A)
the global positions r + A s' of those arms; `centripetal` (..., A) omega^2 A s'; `point_velocity`
(..., A) r' + i omega A s' (filled only when a family of the model sets `needs_point_velocities`);
`f`, `fd`, `fdd` (..., n_drivers) the driver functions; `gravity` (2,).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

X, Y, PHI = 0, 1, 2  # coordinate of a slot
SIDE_I, SIDE_J = 0, 1  # the element's first or second body


def frozen(values, dtype=float, shape: tuple[int, ...] | None = None) -> np.ndarray:
    """A read-only array (the Model is immutable all the way down)."""
    arr = np.array(values, dtype=dtype)
    if shape is not None:
        arr = arr.reshape(shape)
    arr.setflags(write=False)
    return arr


def frozen_int(values) -> np.ndarray:
    return frozen(values, np.int64, (-1,))


def frozen_vectors(values) -> np.ndarray:
    """(k, 2) body-frame vectors."""
    return frozen(values, float, (-1, 2))


def incidence(bodies: np.ndarray, n_bodies: int) -> np.ndarray:
    """(k, n_b + 1) one-hot rows: element e acts on body bodies[e] (the ground column is a sink)."""
    out = np.zeros((len(bodies), n_bodies + 1))
    out[np.arange(len(bodies)), bodies] = 1.0
    out.setflags(write=False)
    return out


def pair_map(bi: np.ndarray, bj: np.ndarray, n_bodies: int) -> np.ndarray:
    """(k, n_b + 1): +1 on body j, -1 on body i. `phi @ pair_map.T` is phi_j - phi_i per element, and
    `torque @ pair_map` puts a torque on body j and its reaction on body i."""
    out = incidence(bj, n_bodies) - incidence(bi, n_bodies)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class Slot:
    """One structural non-zero of an element's Jacobian block: its row within the element, the side
    (body i or j) and the coordinate (x, y, phi) of its column. `value` is the entry when it does not
    depend on the pose (written once per Data, never by the kernels); None when a kernel computes it.
    A kernel writes the pose-dependent slots of its elements as one block, in declaration order."""

    row: int
    side: int
    coord: int
    value: float | None = None


@dataclass(frozen=True)
class Layout:
    """Where a family's parts sit in the model-wide tables, fixed at compile time."""

    row0: int = 0  # first constraint row
    arm0: int = 0  # first entry of the model's arm table
    count: int = 0  # elements
    arms: slice = field(default_factory=lambda: slice(0, 0))  # its entries of the arm table, by element


class Family:
    """Shared by constraint and force families. A subclass is a frozen dataclass whose fields are its
    parameter arrays (one entry per element) plus `at: Layout`; it also defines `compile`."""

    key: ClassVar[str]  # the Model attribute and row-offset name, e.g. "pins"
    arms_per_element: ClassVar[int] = 0
    needs_point_velocities: ClassVar[bool] = False

    @property
    def count(self) -> int:
        return self.at.count

class ConstraintFamily(Family):
    """A family of constraint rows. Subclasses declare `rows` per element, `slots` and `row_kinds`
    (per row within the element: "length" for a position row in m, "angle" for a row in rad,
    "distance" for a squared-distance row (|d|^2 - f^2) / 2 read as |d| - f after dividing by f), and
    `owners` (one name per element: the joint or "driver NAME" that owns its rows)."""

    rows: ClassVar[int]
    slots: ClassVar[tuple[Slot, ...]]
    row_kinds: ClassVar[tuple[str, ...]]
    drives: ClassVar[bool] = False  # a driver family: rows with f(t), efforts, values, rates

    @property
    def n_rows(self) -> int:
        return self.rows * self.count

    @property
    def n_dynamic_slots(self) -> int:
        """Pose-dependent slots per element."""
        return sum(s.value is None for s in self.slots)

    def residual(self, data, out: np.ndarray) -> None:
        raise NotImplementedError

    def jacobian(self, data, out: np.ndarray) -> None:
        """Write the pose-dependent slot values into out (..., k, n_dynamic_slots), in the order the
        family declares them (the constant slots are written once, elsewhere)."""

    def gamma(self, data, out: np.ndarray) -> None:
        """Phi_q qdd = gamma: write -(Phi_q qd)_q qd - 2 Phi_qt qd - Phi_tt into out (..., rows k)."""

    def velocity_rhs(self, data, out: np.ndarray) -> None:
        """Phi_q qd = -Phi_t: write -Phi_t into out (zero unless the rows depend on time)."""

    def violation(self, data, residual: np.ndarray) -> np.ndarray:
        """The violation of each row in its natural unit (m or rad)."""
        return np.abs(residual)

    def reactions(self, data, lam: np.ndarray) -> dict[str, dict[str, np.ndarray]]:
        """joint name -> {"reaction": (..., k_joint, 2) force on each body after the first, global;
        optionally "reaction_moment": (..., k_joint)}, from the family's multipliers lam (..., rows k)
        with M qdd + Phi_q^T lam = Q. Driver families return {}."""
        return {}

    def joint_coordinates(self, data) -> dict[str, dict[str, np.ndarray]]:
        """joint name -> {dataset name: (..., k_joint) the joint's own coordinates}, zero at the
        reference pose: a pin's relative angles ("angle"), a slider's travel ("travel"). Families
        that are no joints return {}."""
        return {}


class DriverFamily(ConstraintFamily):
    """Constraint rows that follow driver functions f(t), one row per driver. `column` maps each
    element to its column of the driver function table."""

    drives = True
    rows = 1

    def values(self, data) -> np.ndarray:
        """The measured driver values (..., k)."""
        raise NotImplementedError

    def rates(self, data) -> np.ndarray:
        """Rates of the measured values (..., k)."""
        raise NotImplementedError

    def efforts(self, data, lam: np.ndarray) -> np.ndarray:
        """The generalised force each driver applies (..., k): N m or N."""
        raise NotImplementedError


class ForceFamily(Family):
    """A family of applied forces. `state_independent` forces (gravity) are summed once per run."""

    state_independent: ClassVar[bool] = False

    def add_forces(self, data, Qe: np.ndarray) -> None:
        """Add the generalised forces (force x, y and torque about the centre of mass) into
        Qe (..., n_b + 1, 3); the ground row is a sink and is dropped by the caller."""
        raise NotImplementedError

    def potential(self, data) -> np.ndarray | None:
        """Potential energy (...,), or None when the family has none (dissipative forces)."""
        return None


def pairs(a: np.ndarray, per: int) -> tuple[np.ndarray, ...]:
    """Split a family's arm span (..., per k) into its per-element columns (..., k) each."""
    if per == 2:  # the common cases spelled out: this runs in the dynamic step
        return a[..., 0::2], a[..., 1::2]
    if per == 3:
        return a[..., 0::3], a[..., 1::3], a[..., 2::3]
    return tuple([a[..., j::per] for j in range(per)])
