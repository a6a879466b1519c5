"""One loop's entry of `classify --json`: its four-bar classes and its transmission, from the loop's
topology (`model.graph.LoopDefinition`) and the simulated positions of one cycle per level.

The entry is built in steps, each adding its keys: the collinear reduction, the constancy of the
sides, the four-bar classes (a four-joint loop of constant sides), the angle ranges and the
transmission verdict, the type. Per level the loop also reports ``by_level`` (its transmission,
Grashof, Muller code, lengths, μ range).

**Angles α (input) and β (output)** are the ones the file declares; a loop that declares none (every
automatic loop) gets derived ones: for a four-bar with pivots O (input) and Q (output), α = [Q, O, A]
(the input bar from the frame line, θ₂) and β = [O, Q, B] (the output bar from the frame line, seen
from Q: θ₄ − 180°); for a triangle J0-J1-J2, α = [J0, J1] and β = [J0, J2]; longer loops get none.

**Four-bar classes.** Lengths are measured from the simulated positions at each level (SI metres), so
a distance driver side has its level's length. The Muller code takes the bars in the reduced loop
order starting at its first joint, ``muller_code(J0J1, J1J2, J2J3, J3J0)``, crossed when the loop
polygon self-intersects; it is our reconstruction (``muller_note``). ε is ``eps_fraction`` of the
loop's perimeter. The branch for toggle angles is the side of B from the directed line A→Q (+1
left). Toggle angles are input angles θ₂ from the frame line O→Q; when the frame is fixed they are
also given from +x (``toggle_angles_abs_deg``). The transmission angle μ is taken over the simulated
samples (``transmission_angle_deg``; the closed form over the input's feasible range is
``transmission_angle_closed_form_deg``).

**Levels.** The top-level ``transmission`` is the verdict over all levels: linear only if linear at
every level, linearity_index the worst, sign the common sign (else "reversing"), k the mean of the
levels' k. The top-level ``grashof``, ``muller_code``, letters and toggles are those of the reference
level; ``transmission_angle_deg`` spans all levels.

**Type and label.** ``type``: the Grashof class for a crank-driven four-bar (its α turns fully at the
reference level), the Muller code for a rocker-driven one, ``foot`` for a rigid triangle (three
joints, constant shape, so α − β is constant), ``<n>R`` for any other all-revolute loop of n joints
(``5R``), and the joint letters in loop order (``RRRP``) for a loop with translational joints.
``label``: ``biological`` where the transmission is linear, ``engineering`` otherwise; None when no
α/β exist.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from horseleg_cli.analysis.loops import (
    angle_series,
    crossed,
    fourbar_joints,
    loop_lengths,
    reduce_collinear,
    reduced_sides,
    side_lengths,
    transmission_angle,
    unwrapped_range_deg,
)
from horseleg_cli.classification import fourbar as C

__all__ = ["loop_entry"]

CONST_REL_TOL = 1e-4  # a side (or a triangle's shape) is constant within 1e-4 x perimeter
RIGID_ANGLE_TOL = 1e-3  # rad: alpha - beta constant for a rigid triangle

Cycles = list[tuple[str, dict[str, np.ndarray]]]  # (level label, point -> (N, 2) positions) per level


def loop_entry(ld, cycles: Cycles, reference: int, crank: Sequence[tuple[str, str, str]], *,
               eps_fraction: float, linear_threshold: float, rate_floor: float) -> dict[str, Any]:
    """The entry of loop `ld` over the simulated `cycles` (`reference`: the index of the reference
    level); `crank` as `model.graph.crank_sides`."""
    notes = list(ld.notes)
    cycles = [(label, {j: pos[p] for j, p in zip(ld.joints, ld.points, strict=True)} | pos) for label, pos in cycles]
    joints = list(ld.joints)
    if len(set(joints)) != len(joints) or len(joints) < 3:
        return _unclassified(ld, joints, notes)
    revolute = all(k == "R" for k in ld.kinds)
    reduced, collapsed, sides = _reduce(ld, cycles, revolute, notes)
    entry: dict[str, Any] = {
        "name": ld.name, "joints": list(ld.reported), "type": None, "label": None,
        "grashof": None, "muller_code": None, "muller_note": None,
        "transmission": None, "ranges": None, "transmission_angle_deg": None,
        "source": ld.source, "sides": list(ld.sides), "reduced_joints": reduced, "collapsed": collapsed,
        "input": ld.input, "output": ld.output,
    }
    by_level: dict[str, dict[str, Any]] = {label: {} for label, _ in cycles}
    n = len(reduced)
    constant = revolute and _constant_sides(reduced, cycles, notes)
    angles = (ld.input, ld.output)
    if revolute and n == 4 and constant:
        angles = _fourbar(entry, by_level, reduced, sides, cycles, reference, crank, eps_fraction, notes)
    elif revolute and n == 3 and constant and None in angles:
        angles = [reduced[0], reduced[1]], [reduced[0], reduced[2]]
        entry["input"], entry["output"] = angles
        entry["angles_derived"] = True
    elif revolute and n == 4:
        notes.append("a side changes length over the cycle: no four-bar classes")
    turns, rigid = _transmission(entry, by_level, angles, cycles, reference, notes,
                                 linear_threshold=linear_threshold, rate_floor=rate_floor)
    if not revolute:
        entry["type"] = "".join(ld.kinds)
    elif n == 3 and constant:
        entry["type"] = "foot"
        if entry["transmission"] is not None and not rigid:
            notes.append("α − β is not constant although the triangle is rigid: the angles do not both "
                         "ride on it")
    elif n == 4 and constant and entry["grashof"] is not None:
        entry["type"] = entry["grashof"]["class"] if turns else entry["muller_code"]
        entry["crank_driven"] = turns
    else:
        entry["type"] = f"{n}R"
    entry["by_level"] = by_level
    entry["notes"] = notes
    return entry


def _unclassified(ld, joints: list[str], notes: list[str]) -> dict[str, Any]:
    return {"name": ld.name, "joints": list(ld.reported), "type": None, "label": None,
            "grashof": None, "muller_code": None, "muller_note": None, "transmission": None,
            "ranges": None, "transmission_angle_deg": None, "source": ld.source,
            "sides": list(ld.sides), "reduced_joints": joints, "collapsed": [],
            "input": ld.input, "output": ld.output, "by_level": {},
            "notes": [*notes, "the loop visits a joint twice (or has fewer than 3): not classified"]}


def _reduce(ld, cycles: Cycles, revolute: bool, notes: list[str]) -> tuple[list[str], list[str], list[set[str]]]:
    """(joints kept, joints collapsed, the links of each side of the reduced loop): a joint between
    its loop neighbours at every sample of every level is dropped (all-revolute loops only)."""
    joints, sides_raw = list(ld.joints), list(ld.sides)
    reduced, collapsed = list(joints), []
    if revolute and len(joints) > 3:
        stacked = {j: np.concatenate([pts[j] for _, pts in cycles]) for j in joints}
        reduced = reduce_collinear(stacked, joints, between=True)
        collapsed = [j for j in joints if j not in reduced]
        if collapsed:
            notes.append(f"on the segment between its loop neighbours at every sample, so collapsed into "
                         f"that straight side: {', '.join(collapsed)}")
    for i, j in enumerate(joints):
        s0, s1 = sides_raw[i - 1], sides_raw[i]
        if len(reduced) > 3 and j in reduced and s0 is not None and s0 == s1:
            notes.append(f"joint {j}: both loop sides lie on '{s0}' but it is not collinear with its "
                         f"neighbours; kept")
    if any(s is None for s in sides_raw):
        bad = [f"{joints[i]}–{joints[(i + 1) % len(joints)]}" for i, s in enumerate(sides_raw) if s is None]
        notes.append(f"no body or driver joins {', '.join(bad)}: not a closed chain of the joint graph")
    return reduced, collapsed, reduced_sides(joints, sides_raw, reduced)


def _constant_sides(reduced: list[str], cycles: Cycles, notes: list[str]) -> bool:
    """Does every side keep its length over every level's cycle? Notes each one that does not."""
    n, constant = len(reduced), True
    for label, pts in cycles:
        perim = sum(loop_lengths(pts, reduced, index=0))
        for k in range(n):
            d = side_lengths(pts, reduced[k], reduced[(k + 1) % n])
            if float(np.ptp(d)) > CONST_REL_TOL * perim:
                constant = False
                notes.append(f"level {label}: side {reduced[k]}–{reduced[(k + 1) % n]} changes length "
                             f"by {float(np.ptp(d)):.3g} m over the cycle")
    return constant


