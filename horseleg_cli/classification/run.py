"""`horseleg classify`, the run layer: simulate one kinematic cycle per level and classify every loop
of the mechanism over it (``classify --json``, docs/json-output.md). It never prints and never touches files:
the CLI hands the file's text in (and has checked its options) and gets a JSON-ready dict back.

The loops come from the joint graph (`model.graph`: declared loops first, then the automatic ones of
a cycle basis), each loop's entry from `classification.loop_entry` (four-bar classes, angle ranges,
transmission; the loop geometry is `analysis.loops`, the classes `classification.fourbar`).

**Levels.** One kinematic cycle (t in [0, T], T one period of the rotational driver: 2π/|rate|, or
2π/ω for a harmonic rocker) is simulated per level: the cartesian product of the chosen levels of the
distance drivers (default: every declared level of every distance driver that declares levels; a
mechanism without any has one level, ``base``). A level is named by its level name (``min``) with one
driver, ``L3=min,L4=max`` with several. The reference level is the distance driver's default
``level:`` when it was simulated, else the first level.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from horseleg_cli.classification import fourbar as C
from horseleg_cli.classification.loop_entry import loop_entry
from horseleg_cli.core.workspace import Workspace
from horseleg_cli.errors import ModelError, NumericalError, SpecError
from horseleg_cli.model.compile import Model, compile_model
from horseleg_cli.model.graph import crank_sides, cycle_basis, joint_graph, loop_definitions
from horseleg_cli.simulation.run import RunOptions, RunRequest, execute, resolve_drivers
from horseleg_cli.spec.load import Override, parse_spec

__all__ = ["BASE_LEVEL", "classify_bare_fourbar", "classify_mechanism", "cycle_basis", "declared_levels",
           "joint_graph"]

BASE_LEVEL = "base"
LINEAR_THRESHOLD = 0.02  # linear when the fit residual is at most this fraction of the output's range
RATE_FLOOR = 0.01  # the transmission's sign is judged where |alpha rate| > this fraction of its largest


# ------------------------------------------------------------------------------------ levels, period


@dataclass(frozen=True)
class _Level:
    label: str
    settings: tuple[tuple[str, str], ...]
    values: dict[str, float]  # SI
    reference: bool = False


def _levels(model: Model, levels: Mapping[str, Sequence[str]] | None) -> list[_Level]:
    if levels is None:
        chosen = {d.name: list(d.levels) for d in model.drivers if d.kind == "distance" and d.levels}
    else:
        chosen = {}
        names = [d.name for d in model.drivers]
        for name, vals in levels.items():
            where = "--l3" if name == "L3" else "--driver"
            vals = [str(v).strip() for v in vals]
            if name not in names:
                resolve_drivers(model, ((name, ""),), where)  # raises the one "no driver named" error
            if not vals or any(not v for v in vals):
                raise SpecError(where, [("", f"driver '{name}': give at least one level")])
            d = model.driver(name)
            if d.kind != "distance":
                raise SpecError(where, [("", f"driver '{name}' is {d.kind}: levels apply to distance drivers")])
            resolve_drivers(model, tuple((name, v) for v in vals), where)  # the one check of driver values
            chosen[name] = vals
    if not chosen:
        return [_Level(BASE_LEVEL, (), {}, True)]
    out = []
    items = list(chosen.items())
    for combo in itertools.product(*(vals for _, vals in items)):
        settings = tuple((name, v) for (name, _), v in zip(items, combo, strict=True))
        _, attrs = resolve_drivers(model, settings)
        values = {name: float(attrs[name]) for name, _ in settings}
        ref = all(model.driver(name).default_level is not None and v == model.driver(name).default_level
                  for name, v in settings)
        label = settings[0][1] if len(settings) == 1 else ",".join(f"{n}={v}" for n, v in settings)
        out.append(_Level(label, settings, values, ref))
    if not any(lv.reference for lv in out):
        out[0] = _Level(out[0].label, out[0].settings, out[0].values, True)
    else:  # only the first match is the reference
        seen = False
        for i, lv in enumerate(out):
            if lv.reference and seen:
                out[i] = _Level(lv.label, lv.settings, lv.values, False)
            seen = seen or lv.reference
    return out


def declared_levels(model: Model) -> list[tuple[str, tuple[tuple[str, str], ...], bool]]:
    """The levels `classify` simulates by default (every declared level of every distance driver
    that declares levels, all combinations; one `base` level without any): (label, driver
    settings, whether it is the reference level), in order."""
    return [(lv.label, lv.settings, lv.reference) for lv in _levels(model, None)]


def _period(model: Model, held: set[str]) -> tuple[float | None, str]:
    """One cycle: the first rotational driver's 2π/|rate| (2π/ω for a harmonic rocker, a periodic
    table's period); else a driver with a harmonic or periodic motion that is not held at a level."""
    ordered = [d for d in model.drivers if d.kind == "rotational"] + \
              [d for d in model.drivers if d.kind != "rotational" and d.name not in held]
    for d in ordered:
        period, how = model.functions.cycle_period(d.column, turns=d.kind == "rotational")
        if period is not None:
            return period, f"driver '{d.name}' ({how})"
    return None, ""


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.bool_ | bool):
        return bool(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.floating | float):
        f = float(x)
        return f if math.isfinite(f) else None
    return x



