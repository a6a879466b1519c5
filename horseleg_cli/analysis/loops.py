"""Loop geometry over a simulated cycle: angle series and their ranges, side lengths, the collinear
reduction of a loop, the four-bar letters of a four-joint loop, the self-intersection test and the
transmission angle. Pure numpy on point series ``{name: (N, 2) positions}``; the classes built on
them (Grashof, Muller, transmission sign) are in `classification.fourbar`.

Conventions:

* **Angles.** ``[P, Q]`` is the counter-clockwise angle of the vector P→Q from +x; ``[P, Q, R]`` is
  the angle at Q from Q→P to Q→R, counter-clockwise, in (−π, π] per sample. Both are then unwrapped
  over time. Ranges are reported by `unwrapped_range_deg` (the middle in [0, 360), hi = lo + span; whole
  turns as [0, 360]).
* **Collinear points.** `reduce_collinear` drops a joint that stays on the line through its two loop
  neighbours (off it by at most 1e-3 of the loop's perimeter); with ``between`` it must also stay
  *between* them, so a point riding on a rigid bar between two of the bar's other points goes (D on
  the bar C–O2 turns O2-F-E-C-D-O2 into the four-bar O2-F-E-C) while a corner beyond a neighbour
  stays.
* **Four-bar letters** (`fourbar_letters`: g ground/frame, a input, b output, h coupler). The frame
  is the side between the input and output pivots: the pivot of ``[P, Q]`` is P, of ``[P, Q, R]``
  it is Q. Failing that: the side a rotational driver's angle is taken relative to, when the driven
  body is the next side at the axle (the axle is then the input pivot); else the ground side; else
  the loop's closing side.
* **Transmission angle μ** (`transmission_angle`) is the angle at B between B→A and B→Q, in [0, π].
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from horseleg_cli.model.graph import open_loop
from horseleg_cli.spec.schema import GROUND

__all__ = ["COLLINEAR_REL_TOL", "angle_series", "crossed", "fourbar_letters", "loop_lengths", "reduce_collinear",
           "side_lengths", "transmission_angle", "unwrapped_range_deg"]

COLLINEAR_REL_TOL = 1e-3  # a joint is on a line within 1e-3 x the loop's perimeter
_FloatArray = NDArray[np.float64]


def transmission_angle(A: np.ndarray, B: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """μ at B between B→A and B→Q, rad in [0, π], for (N, 2) positions (a fixed point may be (2,))."""
    u = A - B
    v = Q - B
    return np.arctan2(np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]), np.sum(u * v, axis=1))


def unwrapped_range_deg(angles_rad: ArrayLike, *, full_turn_tol_deg: float = 1e-6) -> tuple[float, float]:
    """(lo, hi) in degrees of an angle series over a cycle, after ``np.unwrap``.

    The range is shifted by whole turns so that its middle lies in [0, 360) (hi = lo + span), so a
    range across 0 reads e.g. (-10, 10), never (0.01, 359.99) nor (350, 370). A span within
    ``full_turn_tol_deg`` plus the largest sample-to-sample step of n whole turns (n ≥ 1) reads
    (0, 360·n): a full turn is (0, 360) whether or not the cycle's last sample repeats the first.
    Raises ``ValueError`` on empty or non-finite input.
    """
    x = np.asarray(angles_rad, dtype=float).ravel()
    if x.size == 0:
        raise ValueError("angle series is empty")
    if not np.all(np.isfinite(x)):
        raise ValueError("angle series contains NaN or infinite values")
    u = np.degrees(np.unwrap(x))
    lo, hi = float(u.min()), float(u.max())
    span = hi - lo
    step = float(np.max(np.abs(np.diff(u)))) if u.size > 1 else 0.0
    turns = round(span / 360.0)
    if turns >= 1 and abs(span - 360.0 * turns) <= full_turn_tol_deg + step:
        return (0.0, 360.0 * turns)
    # whole turns off so that the range's middle lies in [0, 360): a range across 0 reads -3.3-41.1
    # (as the loops figure draws it), not 356.7-401.1
    shift = 360.0 * math.floor(0.5 * (lo + hi) / 360.0)
    return (lo - shift, hi - shift)


def _series(points_xy: Mapping[str, ArrayLike], name: str) -> _FloatArray:
    if name not in points_xy:
        raise ValueError(f"unknown point {name!r}; known points: {sorted(points_xy)}")
    arr = np.asarray(points_xy[name], dtype=float)
    if arr.ndim == 1 and arr.shape == (2,):
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"point {name!r} must be an (N, 2) array, got shape {arr.shape}")
    return arr


def angle_series(points_xy: Mapping[str, ArrayLike], spec: Sequence[str]) -> _FloatArray:
    """An angle over time, in radians, unwrapped (see ``np.unwrap``).

    ``[P, Q]``: the counter-clockwise angle of the vector P→Q from +x. ``[P, Q, R]``: the angle at Q
    from Q→P to Q→R, counter-clockwise positive, taken in (−π, π] per sample and then unwrapped over
    time (so it may leave (−π, π] as the series goes on). ``points_xy`` maps point names to (N, 2)
    positions (a (2,) array counts as a fixed point). Raises ``ValueError`` for an unknown name, a bad
    spec, mismatched lengths or a zero-length vector (coincident points: the angle is undefined).
    """
    names = list(spec)
    if len(names) not in (2, 3) or not all(isinstance(s, str) for s in names):
        raise ValueError(f"an angle is [P, Q] or [P, Q, R] (point names), got {spec!r}")
    arrs = [_series(points_xy, s) for s in names]
    n = max(len(x) for x in arrs)
    if any(len(x) not in (1, n) for x in arrs):
        raise ValueError(f"points {names} have different numbers of samples")
    arrs = [np.broadcast_to(x, (n, 2)) for x in arrs]
    if len(names) == 2:
        v = arrs[1] - arrs[0]
        if np.any(np.hypot(v[:, 0], v[:, 1]) == 0.0):
            raise ValueError(f"angle {names}: points {names[0]} and {names[1]} coincide")
        ang = np.arctan2(v[:, 1], v[:, 0])
    else:
        u = arrs[0] - arrs[1]
        v = arrs[2] - arrs[1]
        if np.any(np.hypot(u[:, 0], u[:, 1]) == 0.0) or np.any(np.hypot(v[:, 0], v[:, 1]) == 0.0):
            raise ValueError(f"angle {names}: the vertex {names[1]} coincides with an arm point")
        ang = np.arctan2(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0], np.sum(u * v, axis=1))
        ang = np.where(ang <= -math.pi, math.pi, ang)  # atan2 gives −π for (−0, −1): use +π
    return np.unwrap(ang)


def _open_loop(joints: Sequence[str]) -> list[str]:
    js = open_loop(joints)
    if len(js) < 3:
        raise ValueError(f"a loop needs at least 3 distinct joints, got {list(joints)}")
    return js


def _at(points_xy: Mapping[str, ArrayLike], name: str, index: int | None) -> _FloatArray:
    if name not in points_xy:
        raise ValueError(f"unknown point {name!r}; known points: {sorted(points_xy)}")
    arr = np.asarray(points_xy[name], dtype=float)
    if arr.shape == (2,):
        return arr
    if arr.ndim == 2 and arr.shape[1] == 2:
        if index is None:
            raise ValueError(f"point {name!r} is a time series; pass index=")
        return arr[index]
    raise ValueError(f"point {name!r} must be a (2,) or (N, 2) array, got shape {arr.shape}")


def loop_lengths(points_xy: Mapping[str, ArrayLike], joints: Sequence[str], *,
                 index: int | None = None) -> list[float]:
    """Side lengths of a loop at one instant: |J₀J₁|, |J₁J₂|, …, |J₋₁J₀| (closing side last).

    ``joints`` in loop order; a repeated first joint at the end ("O2-F-E-C-D-O2") is dropped.
    ``points_xy`` values are (2,) positions, or (N, 2) series with ``index`` choosing the instant.
    """
    js = _open_loop(joints)
    pts = [_at(points_xy, j, index) for j in js]
    return [float(np.hypot(*(pts[(i + 1) % len(pts)] - pts[i]))) for i in range(len(pts))]


def reduce_collinear(points_xy: Mapping[str, ArrayLike], joints: Sequence[str], *,
                     tol: float | None = None, between: bool = False) -> list[str]:
    """Drop loop joints that stay on the straight line through their two loop neighbours.

    A joint P with neighbours N₋ and N₊ is dropped when its distance from the line N₋N₊ is ≤ ``tol`` at
    every sample (default: 1e-3 × the loop's perimeter at the first sample); the side N₋–N₊ then
    replaces N₋–P–N₊ (so five-point loops like O2-F-E-C-D-O2 with D on C–O2 become four-bars). With
    ``between``, P must also project inside the segment N₋N₊ (to the same tolerance) at every sample,
    and neighbours closer than ``tol`` decide nothing: a joint on the line but beyond a neighbour (C in
    D-C-O2 with D between C and O2) is then a real corner of the loop and is kept. Repeats until no
    joint drops or three joints are left; returns the joints kept, in loop order, open (no repeated
    first joint). A joint that is collinear only at some instants is kept.
    """
    js = _open_loop(joints)
    series = {j: _series(points_xy, j) for j in js}
    n = max(len(x) for x in series.values())
    series = {j: np.broadcast_to(x, (n, 2)) for j, x in series.items()}
    if tol is None:
        first = {j: x[0] for j, x in series.items()}
        tol = COLLINEAR_REL_TOL * sum(loop_lengths(first, js))
    changed = True
    while changed and len(js) > 3:
        changed = False
        for i, p in enumerate(js):
            m, q = js[i - 1], js[(i + 1) % len(js)]
            base = series[q] - series[m]
            rel = series[p] - series[m]
            blen = np.hypot(base[:, 0], base[:, 1])
            cross = np.abs(base[:, 0] * rel[:, 1] - base[:, 1] * rel[:, 0])
            if between:
                if np.any(blen <= tol):
                    continue
                along = np.sum(base * rel, axis=1) / blen
                drop = np.all(cross / blen <= tol) and np.all(along >= -tol) and np.all(along <= blen + tol)
            else:
                dist = np.where(blen > 0, cross / np.where(blen > 0, blen, 1.0), np.hypot(rel[:, 0], rel[:, 1]))
                drop = np.all(dist <= tol)
            if drop:
                js = js[:i] + js[i + 1:]
                changed = True
                break
    return js


def side_lengths(pts: Mapping[str, np.ndarray], p: str, q: str) -> np.ndarray:
    """|PQ| at every sample."""
    v = pts[q] - pts[p]
    return np.hypot(v[:, 0], v[:, 1])


def crossed(xy: list[np.ndarray]) -> bool:
    """Does the quadrilateral xy[0..3] self-intersect (opposite sides properly cross)?"""

    def orient(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    def cross(p1, p2, p3, p4):
        d1, d2 = orient(p3, p4, p1), orient(p3, p4, p2)
        d3, d4 = orient(p1, p2, p3), orient(p1, p2, p4)
        return d1 * d2 < 0 and d3 * d4 < 0

    return cross(xy[0], xy[1], xy[2], xy[3]) or cross(xy[1], xy[2], xy[3], xy[0])


def fourbar_letters(joints: list[str], sides: list[set[str]], declared_in, declared_out,
                     crank: list[tuple[str, str, str]]) -> tuple[int, int, str]:
    """(index of O, index of Q, how) in the 4-joint loop; O the input pivot, Q the output pivot."""
    n = 4

    def pivot(spec):
        if spec is None:
            return None
        p = spec[0] if len(spec) == 2 else spec[1]
        return joints.index(p) if p in joints else None

    pi, po = pivot(declared_in), pivot(declared_out)
    if pi is not None and po is not None and (po - pi) % n in (1, n - 1):
        return pi, po, "declared pivots"
    for axle, body, rel in crank:
        if axle not in joints:
            continue
        k = joints.index(axle)
        before, after = sides[(k - 1) % n], sides[k]  # J_{k-1}–J_k and J_k–J_{k+1}
        if rel in before and body in after:
            return k, (k - 1) % n, "rotational driver"
        if rel in after and body in before:
            return k, (k + 1) % n, "rotational driver"
    for i, s in enumerate(sides):
        if GROUND in s:
            return i, (i + 1) % n, "ground side"
    return 0, n - 1, "closing side"
