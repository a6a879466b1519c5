"""What every compile step reads and writes: unit scales, the reference points, each body's frame,
the problems found so far (reported together, with file:line), and the allocators that give each
family its rows and arm-table entries in registry order."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from horseleg_cli.errors import SpecError
from horseleg_cli.model.families.base import Layout
from horseleg_cli.spec.load import LoadedSpec
from horseleg_cli.spec.schema import GROUND
from horseleg_cli.spec.units import ANGLE, LENGTH, MASS


@dataclass(frozen=True)
class UnitScales:
    """Factors from the file's units to SI."""

    length: float
    angle: float
    mass: float

    @property
    def force(self) -> float:
        return self.mass * self.length

    @property
    def torque(self) -> float:
        return self.mass * self.length**2


class CompileContext:
    def __init__(self, loaded: LoadedSpec):
        self.loaded = loaded
        self.spec = loaded.spec
        u = self.spec.units
        self.scales = UnitScales(LENGTH[u.length], ANGLE[u.angle], MASS[u.mass])
        self.problems: list[tuple[str, str]] = []
        ls = self.scales.length
        self.ref = self._reference_points(ls)
        self.body_names = tuple(self.spec.bodies)
        self.body_index = {name: i for i, name in enumerate(self.body_names)}
        self.body_index[GROUND] = len(self.body_names)
        self.local: dict[tuple[str, str], np.ndarray] = {}  # (body, point) -> body-frame vector (bodies step)
        self.com: dict[str, np.ndarray] = {}
        self.mass = np.zeros(0)  # (n_b,), from the bodies step
        self._rows = 0
        self._arm_bodies: list[np.ndarray] = []
        self._arm_local: list[np.ndarray] = []
        self._arms = 0

    def _reference_points(self, length: float) -> dict[str, np.ndarray]:
        """Every point at the reference pose, SI: coordinates as written, constructions computed
        from them (spec.points)."""
        from horseleg_cli.spec.points import resolve

        given = {n: (float(v[0]) * length, float(v[1]) * length) for n, v in self.spec.points.items()
                 if isinstance(v, tuple | list)}
        coords, problems = resolve(self.spec, given, length)
        for path, message in problems:
            self.fail(path, message)
        return {n: np.array(coords[n], dtype=float) for n in self.spec.points}

    @property
    def n_bodies(self) -> int:
        return len(self.body_names)

    # -- problems
    def fail(self, path: tuple, message: str) -> None:
        self.problems.append((self.loaded.where(path), message))

    def raise_if_failed(self) -> None:
        if self.problems:
            raise SpecError(self.loaded.file, self.problems)

    # -- body frames
    def local_vector(self, body: str, point: str) -> np.ndarray:
        """The body-frame vector of `point` on `body`; points not carried are placed at their
        reference coordinates (allowed only where the spec says so, e.g. slider axis points)."""
        if (body, point) in self.local:
            return self.local[(body, point)]
        if body == GROUND:
            return self.ref[point]
        return self.ref[point] - self.com[body]

    def carrier(self, point: str) -> str:
        """The body a point is reported on: the ground for ground points (they stay exactly where
        the file puts them), else the first moving body its joint lists, else the first body
        carrying it."""
        if point in self.spec.ground:
            return GROUND
        for jname, joint in self.spec.joints.items():
            if (joint.point or jname) == point:
                for b in joint.bodies:
                    if b != GROUND and (b, point) in self.local:
                        return b
        for bname in self.body_names:
            if (bname, point) in self.local:
                return bname
        return ""

    # -- layout
    def layout(self, family_cls, count: int, arms: tuple = ()) -> Layout:
        """Give the next `count` elements of `family_cls` their rows and arms (registry order is row
        order). `arms` holds, per arm of an element, the pair (bodies (k,), body-frame vectors (k, 2));
        the arm table takes them element by element, the element's arms in that order."""
        at = Layout(self._rows, self._arms, count, slice(self._arms, self._arms + count * len(arms)))
        self._rows += getattr(family_cls, "rows", 0) * count
        if count and arms:
            self._arm_bodies.append(np.stack([np.asarray(b, np.int64) for b, _ in arms], axis=1).reshape(-1))
            self._arm_local.append(np.stack([np.asarray(v, float).reshape(-1, 2) for _, v in arms], axis=1)
                                   .reshape(-1, 2))
            self._arms += count * len(arms)
        return at

    @property
    def n_rows(self) -> int:
        return self._rows

    def arm_table(self) -> tuple[np.ndarray, np.ndarray]:
        """(bodies (A,), body-frame vectors as complex numbers (A,)) of every family's arms."""
        if not self._arm_bodies:
            return np.zeros(0, np.int64), np.zeros(0, complex)
        local = np.concatenate(self._arm_local)
        return np.concatenate(self._arm_bodies), local[:, 0] + 1j * local[:, 1]
