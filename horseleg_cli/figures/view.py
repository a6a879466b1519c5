"""`horseleg view`: one self-contained interactive HTML page of a results file. The linkage drawn as
the `mechanism` figure draws it, its end-effector path over one crank cycle, a time slider with
play/pause, a slider over the runs of a sweep, and each point's name and coordinates on hover.

The page works offline: the data (positions at a few hundred instants of each run's metric window,
rounded to what a screen shows) is embedded as JSON in a ``<script type="application/json">``, the
drawing code is plain JavaScript building SVG with ``textContent`` (so no name from the file is ever
parsed as HTML), and a Content-Security-Policy allows only the page's own script and style (by their
sha256) and no request of any kind. Nothing is recomputed: positions, driver values and body angles
are the file's datasets, the geometry is `data.Geometry` of the stored mechanism, the window, labels,
stance and ground are `data.RunView`'s.
"""

from __future__ import annotations

import base64
import hashlib
import json
import math
import shlex
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from horseleg_cli import __version__
from horseleg_cli.figures.data import FigureData, RunView
from horseleg_cli.io.outputs import published

FRAMES = 360  # instants per crank cycle: smooth at 60 fps over a cycle of a few seconds
MAX_FRAMES = 2000
DECIMALS = 6  # coordinates in m to 1 µm, times in s to 1 µs: finer than a screen shows
TEMPLATE = "view_template.html"
DATA_MARK = "/*HORSELEG_DATA*/"


def _numbers(a: np.ndarray) -> list:
    """A flat list of rounded numbers, None where the value is not finite (JSON has no NaN)."""
    flat = np.round(np.asarray(a, dtype=float).ravel(), DECIMALS)
    out: list = flat.tolist()
    if not np.all(np.isfinite(flat)):
        out = [v if math.isfinite(v) else None for v in out]
    return out


def _run_record(data: FigureData, run: RunView, frames: int) -> dict[str, Any]:
    g = data.geometry
    idx = np.asarray(run.instants(frames))
    time = run.time
    w = run.window
    points = {p: _numbers(run.position(p)[idx]) for p in g.points if run.has(f"points/{p}/position")}
    angles = {b.name: _numbers(run.fetch(f"bodies/{b.name}/q")[idx, 2])
              for b in g.bodies if b.kind == "rigid" and len(b.points) == 1 and run.has(f"bodies/{b.name}/q")}
    drivers = [{"name": d, "unit": run.unit(f"drivers/{d}/value") or "",
                "values": _numbers(run.fetch(f"drivers/{d}/value")[idx])}
               for d in run.driver_names if run.has(f"drivers/{d}/value")]
    path: dict[str, Any] | None = None
    ee = g.end_effector
    if ee and ee in points:
        # the path runs through the instants and on to the window's last sample, so a cycle closes
        vertices = idx if idx[-1] == w.stop - 1 else np.append(idx, w.stop - 1)
        t = time[vertices]
        on = np.zeros(len(t), dtype=bool)
        for a, b in run.stance_spans():
            on |= (t >= a) & (t <= b)
        path = {"xy": _numbers(run.position(ee)[vertices]), "stance": on.astype(int).tolist()}
    ground = run.ground
    return {
        "name": run.name,
        "label": run.label,
        "status": run.status,
        "window": run.window_text,
        "period": run.period,
        "time": _numbers(time[idx]),
        "points": points,
        "angles": angles,
        "drivers": drivers,
        "path": path,
        "ground": None if ground is None else {"base": round(ground[0], DECIMALS),
                                               "threshold": round(ground[1], DECIMALS)},
    }


def _bounds(records: list[dict[str, Any]]) -> dict[str, Any]:
    """The box that holds every point of every run at every instant drawn, and its larger side."""
    xy = np.array([v if v is not None else np.nan for r in records for c in r["points"].values() for v in c],
                  dtype=float).reshape(-1, 2)
    xy = xy[np.all(np.isfinite(xy), axis=1)]
    if not len(xy):
        xy = np.zeros((1, 2))
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    return {"lo": lo.tolist(), "hi": hi.tolist(), "size": float(max(np.max(hi - lo), 1e-9))}


