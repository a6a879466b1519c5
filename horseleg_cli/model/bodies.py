"""Compile step: mass properties and body frames.

Each body's origin is its centre of mass and its axes are the global axes at the reference pose.
Bars and triangles with lengths given are placed by those lengths (the coordinates only choose the
assembly branch); a triangle is the rigid union of its three uniform bars.
"""

from __future__ import annotations

import math

import numpy as np

from horseleg_cli.model.context import CompileContext
from horseleg_cli.spec import schema
from horseleg_cli.spec.schema import GROUND


def _cross2(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def _place_constructions(c: CompileContext, body, placed: dict[str, np.ndarray]) -> None:
    """Points of the body declared by construction on the body's own points, placed again from
    where the body puts those (a bar of given length moves its second point): a point written on
    the line A->B at 2 |AB| stays exactly there. A construction on points of other bodies keeps its
    reference coordinates, like any point riding on the body."""
    from horseleg_cli.spec.points import construct, construction_order, frame_points

    mine = set(body.points)
    for name in construction_order(c.spec)[0]:
        value = c.spec.points[name]
        frame = frame_points(value, c.spec) if isinstance(value, schema.PointInFrame) else None
        base = tuple(value.line) if isinstance(value, schema.PointOnLine) else frame
        if name in mine and base and set(base) <= mine:
            try:
                xy = construct(value, lambda p: (float(placed[p][0]), float(placed[p][1])), c.scales.length, frame)
            except ValueError:
                continue  # the reference coordinates already failed with the same message
            placed[name] = np.array(xy)


def compile_bodies(c: CompileContext) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(mass (n_b,), inertia (n_b,), reference pose q (3 n_b,)); fills the context's body frames
    (`local`, `com`)."""
    s = c.scales
    nb = c.n_bodies
    mass, inertia, q = np.zeros(nb), np.zeros(nb), np.zeros(3 * nb)
    for i, (bname, body) in enumerate(c.spec.bodies.items()):
        placed = {p: c.ref[p].copy() for p in body.points}  # where the body puts its points
        path = ("bodies", bname)
        if isinstance(body, schema.BarBody):
            p, qn = body.points[:2]
            u = placed[qn] - placed[p]
            ref_len = float(np.hypot(*u))
            length = body.length * s.length if body.length is not None else ref_len
            if ref_len == 0:
                c.fail((*path, "points"), f"bar '{bname}': points '{p}' and '{qn}' coincide")
                continue
            placed[qn] = placed[p] + u / ref_len * length
            _place_constructions(c, body, placed)
            m = body.density * s.mass / s.length * length
            com = 0.5 * (placed[p] + placed[qn])
            J = m * length**2 / 12.0
        elif isinstance(body, schema.TriangleBody):
            P, Q, R = body.points[:3]
            if body.lengths is not None:
                a, b, cc = (x * s.length for x in body.lengths)  # PQ, QR, RP
                if a > b + cc or b > a + cc or cc > a + b:  # a flat one, a side the sum of the others, is one
                    c.fail(
                        (*path, "lengths"),
                        f"triangle '{bname}': sides {body.lengths} violate the triangle inequality",
                    )
                    continue
                u = placed[Q] - placed[P]
                un = float(np.hypot(*u))
                if un == 0:
                    c.fail((*path, "points"), f"triangle '{bname}': '{P}' and '{Q}' coincide")
                    continue
                u /= un
                side = np.sign(_cross2(u, c.ref[R] - c.ref[P])) or 1.0
                x = (a * a + cc * cc - b * b) / (2 * a)
                y = math.sqrt(max(cc * cc - x * x, 0.0)) * side
                placed[Q] = placed[P] + a * u
                placed[R] = placed[P] + x * u + y * np.array([-u[1], u[0]])
            _place_constructions(c, body, placed)
            verts = [placed[P], placed[Q], placed[R]]
            mids, lens = [], []
            for k in range(3):
                e0, e1 = verts[k], verts[(k + 1) % 3]
                mids.append(0.5 * (e0 + e1))
                lens.append(float(np.hypot(*(e1 - e0))))
            if min(lens) == 0:  # collinear corners are a flat triangle, a rigid body all the same
                c.fail((*path, "points"), f"triangle '{bname}': two of its three points coincide")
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
            _place_constructions(c, body, placed)
            m = body.mass * s.mass
            com = placed[body.com] if isinstance(body.com, str) else np.array(body.com, float) * s.length
            J = body.inertia * s.mass * s.length**2
        mass[i], inertia[i] = m, J
        q[3 * i : 3 * i + 2] = com
        c.com[bname] = com
        for pname, xy in placed.items():
            c.local[(bname, pname)] = xy - com
    for pname in c.spec.ground:
        c.local[(GROUND, pname)] = c.ref[pname]
    c.raise_if_failed()
    c.mass = mass
    return mass, inertia, q
