"""The units a mechanism file may be written in and their factors to SI: the one table the schema,
the compile step, the ground rule and the reference-path reader all read. Everything after the spec
layer is SI."""

from __future__ import annotations

import math

LENGTH = {"m": 1.0, "cm": 1e-2, "mm": 1e-3}
ANGLE = {"rad": 1.0, "deg": math.pi / 180.0}
MASS = {"kg": 1.0, "g": 1e-3}
TIME = {"s": 1.0, "ms": 1e-3}  # reference paths only: a mechanism file's times are in s


# The unit of a field a `--set` path names, as the file writes it: {L} length, {M} mass, {A} angle,
# {D} the unit of the driver the field belongs to (its angle or length unit). Time is always s.
_FIELD_UNITS: tuple[tuple[str, str | None], ...] = (
    (r"points\.[^.]+\.\d", "{L}"),
    (r"bodies\.[^.]+\.(length|lengths\.\d|com\.\d)", "{L}"),
    (r"bodies\.[^.]+\.density", "{M}/{L}"),
    (r"bodies\.[^.]+\.mass", "{M}"),
    (r"bodies\.[^.]+\.inertia", "{M} {L}^2"),
    (r"joints\.[^.]+\.friction", "{M} {L}^2/s/{A}"),
    (r"joints\.[^.]+\.axis\.\d", None),
    (r"drivers\.[^.]+\.levels\.[^.]+", "{L}"),
    (r"drivers\.[^.]+\.function\.(value|mean|amplitude)", "{D}"),
    (r"drivers\.[^.]+\.function\.rate", "{D}/s"),
    (r"drivers\.[^.]+\.function\.omega", "rad/s"),
    (r"drivers\.[^.]+\.function\.phase", "{A}"),
    (r"drivers\.[^.]+\.function\.points\.\d+\.0", "s"),
    (r"drivers\.[^.]+\.function\.points\.\d+\.1", "{D}"),
    (r"forces\.[^.]+\.free_length", "{L}"),
    (r"forces\.[^.]+\.free_angle", "{A}"),
    (r"forces\.[^.]+\.(actuator_force|force\.\d)", "{M} {L}/s^2"),
    (r"forces\.[^.]+\.torque", "{M} {L}^2/s^2"),
    (r"initial_velocities\.[^.]+\.velocity\.\d", "{L}/s"),
    (r"initial_velocities\.[^.]+\.angular_velocity", "{A}/s"),
    (r"analysis\.(dt|t_end)", "s"),
    (r"analysis\.gravity\.\d", "{L}/s^2"),
    (r"analysis\.baumgarte\.(alpha|beta)", "1/s"),
    (r"gait\.(ground_line|ground_tolerance)", "{L}"),
)


def field_unit(spec, path: str) -> str | None:
    """The unit, in the file's own units, of the number at the `--set` path `path` of the mechanism
    `spec` ("mm" for `bodies.crank.length` of a file in mm, "g/mm" for a density, "deg/s" for a
    rotational driver's rate); None for a pure number or a path this table does not know."""
    import re

    u = spec.units
    driver = None
    parts = path.split(".")
    if parts[0] == "drivers" and len(parts) > 1:
        driver = spec.drivers.get(parts[1])
    fields = {"L": u.length, "M": u.mass, "A": u.angle,
              "D": (u.angle if driver.type == "rotational" else u.length) if driver is not None else u.length}
    if parts[0] == "forces" and len(parts) > 2 and parts[2] in ("stiffness", "damping"):
        force = spec.forces.get(parts[1])
        rotational = force is not None and force.type == "rotational_spring_damper"
        per = {"stiffness": "/s^2", "damping": "/s"}[parts[2]]
        text = f"{{M}} {{L}}^2{per}/{{A}}" if rotational else f"{{M}}{per}"
        return text.format(**fields)
    for pattern, text in _FIELD_UNITS:
        if re.fullmatch(pattern, path):
            return None if text is None else text.format(**fields)
    return None
