"""Compile a validated spec into a frozen, SI-unit `Model`.

The Model is what every solver reads: integer index maps, body-frame point vectors, one parameter
array set per constraint family, mass properties, forces, driver functions, and the fixed sparsity
pattern of the constraint Jacobian. It holds no state (that is `core.data.Data`).

Conventions (Nikravesh body coordinates):
- body i has q_i = [x_i, y_i, phi_i]; its origin is its centre of mass and its axes are the global
  axes at the reference pose, so phi_i = 0 there;
- the ground is a virtual body with index `n_bodies` whose coordinates are always zero, so family
  code needs no special case for it; its Jacobian columns are dropped;
- a revolute joint joining k bodies is k - 1 pins between its first body and each other body.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from horseleg_cli.errors import SpecError
from horseleg_cli.model.functions import DriverFunctions, make_spline
from horseleg_cli.model.pattern import jacobian_pattern
from horseleg_cli.spec import schema
from horseleg_cli.spec.load import LoadedSpec
from horseleg_cli.spec.schema import GROUND

LENGTH = {"m": 1.0, "cm": 1e-2, "mm": 1e-3}
ANGLE = {"rad": 1.0, "deg": math.pi / 180.0}
MASS = {"kg": 1.0, "g": 1e-3}
STANDARD_GRAVITY = 9.81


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


def _cross2(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def _frozen(a) -> np.ndarray:
    arr = np.array(a, dtype=float)
    arr.setflags(write=False)
    return arr


def _frozen_bool(a) -> np.ndarray:
    arr = np.array(a, dtype=bool)
    arr.setflags(write=False)
    return arr


def _frozen_int(a) -> np.ndarray:
    arr = np.array(a, dtype=np.int64).reshape(-1)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class PinFamily:
    """Revolute pins: r_j + A_j s_j - r_i - A_i s_i = 0 (2 rows each)."""

    bi: np.ndarray
    bj: np.ndarray
    si: np.ndarray  # (k, 2) body-frame vectors
    sj: np.ndarray
    joint: np.ndarray  # index into Model.joint_names
    friction: np.ndarray  # viscous coefficient per pin, N m s/rad

    @property
    def count(self) -> int:
        return len(self.bi)


@dataclass(frozen=True)
class SliderFamily:
    """Translational joints: n_i.(r_Pj - r_Pi) = 0 and phi_j - phi_i - phi0 = 0 (2 rows each)."""

    bi: np.ndarray
    bj: np.ndarray
    si: np.ndarray
    sj: np.ndarray
    ni: np.ndarray  # (k, 2) body-frame unit normal to the sliding axis, on body i
    phi0: np.ndarray
    joint: np.ndarray

    @property
    def count(self) -> int:
        return len(self.bi)


@dataclass(frozen=True)
class AngleDriverFamily:
    """Rotational drivers: phi_j - phi_i + c - f(t) = 0 (1 row each); value = phi_j - phi_i + c."""

    bi: np.ndarray
    bj: np.ndarray
    offset: np.ndarray
    driver: np.ndarray  # column of the driver function table

    @property
    def count(self) -> int:
        return len(self.bi)


@dataclass(frozen=True)
class DistanceDriverFamily:
    """Distance drivers: (d.d - f(t)^2) / 2 = 0 with d = r_Pj - r_Pi (1 row each)."""

    bi: np.ndarray
    bj: np.ndarray
    si: np.ndarray
    sj: np.ndarray
    driver: np.ndarray

    @property
    def count(self) -> int:
        return len(self.bi)


@dataclass(frozen=True)
class SpringFamily:
    """Point-to-point spring-damper-actuators."""

    bi: np.ndarray
    bj: np.ndarray
    si: np.ndarray
    sj: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    free_length: np.ndarray
    actuator: np.ndarray
    names: tuple[str, ...] = ()

    @property
    def count(self) -> int:
        return len(self.bi)


@dataclass(frozen=True)
class TorsionFamily:
    """Rotational spring-dampers between two bodies."""

    bi: np.ndarray
    bj: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    free_angle: np.ndarray
    names: tuple[str, ...] = ()

    @property
    def count(self) -> int:
        return len(self.bi)


@dataclass(frozen=True)
class BodyForceFamily:
    """Constant forces (global frame) applied at body-fixed points, and constant torques."""

    body: np.ndarray
    local: np.ndarray  # (k, 2) application point, body frame (zero: the centre of mass)
    force: np.ndarray  # (k, 2) N
    torque: np.ndarray  # (k,) N m
    names: tuple[str, ...] = ()

    @property
    def count(self) -> int:
        return len(self.body)


@dataclass(frozen=True)
class DriverInfo:
    name: str
    kind: str  # "rotational" | "distance"
    column: int  # index into DriverFunctions
    row: int  # its row in the constraint vector
    levels: dict[str, float]  # SI
    default_level: str | None
    unit: str  # "rad" or "m"


@dataclass(frozen=True)
class AnalysisDefaults:
    type: str
    t_end: float | None
    dt: float
    gravity: np.ndarray
    alpha: float
    beta: float | None
    integrator: str
    rtol: float
    atol: float


@dataclass(frozen=True)
class Model:
    name: str
    units: UnitScales
    body_names: tuple[str, ...]
    mass: np.ndarray  # (nb,)
    inertia: np.ndarray  # (nb,)
    q_ref: np.ndarray  # (3 nb,) reference pose
    qd_init: np.ndarray  # (3 nb,) requested initial velocities (before projection)
    qd_init_given: np.ndarray  # (3 nb,) bool: which components the file gives
    point_names: tuple[str, ...]
    point_body: np.ndarray  # (P,) carrying body, n_bodies for ground
    point_local: np.ndarray  # (P, 2) body-frame vector (global coordinates on the ground)
    point_ref: np.ndarray  # (P, 2) reference coordinates as written in the file (SI)
    joint_names: tuple[str, ...]
    joint_kinds: tuple[str, ...]
    joint_bodies: tuple[tuple[str, ...], ...]
    pins: PinFamily
    sliders: SliderFamily
    angle_drivers: AngleDriverFamily
    distance_drivers: DistanceDriverFamily
    springs: SpringFamily
    torsions: TorsionFamily
    body_forces: BodyForceFamily
    drivers: tuple[DriverInfo, ...]
    functions: DriverFunctions
    analysis: AnalysisDefaults
    end_effector: str | None
    reference_point: str | None
    loops: dict = field(default_factory=dict)
    row_offsets: dict[str, int] = field(default_factory=dict)
    n_rows: int = 0
    jac_rows: np.ndarray = field(default_factory=lambda: _frozen_int([]))
    jac_cols: np.ndarray = field(default_factory=lambda: _frozen_int([]))
    jac_keep: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))  # full slots kept (off-ground)
    length_scale: float = 1.0  # characteristic size of the mechanism (m), for relative tolerances
    row_owner: tuple[str, ...] = ()  # per constraint row: the joint or driver that owns it

    @property
    def n_bodies(self) -> int:
        return len(self.body_names)

    @property
    def n_coords(self) -> int:
        return 3 * len(self.body_names)

    @property
    def ground_index(self) -> int:
        return len(self.body_names)

    @property
    def n_joint_rows(self) -> int:
        return 2 * self.pins.count + 2 * self.sliders.count

    @property
    def n_driver_rows(self) -> int:
        return self.angle_drivers.count + self.distance_drivers.count

    @property
    def mobility(self) -> int:
        """Eq. (1) of the paper: 3 n_b - n_c, counting the joints' constraint rows, drivers excluded."""
        return self.n_coords - self.n_joint_rows

    @property
    def mobility_after_drivers(self) -> int:
        return self.mobility - self.n_driver_rows

    def driver(self, name: str) -> DriverInfo:
        for d in self.drivers:
            if d.name == name:
                return d
        raise KeyError(name)

    def point_index(self, name: str) -> int:
        return self.point_names.index(name)

    @property
    def total_mass(self) -> float:
        return float(self.mass.sum())


