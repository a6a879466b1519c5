"""Translational joints (sliders): body j slides on body i along an axis fixed on body i. Two rows
per slider: n_i . (r_Pj - r_Pi) = 0 (no motion across the axis, n_i the axis normal turning with
body i) and phi_j - phi_i - phi0 = 0 (no relative rotation)."""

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
    frozen,
    frozen_int,
    frozen_vectors,
    pairs,
)
from horseleg_cli.spec import schema


@dataclass(frozen=True)
class Sliders(ConstraintFamily):
    key: ClassVar[str] = "sliders"
    rows: ClassVar[int] = 2
    arms_per_element: ClassVar[int] = 3  # s_i, s_j, and the normal n_i (a direction on body i)
    needs_point_velocities: ClassVar[bool] = True
    row_kinds: ClassVar[tuple[str, ...]] = ("length", "angle")
    slots: ClassVar[tuple[Slot, ...]] = (
        Slot(0, SIDE_I, X), Slot(0, SIDE_I, Y), Slot(0, SIDE_I, PHI),
        Slot(0, SIDE_J, X), Slot(0, SIDE_J, Y), Slot(0, SIDE_J, PHI),
        Slot(1, SIDE_I, PHI, -1.0), Slot(1, SIDE_J, PHI, 1.0),
    )

    bi: np.ndarray
    bj: np.ndarray
    si: np.ndarray
    sj: np.ndarray
    ni: np.ndarray  # (k, 2) body-frame unit normal to the sliding axis, on body i
    phi0: np.ndarray
    joint: np.ndarray
    owners: tuple[str, ...]
    at: Layout

    @classmethod
    def compile(cls, c) -> Sliders:
        cols = {k: [] for k in ("bi", "bj", "si", "sj", "ni", "joint", "owners")}
        for ji, (jname, jt) in enumerate(c.spec.joints.items()):
            if not isinstance(jt, schema.TranslationalJoint) or all(b == "ground" for b in jt.bodies):
                continue
            at = jt.point or jname
            guide, slider = jt.bodies
            axis = np.array(jt.axis, float)
            axis /= np.hypot(*axis)
            cols["bi"].append(c.body_index[guide])
            cols["bj"].append(c.body_index[slider])
            cols["si"].append(c.local_vector(guide, at))
            cols["sj"].append(c.local_vector(slider, at))
            cols["ni"].append([-axis[1], axis[0]])
            cols["joint"].append(ji)
            cols["owners"].append(jname)
        k = len(cols["bi"])
        layout = c.layout(cls, k, ((cols["bi"], cols["si"]), (cols["bj"], cols["sj"]), (cols["bi"], cols["ni"])))
        return cls(frozen_int(cols["bi"]), frozen_int(cols["bj"]), frozen_vectors(cols["si"]),
                   frozen_vectors(cols["sj"]), frozen_vectors(cols["ni"]), frozen(np.zeros(k)),
                   frozen_int(cols["joint"]), tuple(cols["owners"]), layout)

    def _geometry(self, data):
        """(gap d = P_j - P_i, arm_i, arm_j, normal n), complex (..., k)."""
        s_i, s_j, n = pairs(data.arm[..., self.at.arms], 3)
        p_i, p_j, _ = pairs(data.point[..., self.at.arms], 3)
        return p_j - p_i, s_i, s_j, n

    def _relative_angle(self, data):
        return data.phi.take(self.bj, axis=-1) - data.phi.take(self.bi, axis=-1) - self.phi0

    def residual(self, data, out):
        d, _, _, n = self._geometry(data)
        out[..., 0::2] = (n.conj() * d).real
        out[..., 1::2] = self._relative_angle(data)

    def jacobian(self, data, out):
        d, s_i, s_j, n = self._geometry(data)
        out[..., 0] = -n.real
        out[..., 1] = -n.imag
        out[..., 2] = (n.conj() * d).imag - (s_i.conj() * n).imag  # n x d - s_i x n
        out[..., 3] = n.real
        out[..., 4] = n.imag
        out[..., 5] = (s_j.conj() * n).imag

    def gamma(self, data, out):
        d, _, _, n = self._geometry(data)
        v_i, v_j, _ = pairs(data.point_velocity[..., self.at.arms], 3)
        c_i, c_j, _ = pairs(data.centripetal[..., self.at.arms], 3)
        w_i = data.omega.take(self.bi, axis=-1)
        nc = n.conj()
        out[..., 0::2] = w_i**2 * (nc * d).real - 2 * w_i * (nc * (v_j - v_i)).imag + (nc * (c_j - c_i)).real
        out[..., 1::2] = 0.0

    def joint_coordinates(self, data):
        """The slider's travel: how far its point has moved along the axis (turning with the guide)
        from the guide's, in m; the axis is the normal turned back by 90 degrees."""
        d, _, _, n = self._geometry(data)
        travel = -(n.conj() * d).imag  # axis . d, with the axis -i n
        return {name: {"travel": travel[..., e : e + 1]} for e, name in enumerate(self.owners)}

    def reactions(self, data, lam):
        _, _, _, n = self._geometry(data)
        lam = lam.reshape(*lam.shape[:-1], self.count, 2)
        force = -lam[..., 0] * n  # on the slider (body j), complex
        out = {}
        for e, name in enumerate(self.owners):
            out[name] = {"reaction": np.stack([force[..., e].real, force[..., e].imag], axis=-1)[..., None, :],
                         "reaction_moment": -lam[..., e, 1][..., None]}
        return out
