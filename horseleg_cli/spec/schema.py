"""The mechanism file in the user's language: pydantic v2 models, `schema_version: 1`.

Everything here is in the file's own units (see `Units`); nothing is converted. Names are the user's
names. The compile step (`horseleg_cli.model`) turns a validated `MechanismSpec` into SI arrays.

Field order and docstrings matter: they become the JSON Schema that editors show
(`horseleg schema`).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag

from horseleg_cli.spec.settings import ANALYSES, DEFAULTS, INTEGRATORS, STANDARD_GRAVITY, Settings
from horseleg_cli.spec.types import Finite, NonNegative, Positive, SchemaVersion, Text
from horseleg_cli.spec.units import ANGLE, LENGTH, MASS

SCHEMA_VERSION = 1
GROUND = "ground"

Vec2 = tuple[Finite, Finite]
Name = Annotated[str, Field(min_length=1, max_length=80, pattern=r"^[A-Za-z_][A-Za-z0-9_.\-]*$")]


EXPECT_DESCRIPTION = "targets `horseleg check` evaluates on this file (see horseleg_cli.spec.targets)"


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


# ----------------------------------------------------------------------------------------- points
class PointOnLine(Strict):
    """A point on the line through two points A, B (`line: [A, B]`): with `ratio: r` it is
    A + r (B - A), r times |AB| from A along A->B (r = 2: as far beyond B as B is from A); with
    `distance: d`, d (file length unit) from A towards B. `offset` moves it that far to the left of
    A->B. Its coordinates are computed, exactly, from A and B's."""

    line: tuple[Name, Name]
    ratio: Finite | None = Field(None, description="multiples of |AB| from A along A->B")
    distance: Finite | None = Field(None, description="length from A along A->B, in the file's length unit")
    offset: Finite = Field(0.0, description="length to the left of A->B, in the file's length unit")


class PointInFrame(Strict):
    """A point at local coordinates [u, v] (file length unit) in the frame of two points A, B
    (`frame: [A, B]`), or of a body's first two points (`frame: BODY`): origin A, x axis along A->B,
    y axis to its left. Its coordinates are computed, exactly, from A and B's."""

    frame: Name | tuple[Name, Name]
    local: Vec2


def _point_form(value) -> str | None:
    if isinstance(value, list | tuple):
        return POINT_TAG + "xy"
    if isinstance(value, dict):
        found = [k for k in ("line", "frame") if k in value]
        return POINT_TAG + found[0] if len(found) == 1 else None
    if isinstance(value, PointOnLine):
        return POINT_TAG + "line"
    if isinstance(value, PointInFrame):
        return POINT_TAG + "frame"
    return None


POINT_TAG = "point:"  # the union tags below; spec.load drops them from error locations
Point = Annotated[
    Annotated[Vec2, Tag(POINT_TAG + "xy")]
    | Annotated[PointOnLine, Tag(POINT_TAG + "line")]
    | Annotated[PointInFrame, Tag(POINT_TAG + "frame")],
    Discriminator(
        _point_form,
        custom_error_type="point_form",
        custom_error_message="a point is [x, y], or a construction: {line: [A, B], ratio: r} (or distance: d), "
        "or {frame: [A, B], local: [u, v]}",
    ),
]
Construction = PointOnLine | PointInFrame


class Units(Strict):
    """Units of every number in the file. Derived quantities follow: density mass/length, inertia
    mass*length^2, force mass*length/s^2, gravity length/s^2, rates per second. A file without a
    units block is in m, rad and kg; a units block must name its angle unit, so that a rate written
    in deg/s is never read as rad/s."""

    length: Literal[tuple(LENGTH)] = "m"  # type: ignore[valid-type]
    angle: Literal[tuple(ANGLE)] = Field(  # type: ignore[valid-type]
        description="unit of every angle and angular rate, rad or deg; a units block must give it"
    )
    mass: Literal[tuple(MASS)] = "kg"  # type: ignore[valid-type]


# ----------------------------------------------------------------------------- driver functions
class ConstantFunction(Strict):
    """f(t) = value."""

    type: Literal["constant"]
    value: Finite


class LinearFunction(Strict):
    """f(t) = value + rate * t (rate in units per second)."""

    type: Literal["linear"]
    value: Finite = 0.0
    rate: Finite


class HarmonicFunction(Strict):
    """f(t) = mean + amplitude * sin(omega * t + phase). mean and amplitude are in the driver's
    units (the file's angle or length unit); omega is the sinusoid's angular frequency, always in
    rad/s (2 pi / period, as the paper's crank rate), whatever the file's angle unit; phase is in the
    file's angle unit."""

    type: Literal["harmonic"]
    mean: Finite = 0.0
    amplitude: Finite
    omega: Finite = Field(description="angular frequency of the sinusoid in rad/s (2 pi / period), in every file")
    phase: Finite = Field(0.0, description="phase at t = 0, in the file's angle unit")