# ------------------------------------------------------------------------------------- compile
class _Compiler:
    def __init__(self, loaded: LoadedSpec):
        self.loaded = loaded
        self.spec = loaded.spec
        u = self.spec.units
        self.scales = UnitScales(LENGTH[u.length], ANGLE[u.angle], MASS[u.mass])
        self.problems: list[tuple[str, str]] = []
        ls = self.scales.length
        self.ref = {name: np.array(xy, dtype=float) * ls for name, xy in self.spec.points.items()}
        self.body_names = tuple(self.spec.bodies)
        self.body_index = {name: i for i, name in enumerate(self.body_names)}
        self.body_index[GROUND] = len(self.body_names)
        self.local: dict[tuple[str, str], np.ndarray] = {}  # (body, point) -> body-frame vector
        self.com: dict[str, np.ndarray] = {}

    def fail(self, path: tuple, message: str) -> None:
        self.problems.append((self.loaded.where(path), message))

    def raise_if_failed(self) -> None:
        if self.problems:
            raise SpecError(self.loaded.file, self.problems)

    # -- bodies
    def build_bodies(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s = self.scales
        nb = len(self.body_names)
        mass, inertia, q = np.zeros(nb), np.zeros(nb), np.zeros(3 * nb)
        for i, (bname, body) in enumerate(self.spec.bodies.items()):
            placed = {p: self.ref[p].copy() for p in body.points}  # where the body puts its points
            path = ("bodies", bname)
            if isinstance(body, schema.BarBody):
                p, qn = body.points[:2]
                u = placed[qn] - placed[p]
                ref_len = float(np.hypot(*u))
                length = body.length * s.length if body.length is not None else ref_len
                if ref_len == 0:
                    self.fail((*path, "points"), f"bar '{bname}': points '{p}' and '{qn}' coincide")
                    continue
                placed[qn] = placed[p] + u / ref_len * length
                m = body.density * s.mass / s.length * length
                com = 0.5 * (placed[p] + placed[qn])
                J = m * length**2 / 12.0
            elif isinstance(body, schema.TriangleBody):
                P, Q, R = body.points[:3]
                if body.lengths is not None:
                    a, b, c = (x * s.length for x in body.lengths)  # PQ, QR, RP
                    if a >= b + c or b >= a + c or c >= a + b:
                        self.fail(
                            (*path, "lengths"),
                            f"triangle '{bname}': sides {body.lengths} violate the triangle inequality",
                        )
                        continue
                    u = placed[Q] - placed[P]
                    un = float(np.hypot(*u))
                    if un == 0:
                        self.fail((*path, "points"), f"triangle '{bname}': '{P}' and '{Q}' coincide")
                        continue
                    u /= un
                    side = np.sign(_cross2(u, self.ref[R] - self.ref[P])) or 1.0
                    x = (a * a + c * c - b * b) / (2 * a)
                    y = math.sqrt(max(c * c - x * x, 0.0)) * side
                    placed[Q] = placed[P] + a * u
                    placed[R] = placed[P] + x * u + y * np.array([-u[1], u[0]])
                verts = [placed[P], placed[Q], placed[R]]
                mids, lens = [], []
                for k in range(3):
                    e0, e1 = verts[k], verts[(k + 1) % 3]
                    mids.append(0.5 * (e0 + e1))
                    lens.append(float(np.hypot(*(e1 - e0))))
                if min(lens) == 0 or abs(_cross2(verts[1] - verts[0], verts[2] - verts[0])) < 1e-12 * max(lens) ** 2:
                    self.fail((*path, "points"), f"triangle '{bname}': its three points are collinear")
                    continue
                rho = body.density * s.mass / s.length
                ms = np.array(lens) * rho
                m = float(ms.sum())
                com = (ms[:, None] * np.array(mids)).sum(0) / m
                J = float(
                    sum(
                        mk * Lk**2 / 12 + mk * np.sum((mid - com) ** 2)
                        for mk, Lk, mid in zip(ms, lens, mids, strict=True)
                    )
                )
            else:
                m = body.mass * s.mass
                com = placed[body.com] if isinstance(body.com, str) else np.array(body.com, float) * s.length
                J = body.inertia * s.mass * s.length**2
            mass[i], inertia[i] = m, J
            q[3 * i : 3 * i + 2] = com
            self.com[bname] = com
            for pname, xy in placed.items():
                self.local[(bname, pname)] = xy - com
        for pname in self.spec.ground:
            self.local[(GROUND, pname)] = self.ref[pname]
        self.raise_if_failed()
        return mass, inertia, q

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


def compile_model(loaded: LoadedSpec) -> Model:
    """Spec -> Model. Raises SpecError for problems that are the file's (with lines), ModelError for
    structural ones."""
    c = _Compiler(loaded)
    spec = c.spec
    s = c.scales
    mass, inertia, q_ref = c.build_bodies()
    bi_of = c.body_index

    # points and where they are reported
    point_names = tuple(spec.points)
    point_body, point_local = [], []
    for p in point_names:
        carrier = c.carrier(p)
        if not carrier:
            c.fail(("points", p), f"point '{p}' is carried by no body and is not a ground point")
            point_body.append(len(c.body_names))
            point_local.append(c.ref[p])
            continue
        point_body.append(bi_of[carrier])
        point_local.append(c.local_vector(carrier, p))
    c.raise_if_failed()

    # joints
    joint_names = tuple(spec.joints)
    joint_kinds, joint_bodies = [], []
    pin = {k: [] for k in ("bi", "bj", "si", "sj", "joint", "friction")}
    sl = {k: [] for k in ("bi", "bj", "si", "sj", "ni", "phi0", "joint")}
    row_owner: list[str] = []
    for ji, (jname, joint) in enumerate(spec.joints.items()):
        at = joint.point or jname
        joint_kinds.append(joint.type)
        joint_bodies.append(tuple(joint.bodies))
        if all(b == GROUND for b in joint.bodies):
            c.fail(("joints", jname, "bodies"), f"joint '{jname}' joins the ground to itself")
            continue
        if isinstance(joint, schema.RevoluteJoint):
            first = joint.bodies[0]
            for other in joint.bodies[1:]:
                pin["bi"].append(bi_of[first])
                pin["bj"].append(bi_of[other])
                pin["si"].append(c.local_vector(first, at))
                pin["sj"].append(c.local_vector(other, at))
                pin["joint"].append(ji)
                pin["friction"].append(joint.friction * s.torque / s.angle)
        else:
            guide, slider = joint.bodies
            axis = np.array(joint.axis, float)
            axis /= np.hypot(*axis)
            sl["bi"].append(bi_of[guide])
            sl["bj"].append(bi_of[slider])
            sl["si"].append(c.local_vector(guide, at))
            sl["sj"].append(c.local_vector(slider, at))
            sl["ni"].append([-axis[1], axis[0]])
            sl["phi0"].append(0.0)
            sl["joint"].append(ji)
    c.raise_if_failed()

    # drivers
    abcwp, tables, drivers = [], [], []
    ad = {k: [] for k in ("bi", "bj", "offset", "driver")}
    dd = {k: [] for k in ("bi", "bj", "si", "sj", "driver")}
    for di, (dname, drv) in enumerate(spec.drivers.items()):
        path = ("drivers", dname)
        scale = s.angle if drv.type == "rotational" else s.length
        levels = {k: v * s.length for k, v in (getattr(drv, "levels", None) or {}).items()}
        fn = drv.function
        if fn is None:  # a distance driver held at its default level
            abcwp.append((levels[drv.level], 0.0, 0.0, 0.0, 0.0))
        elif fn.type == "constant":
            abcwp.append((fn.value * scale, 0.0, 0.0, 0.0, 0.0))
        elif fn.type == "linear":
            abcwp.append((fn.value * scale, fn.rate * scale, 0.0, 0.0, 0.0))
        elif fn.type == "harmonic":
            abcwp.append((fn.mean * scale, 0.0, fn.amplitude * scale, fn.omega, fn.phase * s.angle))
        else:
            try:
                spline, period = make_spline(fn.points, scale, fn.periodic)
            except ValueError as exc:
                c.fail((*path, "function", "points"), str(exc))
                abcwp.append((0.0, 0.0, 0.0, 0.0, 0.0))
                continue
            abcwp.append((0.0, 0.0, 0.0, 0.0, 0.0))
            tables.append((di, spline, period))
        if isinstance(drv, schema.RotationalDriver):
            body = drv.body
            if body is None:
                both = [b for b in c.body_names if (b, drv.axle) in c.local and (b, drv.pin) in c.local]
                if len(both) != 1:
                    c.fail(
                        path,
                        f"driver '{dname}': {'no' if not both else 'more than one'} body carries both "
                        f"'{drv.axle}' and '{drv.pin}'"
                        + (f" ({', '.join(both)}); name one with body:" if both else ""),
                    )
                    continue
                body = both[0]
            rel = drv.relative_to
            if rel is None:
                others = {b for j, jt in spec.joints.items() if (jt.point or j) == drv.axle for b in jt.bodies} - {body}
                if len(others) == 1:
                    rel = others.pop()
                elif not others and drv.axle in spec.ground:
                    rel = GROUND
                else:
                    c.fail(path, f"driver '{dname}': cannot tell which body the angle is relative to; set relative_to:")
                    continue
            v = c.local_vector(body, drv.pin) - c.local_vector(body, drv.axle)
            if np.hypot(*v) == 0:
                c.fail(path, f"driver '{dname}': axle and pin coincide")
                continue
            ad["bi"].append(bi_of[rel])
            ad["bj"].append(bi_of[body])
            ad["offset"].append(math.atan2(v[1], v[0]))
            ad["driver"].append(di)
            unit = "rad"
        else:
            bodies = drv.bodies or (c.carrier(drv.points[0]), c.carrier(drv.points[1]))
            for k, (b, p) in enumerate(zip(bodies, drv.points, strict=True)):
                if not b or (b, p) not in c.local:
                    c.fail(
                        (*path, "points", k),
                        f"driver '{dname}': point '{p}' is not carried by {'any body' if not b else repr(b)}",
                    )
            if c.problems:
                continue
            dd["bi"].append(bi_of[bodies[0]])
            dd["bj"].append(bi_of[bodies[1]])
            dd["si"].append(c.local_vector(bodies[0], drv.points[0]))
            dd["sj"].append(c.local_vector(bodies[1], drv.points[1]))
            dd["driver"].append(di)
            unit = "m"
        drivers.append(DriverInfo(dname, drv.type, di, -1, levels, getattr(drv, "level", None), unit))
    c.raise_if_failed()

    # forces
    sp = {k: [] for k in ("bi", "bj", "si", "sj", "stiffness", "damping", "free_length", "actuator")}
    sp_names, to_names = [], []
    to = {k: [] for k in ("bi", "bj", "stiffness", "damping", "free_angle")}
    bf = {k: [] for k in ("body", "local", "force", "torque", "names")}
    for fname, f in spec.forces.items():
        if isinstance(f, schema.SpringDamper):
            bodies = f.bodies or (c.carrier(f.points[0]), c.carrier(f.points[1]))
            sp["bi"].append(bi_of[bodies[0]])
            sp["bj"].append(bi_of[bodies[1]])
            sp["si"].append(c.local_vector(bodies[0], f.points[0]))
            sp["sj"].append(c.local_vector(bodies[1], f.points[1]))
            sp["stiffness"].append(f.stiffness * s.mass)  # force/length = mass/s^2
            sp["damping"].append(f.damping * s.mass)
            sp["free_length"].append(f.free_length * s.length)
            sp["actuator"].append(f.actuator_force * s.force)
            sp_names.append(fname)
        elif isinstance(f, schema.RotationalSpringDamper):
            to["bi"].append(bi_of[f.bodies[0]])
            to["bj"].append(bi_of[f.bodies[1]])
            to["stiffness"].append(f.stiffness * s.torque / s.angle)
            to["damping"].append(f.damping * s.torque / s.angle)
            to["free_angle"].append(f.free_angle * s.angle)
            to_names.append(fname)
        else:
            bf["body"].append(bi_of[f.body])
            bf["local"].append(c.local_vector(f.body, f.point) if f.point else np.zeros(2))
            bf["force"].append(np.array(f.force, float) * s.force)
            bf["torque"].append(f.torque * s.torque)
            bf["names"].append(fname)

    # initial velocities
    qd_init = np.zeros(3 * len(c.body_names))
    qd_given = np.zeros(3 * len(c.body_names), bool)
    for bname, iv in spec.initial_velocities.items():
        b = bi_of[bname]
        qd_init[3 * b : 3 * b + 2] = np.array(iv.velocity) * s.length
        qd_init[3 * b + 2] = iv.angular_velocity * s.angle
        qd_given[3 * b : 3 * b + 2] = "velocity" in iv.model_fields_set
        qd_given[3 * b + 2] = "angular_velocity" in iv.model_fields_set

    a = spec.analysis
    gravity = np.array(a.gravity, float) * s.length if a.gravity is not None else np.array([0.0, -STANDARD_GRAVITY])
    analysis = AnalysisDefaults(
        a.type, a.t_end, a.dt, _frozen(gravity), a.baumgarte.alpha, a.baumgarte.beta, a.integrator, a.rtol, a.atol
    )

    pins = PinFamily(
        _frozen_int(pin["bi"]),
        _frozen_int(pin["bj"]),
        _frozen(np.reshape(pin["si"], (-1, 2))),
        _frozen(np.reshape(pin["sj"], (-1, 2))),
        _frozen_int(pin["joint"]),
        _frozen(pin["friction"]),
    )
    sliders = SliderFamily(
        _frozen_int(sl["bi"]),
        _frozen_int(sl["bj"]),
        _frozen(np.reshape(sl["si"], (-1, 2))),
        _frozen(np.reshape(sl["sj"], (-1, 2))),
        _frozen(np.reshape(sl["ni"], (-1, 2))),
        _frozen(sl["phi0"]),
        _frozen_int(sl["joint"]),
    )
    angle_drivers = AngleDriverFamily(
        _frozen_int(ad["bi"]), _frozen_int(ad["bj"]), _frozen(ad["offset"]), _frozen_int(ad["driver"])
    )
    distance_drivers = DistanceDriverFamily(
        _frozen_int(dd["bi"]),
        _frozen_int(dd["bj"]),
        _frozen(np.reshape(dd["si"], (-1, 2))),
        _frozen(np.reshape(dd["sj"], (-1, 2))),
        _frozen_int(dd["driver"]),
    )
    springs = SpringFamily(
        _frozen_int(sp["bi"]),
        _frozen_int(sp["bj"]),
        _frozen(np.reshape(sp["si"], (-1, 2))),
        _frozen(np.reshape(sp["sj"], (-1, 2))),
        _frozen(sp["stiffness"]),
        _frozen(sp["damping"]),
        _frozen(sp["free_length"]),
        _frozen(sp["actuator"]),
        tuple(sp_names),
    )
    torsions = TorsionFamily(
        _frozen_int(to["bi"]),
        _frozen_int(to["bj"]),
        _frozen(to["stiffness"]),
        _frozen(to["damping"]),
        _frozen(to["free_angle"]),
        tuple(to_names),
    )

    # constraint row layout: pins, sliders, angle drivers, distance drivers
    offsets = {"pins": 0}
    offsets["sliders"] = offsets["pins"] + 2 * pins.count
    offsets["angle_drivers"] = offsets["sliders"] + 2 * sliders.count
    offsets["distance_drivers"] = offsets["angle_drivers"] + angle_drivers.count
    n_rows = offsets["distance_drivers"] + distance_drivers.count
    for k in range(pins.count):
        row_owner += [joint_names[pins.joint[k]]] * 2
    for k in range(sliders.count):
        row_owner += [joint_names[sliders.joint[k]]] * 2
    names_by_column = list(spec.drivers)
    row_owner += [f"driver {names_by_column[d]}" for d in angle_drivers.driver]
    row_owner += [f"driver {names_by_column[d]}" for d in distance_drivers.driver]
    drivers_out = []
    for d in drivers:
        if d.kind == "rotational":
            row = offsets["angle_drivers"] + int(np.flatnonzero(angle_drivers.driver == d.column)[0])
        else:
            row = offsets["distance_drivers"] + int(np.flatnonzero(distance_drivers.driver == d.column)[0])
        drivers_out.append(DriverInfo(d.name, d.kind, d.column, row, d.levels, d.default_level, d.unit))

    ref_pts = np.array([c.ref[p] for p in point_names])
    span = float(np.ptp(ref_pts, axis=0).max()) if len(ref_pts) > 1 else 1.0
    model = Model(
        name=spec.name or Path(loaded.file).stem,
        units=s,
        body_names=c.body_names,
        mass=_frozen(mass),
        inertia=_frozen(inertia),
        q_ref=_frozen(q_ref),
        qd_init=_frozen(qd_init),
        qd_init_given=_frozen_bool(qd_given),
        point_names=point_names,
        point_body=_frozen_int(point_body),
        point_local=_frozen(np.reshape(point_local, (-1, 2))),
        point_ref=_frozen(ref_pts),
        joint_names=joint_names,
        joint_kinds=tuple(joint_kinds),
        joint_bodies=tuple(joint_bodies),
        pins=pins,
        sliders=sliders,
        angle_drivers=angle_drivers,
        distance_drivers=distance_drivers,
        springs=springs,
        torsions=torsions,
        body_forces=BodyForceFamily(
            _frozen_int(bf["body"]),
            _frozen(np.reshape(bf["local"], (-1, 2))),
            _frozen(np.reshape(bf["force"], (-1, 2))),
            _frozen(bf["torque"]),
            tuple(bf["names"]),
        ),
        drivers=tuple(drivers_out),
        functions=DriverFunctions(_frozen(np.reshape(abcwp, (-1, 5))), tuple(tables)),
        analysis=analysis,
        end_effector=spec.end_effector,
        reference_point=spec.reference_point,
        loops={k: v.model_dump() for k, v in spec.loops.items()},
        row_offsets=offsets,
        n_rows=n_rows,
        length_scale=span if span > 0 else 1.0,
        row_owner=tuple(row_owner),
    )
    rows, cols, keep = jacobian_pattern(model)
    keep.setflags(write=False)
    object.__setattr__(model, "jac_rows", _frozen_int(rows))
    object.__setattr__(model, "jac_cols", _frozen_int(cols))
    object.__setattr__(model, "jac_keep", keep)
    return model