def mechanism_file(data: FigureData) -> str | None:
    """The name (not the path) of the mechanism file the results were made from, read from the
    file's `command` attribute: a page shows where its linkage came from, never a local path."""
    try:
        words = shlex.split(str(data.rf.attrs.get("command") or ""))
    except ValueError:
        return None
    found = [w for w in words if w.lower().endswith((".yaml", ".yml"))]
    return Path(found[0]).name if found else None


def page_data(data: FigureData, frames: int = FRAMES) -> dict[str, Any]:
    """Everything the page draws, as plain JSON-able values."""
    if not 2 <= frames <= MAX_FRAMES:
        raise ValueError(f"frames must be in [2, {MAX_FRAMES}] (got {frames})")
    g = data.geometry
    records = [_run_record(data, r, frames) for r in data.drawable()]
    return {
        "mechanism": data.name,
        "description": data.spec.description or "",
        "mechanism_file": mechanism_file(data),
        "results_file": Path(data.path).name,
        "software": f"horseleg {__version__}",
        "ground_text": data.ground_text,
        "geometry": {
            "bodies": [{"name": b.name, "kind": b.kind, "points": list(b.points)} for b in g.bodies],
            "pins": list(g.pins),
            "pivots": list(g.pivots or g.ground),
            "sliders": [{"point": s.point, "axis": list(s.axis), "grounded": s.grounded} for s in g.sliders],
            "actuators": [{"name": n, "p": p, "q": q} for n, p, q in g.actuators],
            "points": list(g.points),
            "end_effector": g.end_effector,
        },
        "bounds": _bounds(records),
        "runs": records,
    }


def _json_for_script(doc: dict[str, Any]) -> str:
    """JSON that cannot end its <script> element or open a comment in it, whatever the names hold."""
    text = json.dumps(doc, ensure_ascii=False, separators=(",", ":"), allow_nan=False)
    for ch, esc in (("<", "\\u003c"), (">", "\\u003e"), ("&", "\\u0026"), ("\u2028", "\\u2028"), ("\u2029", "\\u2029")):
        text = text.replace(ch, esc)
    return text


def _sha256(text: str) -> str:
    return "sha256-" + base64.b64encode(hashlib.sha256(text.encode("utf-8")).digest()).decode("ascii")


def _between(text: str, start: str, end: str) -> str:
    a = text.index(start) + len(start)
    return text[a:text.index(end, a)]


def page(doc: dict[str, Any]) -> str:
    """The page for `page_data`'s ``doc``, as one string."""
    template = resources.files("horseleg_cli.figures").joinpath(TEMPLATE).read_text(encoding="utf-8")
    # the policy names the page's own script and style by their hashes: nothing else runs or loads
    script = _between(template, "<script>", "</script>")
    style = _between(template, "<style>", "</style>")
    policy = (f"default-src 'none'; script-src '{_sha256(script)}'; style-src '{_sha256(style)}'; "
              "base-uri 'none'; form-action 'none'")
    return template.replace("HORSELEG_POLICY", policy, 1).replace(DATA_MARK, _json_for_script(doc), 1)


def html(data: FigureData, frames: int = FRAMES) -> str:
    """The page of a results file, as one string."""
    return page(page_data(data, frames))


def publish(text: str, path: str | Path, *, force: bool = False, inputs: list | tuple = ()) -> Path:
    """Write a page to ``path`` through a temporary name, never over one of ``inputs``, never over
    an existing file without ``force``."""
    with published(path, force, inputs=inputs) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def write(data: FigureData, path: str | Path, *, frames: int = FRAMES, force: bool = False,
          inputs: list | tuple = ()) -> Path:
    """Write the page of ``data`` to ``path`` (`publish`)."""
    return publish(html(data, frames), path, force=force, inputs=inputs)
