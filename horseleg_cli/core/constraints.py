"""The constraint equations of a model, evaluated family by family from the shared pose in `Data`.

Two layers:
- `evaluate_*(model, data)` fill `data`'s buffers from its current pose (`core.data.update_positions`
  / `update_velocities` first); each family's kernel writes its own rows or slots. The dynamic step
  and the batched kinematics call these.
- `residual(model, q, f)`, `jacobian_values(model, q)`, ... take coordinates of shape (B, n) (B
  samples: time instants or sweep members), make a Data of B states and return fresh arrays. Rows are
  laid out pins | sliders | angle drivers | distance drivers (the family registry's order).

The Jacobian values come out in the slot order of the families' declarations
(`horseleg_cli.model.pattern`), ground slots dropped: the order of `model.jac_rows` / `jac_cols`.

Formulas: Nikravesh, Planar Multibody Dynamics, body coordinates; docs/formulation.md, and each family's module.
gamma is the right-hand side of Phi_q qdd = gamma, i.e. -(Phi_q qd)_q qd - 2 Phi_qt qd - Phi_tt.
"""

from __future__ import annotations

import numpy as np

from horseleg_cli.core.data import Data, set_drivers, update_positions, update_velocities


# ------------------------------------------------------------------------- on a Data, in place
def _each(model, data: Data, kernel: str, views: list[np.ndarray]) -> None:
    for fam, out in zip(model.constraints, views, strict=True):
        if fam.count:
            getattr(fam, kernel)(data, out)


def evaluate_residual(model, data: Data) -> np.ndarray:
    """Phi into data.residual."""
    _each(model, data, "residual", data.residual_of)
    return data.residual


def evaluate_jacobian(model, data: Data) -> np.ndarray:
    """The pose-dependent Jacobian slots into data.jac_slots (the constant ones are there already)."""
    _each(model, data, "jacobian", data.jac_slots_of)
    return data.jac_slots


def evaluate_gamma(model, data: Data) -> np.ndarray:
    """gamma into data.gamma (needs `update_velocities`)."""
    _each(model, data, "gamma", data.gamma_of)
    return data.gamma


def evaluate_velocity_rhs(model, data: Data) -> np.ndarray:
    """-Phi_t into data.velocity_rhs (non-zero on driver rows only)."""
    _each(model, data, "velocity_rhs", data.velocity_rhs_of)
    return data.velocity_rhs


def evaluate_violations(model, data: Data) -> tuple[np.ndarray, np.ndarray]:
    """(position violation in m, angle violation in rad), max-norms per state, from data.residual
    (`evaluate_residual` first); a distance row is measured as |d| - f."""
    rows = np.zeros((*data.shape, model.n_rows))
    for fam, phi in zip(model.constraints, data.residual_of, strict=True):
        if fam.count:
            rows[..., fam.at.row0 : fam.at.row0 + fam.n_rows] = fam.violation(data, phi)
    zero = np.zeros((*data.shape, 1))
    pos = np.concatenate([zero, rows[..., ~model.row_angle]], axis=-1).max(axis=-1)
    ang = np.concatenate([zero, rows[..., model.row_angle]], axis=-1).max(axis=-1)
    return pos, ang


def kept_slots(model, data: Data) -> np.ndarray:
    """The Jacobian values off the ground, (..., nnz) in the order of model.jac_rows / jac_cols."""
    return data.jac_slots[..., model.jac_keep]


