"""Construction points: a point declared by its place relative to other points (`{line: [A, B],
ratio: 2}`, `{frame: [A, B], local: [u, v]}`) instead of by coordinates.

The names a construction is built on, the order the points are computed in (each after the points
it is built on) and the arithmetic of one construction, in plain floats: the compile step applies it
to the file's reference coordinates, and again on each body to the points as the body places them
(a bar of given length moves its second point), so a point on a body's line stays on it exactly.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

from horseleg_cli.spec import schema
from horseleg_cli.spec.source import Path

XY = tuple[float, float]


def frame_points(value: schema.PointInFrame, spec: schema.MechanismSpec) -> tuple[str, str] | None:
    """The two points whose frame a `frame:` construction uses: the pair given, or the first two
    points of the body named (None when the body has fewer than two, or is not one)."""
    if not isinstance(value.frame, str):
        return tuple(value.frame)
    body = spec.bodies.get(value.frame)
    if body is None or len(body.points) < 2:
        return None
    return body.points[0], body.points[1]


def built_on(value, spec: schema.MechanismSpec) -> tuple[str, ...]:
    """The points a point's declaration is built on (none for coordinates)."""
    if isinstance(value, schema.PointOnLine):
        return tuple(value.line)
    if isinstance(value, schema.PointInFrame):
        return frame_points(value, spec) or ()
    return ()


def construction_problems(spec: schema.MechanismSpec) -> list[tuple[Path, str]]:
    """What the schema cannot see in the constructions: both or neither of ratio and distance, a
    body frame that is no body of two points, a point built on itself, directly or through others."""
    problems: list[tuple[Path, str]] = []
    for name, value in spec.points.items():
        at: Path = ("points", name)
        if isinstance(value, schema.PointOnLine):
            if (value.ratio is None) == (value.distance is None):
                problems.append((at, f"point '{name}' on the line [{', '.join(value.line)}]: give either ratio "
                                     "(multiples of |AB| from A) or distance (a length from A), one of them"))
            if value.line[0] == value.line[1]:
                problems.append(((*at, "line"), f"point '{name}': the line [{value.line[0]}, {value.line[1]}] "
                                                "needs two different points"))
        elif isinstance(value, schema.PointInFrame):
            if isinstance(value.frame, str):
                body = spec.bodies.get(value.frame)
                if body is None:
                    from horseleg_cli.spec.load import suggest

                    problems.append(((*at, "frame"), f"point '{name}': frame names body '{value.frame}', which is "
                                     f"not in bodies{suggest(value.frame, spec.bodies)} (or give two points [A, B])"))
                elif len(body.points) < 2:
                    problems.append(((*at, "frame"), f"point '{name}': body '{value.frame}' carries fewer than two "
                                     "points, so it has no frame; give two points [A, B]"))
            elif value.frame[0] == value.frame[1]:
                problems.append(((*at, "frame"), f"point '{name}': the frame [{value.frame[0]}, {value.frame[1]}] "
                                                 "needs two different points"))
    order, cycle = construction_order(spec)
    if cycle:
        problems.append((("points", cycle[0]), "points built on each other in a circle: "
                         + " -> ".join([*cycle, cycle[0]]) + "; one of them needs coordinates"))
    return problems


def construction_order(spec: schema.MechanismSpec) -> tuple[list[str], list[str]]:
    """(the constructed points, each after the points it is built on; a cycle of points built on
    each other, [] when there is none). Names that are not points are left to the name checks."""
    built = {n: [p for p in built_on(v, spec) if p in spec.points] for n, v in spec.points.items()
             if not isinstance(v, tuple | list)}
    order: list[str] = []
    state: dict[str, int] = {}  # 1: being visited, 2: done

    def visit(n: str, trail: list[str]) -> list[str]:
        if state.get(n) == 2 or n not in built:
            return []
        if state.get(n) == 1:
            return trail[trail.index(n):]
        state[n] = 1
        for p in built[n]:
            cycle = visit(p, [*trail, n])
            if cycle:
                return cycle
        state[n] = 2
        order.append(n)
        return []

    for n in built:
        cycle = visit(n, [])
        if cycle:
            return order, cycle
    return order, []


def construct(value, at: Callable[[str], XY], length: float = 1.0, frame: tuple[str, str] | None = None) -> XY:
    """The coordinates of one construction from those of the points it is built on (`at(name)`).
    `length` converts the construction's lengths (distance, offset, local) into the unit of the
    coordinates; `frame` is the pair a `frame:` construction uses (`frame_points`). ValueError when
    the two points coincide, so the line or frame has no direction."""
    a_name, b_name = value.line if isinstance(value, schema.PointOnLine) else frame
    ax, ay = at(a_name)
    bx, by = at(b_name)
    dx, dy = bx - ax, by - ay
    norm = math.hypot(dx, dy)
    if norm == 0.0:
        raise ValueError(f"points '{a_name}' and '{b_name}' coincide, so the line through them has no direction")
    if isinstance(value, schema.PointOnLine):
        if value.ratio is not None:
            px, py = ax + value.ratio * dx, ay + value.ratio * dy
        else:
            s = value.distance * length / norm
            px, py = ax + s * dx, ay + s * dy
        if value.offset:
            k = value.offset * length / norm
            px, py = px - k * dy, py + k * dx
        return px, py
    u, v = value.local[0] * length / norm, value.local[1] * length / norm
    return ax + u * dx - v * dy, ay + u * dy + v * dx


def resolve(spec: schema.MechanismSpec, given: Mapping[str, XY], length: float,
            order: list[str] | None = None) -> tuple[dict[str, XY], list[tuple[Path, str]]]:
    """Coordinates of every point: `given` (the points declared by coordinates, in the unit the
    result is in, `length` per file unit) with the constructions computed in order. Returns the
    coordinates and the problems (a construction on coinciding points)."""
    coords = dict(given)
    problems: list[tuple[Path, str]] = []
    for name in construction_order(spec)[0] if order is None else order:
        value = spec.points[name]
        frame = frame_points(value, spec) if isinstance(value, schema.PointInFrame) else None
        try:
            coords[name] = construct(value, coords.__getitem__, length, frame)
        except ValueError as exc:
            coords[name] = coords[built_on(value, spec)[0]]
            problems.append((("points", name), f"point '{name}': {exc}"))
    return coords, problems