class TableFunction(Strict):
    """A C2 cubic spline through (t, value) pairs; `periodic` repeats it with period t_last - t_first
    (the first and last values must then agree). Outside the table a non-periodic spline extrapolates
    its end polynomials."""

    type: Literal["table"]
    points: list[Vec2] = Field(min_length=4)
    periodic: bool = False


Function = Annotated[ConstantFunction | LinearFunction | HarmonicFunction | TableFunction, Field(discriminator="type")]


# ----------------------------------------------------------------------------------------- bodies
class BarBody(Strict):
    """A uniform slender bar between its first two points (I = m L^2 / 12 about its centre).
    Further points ride on the bar at their reference positions."""

    type: Literal["bar"]
    points: list[Name] = Field(min_length=2)
    density: Positive = Field(description="mass per length")
    length: Positive | None = Field(
        None, description="bar length; when given, the coordinates only guess the assembly branch"
    )


class TriangleBody(Strict):
    """The rigid union of the three bars joining its first three points P, Q, R, each a uniform
    slender bar of the given linear density. Further points ride on it at their reference positions."""

    type: Literal["triangle"]
    points: list[Name] = Field(min_length=3)
    density: Positive = Field(description="mass per length")
    lengths: tuple[Positive, Positive, Positive] | None = Field(
        None, description="side lengths [PQ, QR, RP]; when given, the coordinates only guess the branch"
    )


class RigidBody(Strict):
    """A body with explicit mass properties."""

    type: Literal["rigid"]
    points: list[Name] = Field(min_length=1)
    mass: Positive
    com: Name | Vec2 = Field(description="centre of mass: a point name or reference coordinates")
    inertia: NonNegative = Field(description="moment of inertia about the centre of mass")


Body = Annotated[BarBody | TriangleBody | RigidBody, Field(discriminator="type")]


# ----------------------------------------------------------------------------------------- joints
class RevoluteJoint(Strict):
    """A pin at `point` (default: the joint's name) joining two or more bodies (`ground` may be one).
    Internally it is k - 1 pairwise pins between the first body and each other body."""

    type: Literal["revolute"]
    point: Name | None = None
    bodies: list[Name] = Field(min_length=2)
    friction: NonNegative = Field(0.0, description="viscous friction torque per relative rate")


class TranslationalJoint(Strict):
    """A slider: `bodies[1]` slides on `bodies[0]` along `axis` (global direction at the reference
    pose) through `point`, without relative rotation. `point` is taken at its reference coordinates
    as a point fixed on each body; neither body has to carry it."""

    type: Literal["translational"]
    point: Name | None = None
    bodies: tuple[Name, Name]
    axis: Vec2


Joint = Annotated[RevoluteJoint | TranslationalJoint, Field(discriminator="type")]


# ---------------------------------------------------------------------------------------- drivers
class RotationalDriver(Strict):
    """Drives the unwrapped counter-clockwise angle of the axle->pin vector (from +x, or relative to
    `relative_to`'s axes) to f(t). The driven body carries both points; by default it is found from
    them, and `relative_to` is the other body pinned at the axle."""

    type: Literal["rotational"]
    axle: Name
    pin: Name
    function: Function
    body: Name | None = None
    relative_to: Name | None = None


class DistanceDriver(Strict):
    """Drives the distance between two points to f(t) (the paper's relative distance driver).
    Named `levels` (e.g. min/avg/max) are constant lengths a sweep can pick by name; `level` picks
    the default when `function` is omitted."""

    type: Literal["distance"]
    points: tuple[Name, Name]
    bodies: tuple[Name, Name] | None = None
    function: Function | None = None
    levels: dict[Name, Positive] | None = None
    level: Name | None = None


Driver = Annotated[RotationalDriver | DistanceDriver, Field(discriminator="type")]


# ----------------------------------------------------------------------------------------- forces
class SpringDamper(Strict):
    """Point-to-point spring, damper and constant actuator along the line between two points.
    Tension is positive: F = stiffness (L - free_length) + damping dL/dt - actuator_force pulls
    the points together."""

    type: Literal["spring_damper"]
    points: tuple[Name, Name]
    bodies: tuple[Name, Name] | None = None
    stiffness: NonNegative = 0.0
    damping: NonNegative = 0.0
    free_length: NonNegative = 0.0
    actuator_force: Finite = Field(0.0, description="constant force pushing the points apart")


class RotationalSpringDamper(Strict):
    """Torque -stiffness (phi_j - phi_i - free_angle) - damping (phi_j' - phi_i') on bodies[1],
    and its reaction on bodies[0]."""

    type: Literal["rotational_spring_damper"]
    bodies: tuple[Name, Name]
    stiffness: NonNegative = 0.0
    damping: NonNegative = 0.0
    free_angle: Finite = 0.0


