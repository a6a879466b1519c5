"""Mutable state: `Data` for one state or a batch of states, `Trajectory` for a history. The Model
never changes.

`Data` holds everything computed per state and shared by every algorithm, so each quantity is
computed once per state: the coordinates, the body rotors e^{i phi} (cos and sin of every body
angle), the rotated arms A s' of the model's arm table and the global positions of their points,
the centripetal terms omega^2 A s' and point velocities, the driver functions, the constraint
residual, Jacobian slot values, gamma and -Phi_t, the generalised forces, and the buffers of the
equations of motion (dense Jacobian, KKT and Schur matrices, right-hand sides, [qdd; lambda]).
Every buffer is allocated once, when the Data is made or first asked for; `update_positions` and
`update_velocities` refill them in place, and the family kernels (see `model.families.base`) read
them.

A Data made with `batch=None` holds one state (arrays without a batch axis: the dynamic step);
`batch=B` holds B states along a leading axis (time samples, sweep members).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np


def _complex_view(xy: np.ndarray) -> np.ndarray:
    """The (..., 2) float pairs (x, y) of an array viewed as complex numbers x + i y, (...)."""
    return xy.view(np.complex128)[..., 0]


class Data:
    """The state of a model at one instant (or `batch` instants), and scratch the solvers reuse.

    The pose buffers are made at once; the others (rates, constraint rows, Jacobian slots, forces)
    the first time an algorithm asks for them, and kept from then on."""

    def __init__(self, model, batch: int | None = None, gravity=None):
        shape = () if batch is None else (int(batch),)
        self._model = model
        self.shape = shape
        self.t = 0.0
        nb, n, nd = model.n_bodies, model.n_coords, model.functions.count
        # coordinates, with the ground's zero row appended (index n_b)
        self.qe = np.zeros((*shape, nb + 1, 3))
        self.q = self.qe.reshape(*shape, 3 * (nb + 1))[..., :n]
        self.phi = self.qe[..., 2]
        self.position = _complex_view(self.qe[..., :2])  # body origins (centres of mass), x + i y
        # the shared pose evaluation
        A = len(model.arm_body)
        self.rotor = np.ones((*shape, nb + 1), complex)  # e^{i phi}: cos and sin of each body angle
        self.arm = np.zeros((*shape, A), complex)  # A s' for each arm of the arm table
        self.point = np.zeros((*shape, A), complex)  # r + A s'
        # driver functions and gravity
        self.f = np.zeros((*shape, nd))
        self.fd = np.zeros((*shape, nd))
        self.fdd = np.zeros((*shape, nd))
        self.gravity = np.asarray(model.analysis.gravity if gravity is None else gravity, dtype=float)

    @property
    def batch(self) -> int | None:
        return self.shape[0] if self.shape else None

    # the buffers every other one is a view of (lazy ones included)
    _OWN = ("qe", "rotor", "arm", "point", "f", "fd", "fdd", "qde", "centripetal", "point_velocity",
            "constraint_rows", "jac_slots", "Qe")

    def head(self, b: int) -> Data:
        """The first b states of a batch as a Data of its own whose buffers are views of this one's
        (nothing is allocated or copied): solvers that work on part of a batch (the samples still
        iterating) reuse one Data of the largest size. Writing either writes both."""
        return self.part(0, b)

    def part(self, a: int, b: int) -> Data:
        """States [a, b) of a batch as a Data of its own whose buffers are views of this one's (see
        `head`)."""
        if not self.shape or not 0 <= a < b <= self.shape[0]:
            raise ValueError(f"part({a}, {b}) of a Data of shape {self.shape}")
        h = object.__new__(Data)
        h._model, h.shape, h.t, h.gravity = self._model, (b - a,), self.t, self.gravity
        for name in self._OWN:
            buf = getattr(self, name)  # makes the lazy ones
            h.__dict__[name] = None if buf is None else buf[a:b]
        h.q = h.qe.reshape(b - a, -1)[..., : self._model.n_coords]
        h.phi = h.qe[..., 2]
        h.position = _complex_view(h.qe[..., :2])
        return h

    # -- rates
    @cached_property
    def qde(self) -> np.ndarray:
        return np.zeros_like(self.qe)

    @cached_property
    def qd(self) -> np.ndarray:
        return self.qde.reshape(*self.shape, self.qde.shape[-2] * 3)[..., : self._model.n_coords]

    @cached_property
    def omega(self) -> np.ndarray:
        return self.qde[..., 2]

    @cached_property
    def velocity(self) -> np.ndarray:
        return _complex_view(self.qde[..., :2])

    @cached_property
    def centripetal(self) -> np.ndarray:  # omega^2 A s'
        return np.zeros_like(self.arm)

    @cached_property
    def point_velocity(self) -> np.ndarray | None:  # r' + i omega A s', when a family reads it
        return np.zeros_like(self.arm) if self._model.needs_point_velocities else None

    # -- constraint rows and Jacobian slots, with one view per family
    def _rows_of(self, buf: np.ndarray) -> list[np.ndarray]:
        return [buf[..., fam.at.row0 : fam.at.row0 + fam.n_rows] for fam in self._model.constraints]

    @cached_property
    def constraint_rows(self) -> np.ndarray:
        """(..., 3, m): the residual, gamma and -Phi_t side by side, so one product combines them."""
        return np.zeros((*self.shape, 3, self._model.n_rows))

    @cached_property
    def residual(self) -> np.ndarray:
        return self.constraint_rows[..., 0, :]

    @cached_property
    def residual_of(self) -> list[np.ndarray]:
        return self._rows_of(self.residual)

    @cached_property
    def gamma(self) -> np.ndarray:
        return self.constraint_rows[..., 1, :]

    @cached_property
    def gamma_of(self) -> list[np.ndarray]:
        return self._rows_of(self.gamma)

    @cached_property
    def velocity_rhs(self) -> np.ndarray:  # -Phi_t
        return self.constraint_rows[..., 2, :]

    @cached_property
    def velocity_rhs_of(self) -> list[np.ndarray]:
        return self._rows_of(self.velocity_rhs)

    @cached_property
    def jac_slots(self) -> np.ndarray:
        """Jacobian slot values in full slot order (`model.pattern`): the pose-dependent blocks, then
        the constant entries, written here once."""
        return np.broadcast_to(self._model.slot_constant, (*self.shape, len(self._model.slot_constant))).copy()

    @cached_property
    def jac_slots_of(self) -> list[np.ndarray]:
        """Per family, its pose-dependent block (..., elements, pose-dependent slots)."""
        out, slot = [], 0
        for fam in self._model.constraints:
            size = fam.count * fam.n_dynamic_slots
            out.append(self.jac_slots[..., slot : slot + size].reshape(*self.shape, fam.count, fam.n_dynamic_slots))
            slot += size
        return out

    # -- the equations of motion: dense Jacobian and KKT buffers
    @cached_property
    def jacobian_ext(self) -> np.ndarray:
        """(..., m, n + 3) dense Phi_q with the ground's columns last (a sink for ground slots); its
        constant entries are written here, once; `[..., :n]` is Phi_q."""
        model = self._model
        m, n = model.n_rows, model.n_coords
        J = np.zeros((*self.shape, m, n + 3))
        J.reshape(*self.shape, m * (n + 3))[..., model.slot_rows * (n + 3) + model.slot_cols] = self.jac_slots
        return J

    @cached_property
    def kkt(self) -> np.ndarray:
        """(..., n + m, n + m) [M Phi_q^T; Phi_q 0], M written once."""
        n, m = self._model.n_coords, self._model.n_rows
        K = np.zeros((*self.shape, n + m, n + m))
        K[..., np.arange(n), np.arange(n)] = np.stack([self._model.mass, self._model.mass,
                                                       self._model.inertia], axis=1).reshape(-1)
        return K

    @cached_property
    def schur(self) -> np.ndarray:
        """(..., m, m) J M^-1 J^T and its Cholesky factor (in place)."""
        return np.zeros((*self.shape, self._model.n_rows, self._model.n_rows))

    @cached_property
    def scaled_jacobian(self) -> np.ndarray:
        """(..., m, n) J M^-1."""
        return np.zeros((*self.shape, self._model.n_rows, self._model.n_coords))

    @cached_property
    def acceleration_rhs(self) -> np.ndarray:
        """(..., 2, m): c = gamma - 2 alpha (J qd + Phi_t) - beta^2 Phi, and c without -2 alpha J qd."""
        return np.zeros((*self.shape, 2, self._model.n_rows))

    @cached_property
    def solution(self) -> np.ndarray:
        """(..., n + m) [qdd; lambda]."""
        return np.zeros((*self.shape, self._model.n_coords + self._model.n_rows))

    # -- generalised applied forces, ground row last (a sink)
    @cached_property
    def Qe(self) -> np.ndarray:
        return np.zeros_like(self.qe)

    @cached_property
    def Q(self) -> np.ndarray:
        return self.Qe.reshape(*self.shape, self.Qe.shape[-2] * 3)[..., : self._model.n_coords]


def update_positions(model, data: Data, q: np.ndarray | None = None, rotor: np.ndarray | None = None,
                     scratch: np.ndarray | None = None, table: np.ndarray | None = None) -> None:
    """Set q (when given) and evaluate the rotors, rotated arms and arm points. `rotor`: the rotors
    when they are known already (the closed-form solver's cos + i sin; `data.rotor` itself when it
    wrote them there), so no cos and sin are evaluated; `scratch`: an array shaped as `data.arm` for
    the gathered rows; `table`: the arm table repeated per state (one long product instead of one
    short product per state)."""
    if q is not None:
        data.q[...] = q
    if rotor is None:
        np.cos(data.phi, out=data.rotor.real)
        np.sin(data.phi, out=data.rotor.imag)
    elif rotor is not data.rotor:
        data.rotor[...] = rotor
    local = model.arm_local if table is None else table
    if scratch is None:
        np.multiply(data.rotor.take(model.arm_body, axis=-1), local, out=data.arm)
        np.add(data.position.take(model.arm_body, axis=-1), data.arm, out=data.point)
        return
    np.multiply(data.rotor.take(model.arm_body, axis=-1, out=scratch, mode="clip"), local, out=data.arm)
    np.add(data.position.take(model.arm_body, axis=-1, out=scratch, mode="clip"), data.arm, out=data.point)


def update_velocities(model, data: Data, qd: np.ndarray | None = None) -> None:
    """Set qd (when given) and evaluate the centripetal terms and, when a family needs them, the
    arm points' velocities. Needs `update_positions` first."""
    if qd is not None:
        data.qd[...] = qd
    w = data.omega.take(model.arm_body, axis=-1)
    np.multiply(w * w, data.arm, out=data.centripetal)
    if data.point_velocity is not None:
        np.multiply(1j * w, data.arm, out=data.point_velocity)
        data.point_velocity += data.velocity.take(model.arm_body, axis=-1)