def _fourbar(entry, by_level, reduced, sides, cycles: Cycles, reference: int, crank, eps_fraction: float,
             notes: list[str]):
    """The four-bar letters and, per level, its classes; returns the (input, output) angles."""
    O, A, B, Q, how = fourbar_joints(reduced, sides, entry["input"], entry["output"], crank)
    entry["fourbar"] = {"ground": [O, Q], "input": [O, A], "output": [Q, B], "coupler": [A, B], "frame_from": how}
    angles = entry["input"], entry["output"]
    if None in angles:
        angles = [Q, O, A], [O, Q, B]
        entry["input"], entry["output"] = angles
        entry["angles_derived"] = True
    mu_lo, mu_hi = [], []
    for label, pts in cycles:
        info, mu = _fourbar_level(pts, reduced, (O, A, B, Q), eps_fraction)
        if mu is None:
            notes.append(f"level {label}: {info.pop('error')}")
        else:
            mu_lo.append(float(mu.min()))
            mu_hi.append(float(mu.max()))
        by_level[label].update(info)
    ref = by_level[cycles[reference][0]]
    if "grashof" in ref:
        entry["grashof"] = ref["grashof"]
        entry["muller_code"] = ref["muller_code"]
        entry["muller_note"] = C.MULLER_NOTE
        for key in ("lengths", "branch", "toggle_angles_deg", "toggle_angles_abs_deg",
                    "transmission_angle_closed_form_deg"):
            if key in ref:
                entry[key] = ref[key]
        entry["transmission_angle_deg"] = [min(mu_lo), max(mu_hi)]
        classes = {lv["grashof"]["class"] for lv in by_level.values() if "grashof" in lv}
        if len(classes) > 1:
            notes.append("the Grashof class changes with the level: "
                         + ", ".join(f"{label}: {by_level[label]['grashof']['class']}"
                                     for label, _ in cycles if "grashof" in by_level[label]))
    return angles