class BodyForce(Strict):
    """A constant force (global frame) at `point` (default: the centre of mass) and a torque."""

    type: Literal["body_force"]
    body: Name
    force: Vec2 = (0.0, 0.0)
    torque: Finite = 0.0
    point: Name | None = None


Force = Annotated[SpringDamper | RotationalSpringDamper | BodyForce, Field(discriminator="type")]


# --------------------------------------------------------------------------------- loops, state
class Loop(Strict):
    """A closed loop of joints in order, and its input and output angles for classification. An
    angle is [P, Q] (the counter-clockwise angle of P->Q from +x) or [P, Q, R] (at Q, from Q->P to
    Q->R)."""

    joints: list[Name] = Field(min_length=3)
    input: list[Name] | None = Field(None, min_length=2, max_length=3)
    output: list[Name] | None = Field(None, min_length=2, max_length=3)


class InitialVelocity(Strict):
    velocity: Vec2 = (0.0, 0.0)
    angular_velocity: Finite = 0.0


class Baumgarte(Strict):
    """Constraint stabilisation gamma - 2 alpha Phi' - beta^2 Phi. beta defaults to sqrt(2 alpha)."""

    alpha: NonNegative = DEFAULTS.alpha
    beta: NonNegative | None = DEFAULTS.beta


class Analysis(Strict):
    """Defaults for `horseleg simulate`; every one can be overridden on the command line."""

    type: Literal[ANALYSES] = DEFAULTS.analysis  # type: ignore[valid-type]
    t_end: Positive | None = Field(DEFAULTS.t_end,
                                   description="default: one period of the first rotational driver, else 1 s")
    dt: Positive = DEFAULTS.dt
    gravity: Vec2 | None = Field(None, description=f"length/s^2; default (0, -{STANDARD_GRAVITY} m/s^2)")
    baumgarte: Baumgarte = Baumgarte()
    integrator: Literal[INTEGRATORS] = DEFAULTS.integrator  # type: ignore[valid-type]
    rtol: Positive = DEFAULTS.rtol
    atol: Positive = DEFAULTS.atol

    def settings(self, length: float) -> Settings:
        """This block as the file's layer of the settings tree, in SI (`length`: m per file unit)."""
        g = self.gravity
        gravity = (0.0, -STANDARD_GRAVITY) if g is None else (g[0] * length, g[1] * length)
        return Settings(analysis=self.type, t_end=self.t_end, dt=self.dt, integrator=self.integrator,
                        alpha=self.baumgarte.alpha, beta=self.baumgarte.beta, rtol=self.rtol, atol=self.atol,
                        gravity=gravity)


class Gait(Strict):
    """The end effector is a foot: its path gets the gait metrics (duty factor, step height, ...),
    read with this ground rule. A file without a gait block gets the path metrics only. `gait: {}`
    takes the default rule. `ground_tolerance` is a length, or a string such as "2%" meaning a
    percentage of each run's step height."""

    ground_tolerance: Positive | str = "2%"
    ground_line: Finite | None = Field(None, description="a fixed ground line y = ground_line")
    stance_direction: Literal["+x", "-x"] | None = None


class PathMetrics(Strict):
    """How the path metrics of the end effector (stroke, straightness, ...) are taken."""

    straight_fraction: Annotated[float, Field(gt=0, le=1, allow_inf_nan=False)] = Field(
        0.25, description="the straightest segment is sought over this fraction of the cycle (of the run, "
        "without a crank)")


class MechanismSpec(Strict):
    """A planar linkage: named points at the reference (assembly) pose, the bodies that carry them,
    joints, drivers, forces and analysis defaults."""

    schema_version: SchemaVersion
    name: Text | None = None
    description: Text | None = None
    units: Units = Units(angle="rad")
    points: dict[Name, Point] = Field(
        min_length=1, description="[x, y] at the reference pose, or a construction on other points")
    ground: list[Name] = Field(default_factory=list, description="fixed points, carried by the ground")
    bodies: dict[Name, Body] = Field(min_length=1)
    joints: dict[Name, Joint] = Field(default_factory=dict)
    drivers: dict[Name, Driver] = Field(default_factory=dict)
    forces: dict[Name, Force] = Field(default_factory=dict)
    initial_velocities: dict[Name, InitialVelocity] = Field(default_factory=dict)
    end_effector: Name | None = None
    reference_point: Name | None = None
    loops: dict[Name, Loop] = Field(default_factory=dict)
    analysis: Analysis = Analysis()
    gait: Gait | None = Field(None, description="present (even empty, gait: {}): the end effector is a foot "
                              "and gets the gait metrics")
    path_metrics: PathMetrics = PathMetrics()
    # an `expect:` block is validated by its own schema (`spec.targets.Expectations`), which
    # `spec.load` applies where a file has one: building that schema is a third of the cost of
    # loading pydantic's models, and most files and runs have no such block
    expect: Any = Field(None, description=EXPECT_DESCRIPTION)