class Kernels:
    """A model's family kernels bound to the buffers of one Data, so that filling them allocates
    nothing and looks nothing up: the lean path of the dynamic step and of every single-sample
    kinematic solve. For a Data of one state (`batch=None`) it also keeps the dense Jacobian
    (`data.jacobian_ext`, constants written once) and scatters the pose-dependent slots into it."""

    def __init__(self, model, data: Data):
        self.model, self.data = model, data
        d = data
        present = [(i, fam) for i, fam in enumerate(model.constraints) if fam.count]
        self.residuals = [(fam.residual, d.residual_of[i]) for i, fam in present]
        self.jacobians = [(fam.jacobian, d.jac_slots_of[i]) for i, fam in present if fam.n_dynamic_slots]
        self.gammas = [(fam.gamma, d.gamma_of[i]) for i, fam in present]
        self.time_dependent = [(fam.velocity_rhs, d.velocity_rhs_of[i]) for i, fam in present if fam.drives]
        self.every = self.residuals + self.jacobians + self.gammas + self.time_dependent
        n_dynamic = int(np.count_nonzero(model.slot_dynamic))  # the leading block of the slots
        self.jac_dynamic = d.jac_slots[..., :n_dynamic]
        self._single = data.batch is None
        if self._single:
            n = model.n_coords
            self.Je = d.jacobian_ext
            self.J = self.Je[:, :n]  # Phi_q, a view
            self._Je_flat = self.Je.reshape(-1)
            self._dynamic_flat = (model.slot_rows * (n + 3) + model.slot_cols)[:n_dynamic]

    def run(self, kernels) -> None:
        d = self.data
        for kernel, out in kernels:
            kernel(d, out)

    def residual(self) -> np.ndarray:
        self.run(self.residuals)
        return self.data.residual

    def jacobian_slots(self) -> np.ndarray:
        self.run(self.jacobians)
        return self.data.jac_slots

    def dense_jacobian(self) -> np.ndarray:
        """Phi_q at the Data's pose, (m, n), a view of `data.jacobian_ext` (one state only)."""
        self.run(self.jacobians)
        self._Je_flat[self._dynamic_flat] = self.jac_dynamic
        return self.J

    def everything(self) -> None:
        """Residual, Jacobian (dense too, for one state), gamma and -Phi_t at the Data's pose and rates."""
        d = self.data
        for kernel, out in self.every:
            kernel(d, out)
        if self._single:
            self._Je_flat[self._dynamic_flat] = self.jac_dynamic

    def gamma(self) -> np.ndarray:
        self.run(self.gammas)
        return self.data.gamma

    def velocity_rhs(self) -> np.ndarray:
        self.run(self.time_dependent)
        return self.data.velocity_rhs


# -------------------------------------------------------------------------------- batched API
def state(model, q, qd=None, f=None, fd=None, fdd=None) -> Data:
    """A Data of the B states q (B, n) (and qd, driver functions when given), pose evaluated."""
    q = np.asarray(q, dtype=float)
    data = Data(model, q.shape[0])
    update_positions(model, data, q)
    if qd is not None:
        update_velocities(model, data, qd)
    set_drivers(data, f, fd, fdd)
    return data


def extend(model, q: np.ndarray) -> np.ndarray:
    """(B, n) -> (B, n_b + 1, 3) with the ground's zero coordinates appended."""
    q = np.asarray(q, dtype=float)
    B = q.shape[0]
    return np.concatenate([q.reshape(B, model.n_bodies, 3), np.zeros((B, 1, 3))], axis=1)


def rotate(phi: np.ndarray, v: np.ndarray) -> np.ndarray:
    """A(phi) v for phi (B, k) and body-frame vectors v (k, 2) -> (B, k, 2)."""
    c, s = np.cos(phi), np.sin(phi)
    return np.stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1]], axis=-1)


def perp(v: np.ndarray) -> np.ndarray:
    """R v with R the +90 degree rotation."""
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]