# ------------------------------------------------------------------------------------ public API


def classify_mechanism(text: str, file: str, *, levels: Mapping[str, Sequence[str]] | None = None,
                       dt: float | None = None, eps_fraction: float = C.DEFAULT_EPS_FRACTION,
                       linear_threshold: float = LINEAR_THRESHOLD, rate_floor: float = RATE_FLOOR,
                       overrides: Sequence[Override] = ()) -> dict[str, Any]:
    """Classify every loop of a mechanism; the ``classify --json`` dict (docs/json-output.md), JSON-ready.

    ``levels`` maps a driver name to the level names (or numbers in the file's units) to simulate,
    e.g. ``{"L3": ["min", "max"]}``; default every declared level of every distance driver (module
    docstring). ``dt`` defaults to the file's ``analysis.dt``. Returns ``{"loops": [...], "notes":
    [...], "levels": {label: {"drivers", "status", "samples", "t_end", "dt"}}, "cycle_rank",
    "declared_rank", "mechanism", "length_unit", "settings"}``. Loops come declared first (file
    order), then ``auto_1``, …; each has the documented keys plus ``muller_note``, ``source``,
    ``sides``, ``reduced_joints``, ``collapsed``, ``input``, ``output``, ``by_level`` and ``notes``,
    and a four-bar also ``fourbar`` (its letters), ``lengths``, ``branch``, ``toggle_angles_deg``.
    Raises SpecError / ModelError as the rest of the stack does, and SpecError for bad ``levels``
    or settings. A level whose run stops early (lock-up) is classified over the samples computed,
    with its status and a note.
    """
    if not (isinstance(eps_fraction, int | float) and 0.0 <= eps_fraction < 1.0):
        raise SpecError("--eps", [("", f"eps_fraction must be in [0, 1), got {eps_fraction!r}")])
    if not (isinstance(rate_floor, int | float) and 0.0 <= rate_floor < 1.0):
        raise SpecError("--rate-floor", [("", f"must be in [0, 1), got {rate_floor!r}")])
    loaded = parse_spec(text, file, tuple(overrides))
    model = compile_model(loaded)
    _require_fully_driven(model, file)
    lvls = _levels(model, levels)
    period, why = _period(model, {name for lv in lvls for name, _ in lv.settings})
    if period is None:
        period = model.analysis.t_end or 1.0
        why = "no periodic driver: the file's analysis t_end" if model.analysis.t_end else \
            "no periodic driver and no t_end: 1 s"
    step = float(dt or model.analysis.dt or 1e-3)
    notes: list[str] = [C.MULLER_NOTE,
                        f"one cycle per level: t in [0, {period:.6g}] s ({why}), dt = {step:g} s, kinematic"]
    crank = crank_sides(loaded.spec, model)
    defs, rank, declared_rank = loop_definitions(loaded.spec, model, crank)
    notes.append(f"{rank} independent loop(s) in the joint graph; the declared loops span {declared_rank}, "
                 f"{len(defs) - len(loaded.spec.loops)} automatic loop(s) complete the basis")
    cycles, level_info = _simulate(text, file, model, lvls, period, step, tuple(overrides), notes)
    reference = next(i for i, lv in enumerate(lvls) if lv.reference)
    loops = [loop_entry(ld, cycles, reference, crank, eps_fraction=eps_fraction,
                        linear_threshold=linear_threshold, rate_floor=rate_floor) for ld in defs]
    notes.append("angles: [P, Q] is the counter-clockwise angle of P→Q from +x; [P, Q, R] the angle at Q "
                 "from Q→P to Q→R; unwrapped, ranges [lo, hi] with lo in [0, 360)")
    notes.append("lengths and T values in m; ε = "
                 f"{eps_fraction:g} × the loop's perimeter; linear when the fit residual is ≤ "
                 f"{linear_threshold:g} of the output's range; sign judged where |α̇| > {rate_floor:g} max|α̇|")
    return _jsonable({
        "mechanism": model.name,
        "loops": loops,
        "notes": notes,
        "levels": level_info,
        "cycle_rank": rank,
        "declared_rank": declared_rank,
        "length_unit": "m",
        "settings": {"eps_fraction": eps_fraction, "linear_threshold": linear_threshold,
                     "rate_floor": rate_floor, "dt": step, "t_end": period},
    })


