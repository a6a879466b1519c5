"""Metrics of a run, read from its datasets: what `summary`, `simulate --json` and `sweep` print.

Works on anything that can fetch a run's dataset by relative path (an in-memory record or an open
results file), so the same code serves runs just computed and runs read back. What a results file
holds is checked before it is used (numbers, of the run's length and shape), so a damaged or foreign
file is reported as such (ResultsFileError, exit 8). The metrics are defined in docs/metrics.md.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from horseleg_cli.analysis.gait import GroundRule, driver_metrics, gait_metrics
from horseleg_cli.errors import ResultsFileError

Fetch = Callable[[str], np.ndarray]
Has = Callable[[str], bool]


def parameters(attrs: dict[str, Any]) -> dict[str, Any]:
    return dict(attrs.get("parameters") or {})


def _checked(name: str, fetch: Fetch) -> Callable[..., np.ndarray]:
    """`fetch` that refuses what is not a numeric array of the expected shape."""

    def get(path: str, shape: tuple[int | None, ...]) -> np.ndarray:
        arr = np.asarray(fetch(path))
        if arr.dtype.kind not in "biuf":
            raise ResultsFileError(f"{name}: dataset {path!r} holds {arr.dtype} values, not numbers")
        if arr.ndim != len(shape) or any(w is not None and g != w for g, w in zip(arr.shape, shape, strict=True)):
            wanted = "(" + ", ".join("N" if w is None else str(w) for w in shape) + ("," * (len(shape) == 1)) + ")"
            raise ResultsFileError(f"{name}: dataset {path!r} has shape {arr.shape}, expected {wanted}")
        return arr.astype(float, copy=False)

    return get


def _number(name: str, attrs: dict[str, Any], key: str) -> float | None:
    value = attrs.get(key)
    if value is None:
        return None
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ResultsFileError(f"{name}: attribute {key!r} is {value!r}, not a number") from None


def run_metrics(
    attrs: dict[str, Any], fetch: Fetch, has: Has, rule: GroundRule, name: str
) -> tuple[dict | None, str]:
    """(metrics, note). Metrics are None, with the reason in `note`, when they cannot be taken. A run
    that stopped early (lock-up, branch jump, ...) gets none: its samples do not end at t_end.
    `name` says which run, for messages ("run '0000_L3=min'", with its file where it has one)."""
    status = attrs.get("status", "ok")
    if status != "ok":
        message = attrs.get("message") or ""
        return None, f"the run did not finish (status {status}){': ' + message if message else ''}"
    period = _number(name, attrs, "period")
    if period is None or not math.isfinite(period):
        return None, "no rotational driver: no crank period to take metrics over"
    get = _checked(name, fetch)
    time = get("time", (None,))
    n = len(time)
    try:
        return _metrics(attrs, get, has, rule, time, n, period)
    except ValueError as exc:  # what the gait rules refuse: non-finite values, time not increasing
        raise ResultsFileError(f"{name}: cannot take its metrics: {exc}") from None


def _metrics(attrs, get, has: Has, rule: GroundRule, time: np.ndarray, n: int, period: float):
    if len(time) < 3:
        return None, "the run holds too few samples"
    if time[-1] - time[0] < period - 0.5 * float(np.median(np.diff(time))):
        return None, (
            f"the run covers {time[-1] - time[0]:.4g} s, shorter than one crank period "
            f"T = {period:.4g} s; simulate with --t-end {period:.6g} or more"
        )
    metrics: dict[str, Any] = {}
    stance = None  # the end effector's stance intervals, for the drivers' effort by phase
    ee = str(attrs.get("end_effector") or "")
    if ee:
        ref = str(attrs.get("reference_point") or "")
        ref_y = None
        if ref and has(f"points/{ref}/position"):
            ref_y = float(get(f"points/{ref}/position", (n, 2))[-1, 1])
        g = gait_metrics(
            time,
            get(f"points/{ee}/position", (n, 2)),
            get(f"points/{ee}/velocity", (n, 2)),
            get(f"points/{ee}/acceleration", (n, 2)),
            period=period,
            rule=rule,
            reference_y=ref_y,
        )
        metrics.update(g.to_json())
        stance = g.stance
    drivers = {}
    for d in attrs.get("driver_names") or []:
        if has(f"drivers/{d}/effort"):
            drivers[d] = driver_metrics(
                time, get(f"drivers/{d}/effort", (n,)), get(f"drivers/{d}/power", (n,)), period=period,
                stance=stance,
            )
    if drivers:
        metrics["drivers"] = drivers
    if has("constraint_violation"):
        metrics["constraint_violation_max"] = float(np.max(get("constraint_violation", (n,))))
    return metrics, ""


def run_entry(name: str, attrs: dict[str, Any], fetch: Fetch, has: Has, rule: GroundRule) -> dict[str, Any]:
    """One run as `summary --json` / `sweep --json` print it; `note` says why metrics are missing."""
    metrics, note = run_metrics(attrs, fetch, has, rule, f"run {name!r}")
    entry = {
        "name": name,
        "mechanism": attrs.get("mechanism"),
        "status": attrs.get("status"),
        "analysis": attrs.get("analysis"),
        "samples": attrs.get("samples"),
        "parameters": parameters(attrs),
        "metrics": metrics,
    }
    if note:
        entry["note"] = note
    return entry


def flat_metrics(metrics: dict | None) -> dict[str, float]:
    """One level of scalars for a sweep table: driver metrics become '<driver>.<key>'."""
    out: dict[str, float] = {}
    for k, v in (metrics or {}).items():
        if k == "drivers":
            for name, dm in v.items():
                out.update({f"{name}.{kk}": float(vv) for kk, vv in dm.items() if isinstance(vv, int | float)})
        elif isinstance(v, int | float) or v is None:
            out[k] = float("nan") if v is None else float(v)
    return out


def sweep_table(entries: list[dict]) -> dict[str, np.ndarray]:
    """The /sweep table of a sweep's runs (`run_entry` each, in run order): run, status, the
    parameters, then every scalar metric, one row per run (NaN, or "" for text, where a run has none)."""
    columns: dict[str, list] = {"run": [e["name"] for e in entries], "status": [e["status"] for e in entries]}
    param_keys = list(dict.fromkeys(k for e in entries for k in parameters({"parameters": e["parameters"]})))
    for k in param_keys:
        vals = [e["parameters"].get(k) for e in entries]
        columns[k] = vals if any(isinstance(v, str) for v in vals) else [np.nan if v is None else v for v in vals]
    flat = [flat_metrics(e["metrics"]) for e in entries]
    for k in dict.fromkeys(k for f in flat for k in f):
        columns[k] = [f.get(k, np.nan) for f in flat]
    return {k: np.asarray([("" if v is None else v) for v in col]) for k, col in columns.items()}