def residual(model, q: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Phi(q, t) of shape (B, m); f (B, n_drivers) are the driver values at each sample."""
    return evaluate_residual(model, state(model, q, f=f))


def violations(model, q: np.ndarray, f: np.ndarray, data: Data | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(position violation in m, angle violation in rad), max-norms per sample; a distance row is
    measured as |d| - f. `data`: the samples' state already evaluated (`state`), instead of q and f."""
    data = state(model, q, f=f) if data is None else data
    evaluate_residual(model, data)
    return evaluate_violations(model, data)


def jacobian_values(model, q: np.ndarray) -> np.ndarray:
    """Values of the structural non-zeros, (B, nnz), in the order of model.jac_rows/jac_cols."""
    data = state(model, q)
    evaluate_jacobian(model, data)
    return kept_slots(model, data)


def jacobian(model, q: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Dense Phi_q, (B, m, n)."""
    B = np.shape(q)[0]
    J = np.zeros((B, model.n_rows, model.n_coords)) if out is None else out
    if out is not None:
        J[...] = 0.0
    J[:, model.jac_rows, model.jac_cols] = jacobian_values(model, q)
    return J


def velocity_rhs(model, f: np.ndarray, fd: np.ndarray) -> np.ndarray:
    """-Phi_t, so that Phi_q qd = -Phi_t; non-zero on driver rows only. Shape (B, m)."""
    f = np.asarray(f, dtype=float)
    data = Data(model, f.shape[0])
    set_drivers(data, f, fd)
    return evaluate_velocity_rhs(model, data)


def gamma(model, q: np.ndarray, qd: np.ndarray, f: np.ndarray, fd: np.ndarray, fdd: np.ndarray) -> np.ndarray:
    """Right-hand side of the acceleration equation Phi_q qdd = gamma, (B, m)."""
    return evaluate_gamma(model, state(model, q, qd, f, fd, fdd))


def constraint_rates(model, q: np.ndarray, qd: np.ndarray, f: np.ndarray, fd: np.ndarray,
                     data: Data | None = None) -> np.ndarray:
    """dPhi/dt = Phi_q qd + Phi_t, (B, m): the velocity-level violation, by the Jacobian's slots (no
    dense Jacobian). `data`: the samples' state already evaluated (with qd, f, fd), instead."""
    data = state(model, q, qd, f, fd) if data is None else data
    slots = evaluate_jacobian(model, data)
    qde = data.qde.reshape(*data.shape, -1)  # ground's zero rates last: a ground slot multiplies 0
    products = slots * qde.take(model.slot_cols, axis=-1)
    return products @ _row_incidence(model) - evaluate_velocity_rhs(model, data)


def _row_incidence(model) -> np.ndarray:
    """(slots, m): 1 where a Jacobian slot lies in a row, so slot products @ it sums each row. Made
    per call (tens of microseconds beside the product it serves)."""
    out = np.zeros((len(model.slot_rows), model.n_rows))
    out[np.arange(len(model.slot_rows)), model.slot_rows] = 1.0
    return out


def driver_values(model, q: np.ndarray, data: Data | None = None) -> np.ndarray:
    """The measured value of each driver (by function column): angle phi_j - phi_i + c (rad), or the
    distance |d| (m). (B, n_drivers). `data`: the samples' pose already evaluated, instead of q."""
    data = state(model, q) if data is None else data
    out = np.zeros((data.shape[0], model.functions.count))
    for fam in model.driver_families:
        if fam.count:
            out[:, fam.column] = fam.values(data)
    return out


def joint_coordinates(model, q: np.ndarray, data: Data | None = None) -> dict[str, dict[str, np.ndarray]]:
    """joint name -> {"angle": (B, k - 1) rad} for a revolute joint (each further body's angle
    relative to its first body), {"travel": (B, 1) m} for a translational one (along its axis),
    both zero at the reference pose; in the file's joint order. `data`: the samples' pose already
    evaluated, instead of q."""
    data = state(model, q) if data is None else data
    found: dict[str, dict[str, np.ndarray]] = {}
    for fam in model.constraints:
        if fam.count:
            found.update(fam.joint_coordinates(data))
    return {name: found[name] for name in model.joint_names if name in found}


def driver_rates(model, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """Rates of the measured driver values, (B, n_drivers)."""
    data = state(model, q, qd)
    out = np.zeros((data.shape[0], model.functions.count))
    for fam in model.driver_families:
        if fam.count:
            out[:, fam.column] = fam.rates(data)
    return out


def point_kinematics(
    model, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, bodies: np.ndarray, local: np.ndarray,
    data: Data | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Global position, velocity and acceleration (B, P, 2) of points `local` (P, 2) on `bodies` (P,).
    `data`: the samples' pose and rates already evaluated (its rotors are reused); without it only
    the points' own bodies are evaluated."""
    qdde = extend(model, qdd)
    if data is None:
        qe, qde = extend(model, q)[:, bodies], extend(model, qd)[:, bodies]
        rotor, w = np.cos(qe[..., 2]) + 1j * np.sin(qe[..., 2]), qde[..., 2]
        origin, origin_rate = qe[..., 0] + 1j * qe[..., 1], qde[..., 0] + 1j * qde[..., 1]
    else:
        rotor, w = data.rotor.take(bodies, axis=-1), data.omega.take(bodies, axis=-1)
        origin, origin_rate = data.position.take(bodies, axis=-1), data.velocity.take(bodies, axis=-1)
    s = rotor * (local[:, 0] + 1j * local[:, 1])  # A s', complex
    a = qdde[:, bodies, 2]
    pos = origin + s
    vel = origin_rate + 1j * w * s
    acc = (qdde[:, bodies, 0] + 1j * qdde[:, bodies, 1]) + (1j * a - w * w) * s
    return tuple(np.stack([z.real, z.imag], axis=-1) for z in (pos, vel, acc))