def set_drivers(data: Data, f=None, fd=None, fdd=None) -> None:
    """Set the driver functions f(t), f'(t), f''(t) of the state(s)."""
    for buf, value in ((data.f, f), (data.fd, fd), (data.fdd, fdd)):
        if value is not None:
            buf[...] = value


@dataclass
class Trajectory:
    """Samples of a run. `status` is "ok", or why the run stopped early ("lockup", "branch_jump",
    "newton_failed", "diverged", "interrupted"); the arrays then hold the samples before the stop."""

    time: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    f: np.ndarray
    fd: np.ndarray
    fdd: np.ndarray
    lam: np.ndarray | None = None
    status: str = "ok"
    message: str = ""
    details: list[str] = field(default_factory=list)
    stats: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.time)

    def truncated(self, n: int) -> Trajectory:
        return self.part(0, n)

    _ARRAYS = ("time", "q", "qd", "qdd", "f", "fd", "fdd", "lam")

    def part(self, start: int, stop: int | None = None) -> Trajectory:
        """Samples [start, stop) (views), with this trajectory's status and stats."""
        cut = {k: (getattr(self, k)[start:stop] if getattr(self, k) is not None else None) for k in self._ARRAYS}
        return Trajectory(**cut, status=self.status, message=self.message, details=self.details, stats=self.stats)

    @classmethod
    def joined(cls, pieces: list[Trajectory]) -> Trajectory:
        """Consecutive pieces as one trajectory (the last piece's status)."""
        last = pieces[-1]
        arrays = {k: (np.concatenate([getattr(p, k) for p in pieces]) if getattr(last, k) is not None else None)
                  for k in cls._ARRAYS}
        return cls(**arrays, status=last.status, message=last.message, details=last.details, stats=last.stats)

    @classmethod
    def empty(cls, model) -> Trajectory:
        """No samples (a run that stopped before its first one)."""
        n, nd = model.n_coords, model.functions.count
        z = np.zeros((0, n))
        return cls(np.zeros(0), z, z.copy(), z.copy(), np.zeros((0, nd)), np.zeros((0, nd)), np.zeros((0, nd)))
