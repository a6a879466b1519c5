"""Revolute pins: r_j + A_j s_j - r_i - A_i s_i = 0, two rows (x, y) per pin. A revolute joint of k
bodies is k - 1 pins between its first body and each other body."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from horseleg_cli.model.families.base import (
    PHI,
    SIDE_I,
    SIDE_J,
    ConstraintFamily,
    Layout,
    Slot,
    X,
    Y,
    frozen_int,
    frozen_vectors,
)
from horseleg_cli.spec import schema
from horseleg_cli.spec.schema import GROUND

_TURN = np.array([-1j, 1j])  # d(A s)/d phi = i A s: -i A_i s_i on phi_i, +i A_j s_j on phi_j


@dataclass(frozen=True)
class RevolutePins(ConstraintFamily):
    key: ClassVar[str] = "pins"
    rows: ClassVar[int] = 2
    arms_per_element: ClassVar[int] = 2  # s_i, s_j
    row_kinds: ClassVar[tuple[str, ...]] = ("length", "length")
    # the phi slots of rows x and y, side by side: as complex numbers they are -i A_i s_i, i A_j s_j
    slots: ClassVar[tuple[Slot, ...]] = (
        Slot(0, SIDE_I, PHI), Slot(1, SIDE_I, PHI), Slot(0, SIDE_J, PHI), Slot(1, SIDE_J, PHI),
        Slot(0, SIDE_I, X, -1.0), Slot(1, SIDE_I, Y, -1.0), Slot(0, SIDE_J, X, 1.0), Slot(1, SIDE_J, Y, 1.0),
    )

    bi: np.ndarray
    bj: np.ndarray
    si: np.ndarray  # (k, 2) body-frame vectors to the pin
    sj: np.ndarray
    joint: np.ndarray  # index into Model.joint_names
    owners: tuple[str, ...]
    at: Layout

    @classmethod
    def compile(cls, c) -> RevolutePins:
        bi, bj, si, sj, joint, owners = [], [], [], [], [], []
        for ji, (jname, jt) in enumerate(c.spec.joints.items()):
            if not isinstance(jt, schema.RevoluteJoint) or all(b == GROUND for b in jt.bodies):
                continue
            at = jt.point or jname
            first = jt.bodies[0]
            for other in jt.bodies[1:]:
                bi.append(c.body_index[first])
                bj.append(c.body_index[other])
                si.append(c.local_vector(first, at))
                sj.append(c.local_vector(other, at))
                joint.append(ji)
                owners.append(jname)
        layout = c.layout(cls, len(bi), ((bi, si), (bj, sj)))
        return cls(frozen_int(bi), frozen_int(bj), frozen_vectors(si), frozen_vectors(sj), frozen_int(joint),
                   tuple(owners), layout)

    def residual(self, data, out):
        p = data.point[..., self.at.arms]
        np.subtract(p[..., 1::2], p[..., 0::2], out=out.view(np.complex128))

    def jacobian(self, data, out):
        a = data.arm[..., self.at.arms]
        np.multiply(a.reshape(out.shape[:-1] + (2,)), _TURN, out=out.view(np.complex128))

    def gamma(self, data, out):
        c = data.centripetal[..., self.at.arms]
        np.subtract(c[..., 1::2], c[..., 0::2], out=out.view(np.complex128))

    def joint_coordinates(self, data):
        """Each further body's angle relative to the joint's first body, phi_j - phi_i: the body
        angles are continuous coordinates (never wrapped), so the difference is unwrapped too."""
        angle = data.phi.take(self.bj, axis=-1) - data.phi.take(self.bi, axis=-1)
        owners = np.array(self.owners)
        return {name: {"angle": angle[..., owners == name]} for name in dict.fromkeys(self.owners)}

    def reactions(self, data, lam):
        force = -lam.reshape(*lam.shape[:-1], self.count, 2)  # on body j, from -Phi_q^T lam
        owners = np.array(self.owners)
        return {name: {"reaction": force[..., owners == name, :]} for name in dict.fromkeys(self.owners)}