def _fourbar_level(pts, reduced, letters, eps_fraction: float) -> tuple[dict[str, Any], np.ndarray | None]:
    """One level's four-bar entry and its μ series in degrees (None, with "error" in the entry, when
    the lengths admit no mobile assembly)."""
    O, A, B, Q = letters
    L = {k: float(np.mean(side_lengths(pts, *ends))) for k, ends in
         (("g", (O, Q)), ("a", (O, A)), ("b", (Q, B)), ("h", (A, B)))}
    order = [float(np.mean(side_lengths(pts, reduced[k], reduced[(k + 1) % 4]))) for k in range(4)]
    eps = eps_fraction * sum(order)
    info: dict[str, Any] = {"lengths": {"ground": L["g"], "input": L["a"], "output": L["b"], "coupler": L["h"]},
                            "loop_lengths": order}
    g, a, b, h = L["g"], L["a"], L["b"], L["h"]
    try:
        gr = C.grashof(g, a, b, h, eps=eps)
    except ValueError as exc:
        return {**info, "error": str(exc)}, None
    is_crossed = crossed([pts[j][0] for j in reduced])
    mu = np.degrees(transmission_angle(pts[A], pts[B], pts[Q]))
    qa, ba = pts[Q][0] - pts[A][0], pts[B][0] - pts[A][0]
    branch = 1 if qa[0] * ba[1] - qa[1] * ba[0] >= 0 else -1
    toggles = C.toggle_angles(g, a, b, h, branch=branch).to_dict()
    info.update({
        "grashof": gr.to_dict(), "T_zero": list(gr.zero_T), "eps": eps,
        "muller_code": C.muller_code(*order, crossed=is_crossed, eps=eps), "crossed": is_crossed, "branch": branch,
        "transmission_angle_deg": [float(mu.min()), float(mu.max())],
        "transmission_angle_closed_form_deg": list(C.transmission_angle_range(g, a, b, h)),
        "toggle_angles_deg": toggles,
    })
    oq = pts[Q] - pts[O]
    frame = np.unwrap(np.arctan2(oq[:, 1], oq[:, 0]))
    if float(np.ptp(frame)) <= 1e-6:  # a fixed frame: the toggles from +x too
        f0 = math.degrees(float(frame[0]))
        info["toggle_angles_abs_deg"] = {k: sorted((x + f0) % 360.0 for x in vals) for k, vals in toggles.items()}
    return info, mu


def _transmission(entry, by_level, angles, cycles: Cycles, reference: int, notes: list[str], *,
                  linear_threshold: float, rate_floor: float) -> tuple[bool, bool]:
    """Angle ranges and the transmission verdict over the levels, into the entry. Returns (the input
    turns fully at the reference level, alpha - beta stays constant)."""
    alpha, beta = angles
    turns, rigid = False, True
    if alpha is None or beta is None:
        return turns, rigid
    ranges: dict[str, dict[str, list[float]]] = {}
    results: list[C.TransmissionResult] = []
    for i, (label, pts) in enumerate(cycles):
        try:
            al, be = angle_series(pts, alpha), angle_series(pts, beta)
        except ValueError as exc:
            notes.append(f"level {label}: {exc}")
            continue
        ra, rb = unwrapped_range_deg(al), unwrapped_range_deg(be)
        ranges[label] = {"alpha_deg": list(ra), "beta_deg": list(rb)}
        if i == reference:
            turns = ra[1] - ra[0] >= 360.0 - 1e-9
        rigid = rigid and float(np.ptp(al - be)) <= RIGID_ANGLE_TOL
        try:
            tr = C.transmission(al, be, rate_floor=rate_floor, linear_threshold=linear_threshold)
        except ValueError as exc:
            notes.append(f"level {label}: {exc}")
            continue
        results.append(tr)
        by_level[label]["transmission"] = tr.to_dict()
        by_level[label]["alpha_full_turn"] = ra[1] - ra[0] >= 360.0 - 1e-9
    entry["ranges"] = ranges or None
    if results:
        signs = {t.sign for t in results}
        entry["transmission"] = {"sign": signs.pop() if len(signs) == 1 else "reversing",
                                 "linear": all(t.linear for t in results),
                                 "linearity_index": max(t.linearity_index for t in results),
                                 "k": float(np.mean([t.k for t in results]))}
        entry["label"] = "biological" if entry["transmission"]["linear"] else "engineering"
    return turns, rigid