def _require_fully_driven(model: Model, file: str) -> None:
    free = model.mobility_after_drivers
    if free == 0:
        return
    raise ModelError(
        f"{file}: classify simulates one kinematic cycle, so every degree of freedom needs a driver; "
        f"{free} remain{'s' if free == 1 else ''} (mobility {model.mobility}, "
        f"{model.n_driver_rows} driver(s))" if free > 0 else
        f"{file}: the drivers over-constrain the mechanism (mobility {model.mobility}, "
        f"{model.n_driver_rows} driver(s))")


def _simulate(text: str, file: str, model: Model, lvls: list[_Level], period: float, step: float,
              overrides: tuple[Override, ...], notes: list[str]):
    """One kinematic cycle per level, all on the one model (parsed once) and one workspace: ([(label,
    point -> (N, 2) positions)], level info)."""
    cycles: list[tuple[str, dict[str, np.ndarray]]] = []
    level_info: dict[str, dict[str, Any]] = {}
    workspace = Workspace(model)
    for i, lv in enumerate(lvls):
        out = execute(RunRequest(text, file, i, lv.label, RunOptions(analysis="kinematic", t_end=period, dt=step),
                                 overrides=overrides, drivers=lv.settings), workspace=workspace,
                      keep_stopped=False)  # a stop stops the classification: part of a cycle is no cycle
        ds = out.record.datasets
        nsamp = len(ds["time"][0])
        level_info[lv.label] = {"drivers": dict(lv.values), "status": out.status, "samples": nsamp,
                                "t_end": period, "dt": step, "reference": lv.reference}
        if out.status != "ok":
            notes.append(f"level {lv.label}: the run stopped early ({out.status}: {out.message}); "
                         f"classified over its {nsamp} samples")
        if nsamp < 2:
            raise NumericalError(f"{file}: level {lv.label}: the cycle could not be simulated "
                                 f"({out.status}: {out.message})", status=out.status, details=out.details)
        cycles.append((lv.label, {p: np.asarray(ds[f"points/{p}/position"][0], dtype=float)
                                  for p in model.point_names}))
    return cycles, level_info


def classify_bare_fourbar(g: float, a: float, b: float, h: float, *,
                          eps_fraction: float = C.DEFAULT_EPS_FRACTION, eps: float | None = None,
                          linear_threshold: float = 0.02, rate_floor: float = 0.01, branch: int = 1,
                          name: str = "fourbar", n_samples: int = 3601) -> dict[str, Any]:
    """``classify --fourbar G,A,B,H``: a bare four-bar (g ground, a input, b output, h coupler).

    ``{"loops": [entry], "notes": [...]}`` with the entry of `classification.fourbar.classify_fourbar`
    (joints O, A, B, Q; ranges only when the input turns fully, under the level "cycle"). ε is
    ``eps`` when given, else ``eps_fraction`` × the perimeter. Bad lengths raise SpecError
    ("--fourbar") with the core's message.
    """
    try:
        vals = [float(x) for x in (g, a, b, h)]
        e = eps if eps is not None else float(eps_fraction) * sum(vals)
        entry = C.classify_fourbar(*vals, eps=e, name=name, branch=branch, n_samples=n_samples,
                                   rate_floor=rate_floor, linear_threshold=linear_threshold)
    except (TypeError, ValueError) as exc:
        raise SpecError("--fourbar", [("", str(exc))]) from None
    return _jsonable({"loops": [entry], "notes": [
        C.MULLER_NOTE,
        "letters: g ground O–Q, a input O–A, b output Q–B, h coupler A–B; α = θ₂ (O→A), β = θ₄ (Q→B), "
        "counter-clockwise from the ground line O→Q",
        f"ε = {e:g} (absolute length)",
    ]})
