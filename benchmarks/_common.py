"""Shared helpers for the benchmark scripts: timing with medians, machine info, synthetic models.

Not a test module: nothing here asserts a speed. The scripts print figures and ratios.
"""

from __future__ import annotations

import copy
import datetime as _dt
import os
import platform
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
MECH = ROOT / "mechanisms"
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


# ------------------------------------------------------------------------------------- timing
def per_call(fn: Callable[[], object], repeat: int = 7, min_time: float = 0.02, max_loops: int = 1_000_000) -> float:
    """Median over `repeat` rounds of the time per call of `fn` (s). Each round runs `fn` enough
    times (calibrated once) to last about `min_time`, so timer resolution and scheduler jitter
    average out inside a round, and the median across rounds drops the rounds another process
    stole. One untimed warm-up call first."""
    fn()
    loops = 1
    while loops < max_loops:
        t0 = time.perf_counter()
        for _ in range(loops):
            fn()
        dt = time.perf_counter() - t0
        if dt >= min_time:
            break
        loops = min(max_loops, max(loops * 2, int(loops * min_time / max(dt, 1e-9) * 1.2)))
    rounds = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(loops):
            fn()
        rounds.append((time.perf_counter() - t0) / loops)
    return statistics.median(rounds)


CLOCKS = {"wall": time.perf_counter, "cpu": time.process_time}


def interleaved(fns: dict[str, Callable[[], object]], repeat: int = 9, min_time: float = 0.01,
                clock: str = "wall") -> dict[str, float]:
    """Median time per call of each function, the functions measured round-robin: every round runs
    each one for about `min_time` (loop counts calibrated once, after a warm-up call), in an order
    rotated from round to round, so a burst of load from another process hits all of them alike
    and the ratios stay honest. clock="cpu" times the process CPU (right for single-threaded work
    on a shared machine: the time other processes hold the core is left out)."""
    now = CLOCKS[clock]
    loops = {}
    for key, fn in fns.items():
        fn()
        n = 1
        while True:
            t0 = time.perf_counter()
            for _ in range(n):
                fn()
            dt = time.perf_counter() - t0
            if dt >= min_time or n >= 1_000_000:
                break
            n = max(n * 2, int(n * min_time / max(dt, 1e-9) * 1.2))
        loops[key] = n
    samples: dict[str, list[float]] = {k: [] for k in fns}
    keys = list(fns)
    for rnd in range(repeat):
        order = keys[rnd % len(keys):] + keys[: rnd % len(keys)]
        for key in order:
            fn, n = fns[key], loops[key]
            t0 = now()
            for _ in range(n):
                fn()
            samples[key].append((now() - t0) / n)
    return {k: statistics.median(v) for k, v in samples.items()}


def median_wall(fn: Callable[[], object], repeat: int = 3) -> tuple[float, list[float]]:
    """Median and all samples of the wall time of `repeat` calls of a long-running `fn` (s)."""
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples), samples


def median_wall_cpu(fn: Callable[[], object], repeat: int = 3) -> tuple[float, float, list[float]]:
    """Median wall time, median process CPU time (s) and the wall samples of `repeat` calls. On a
    shared machine the CPU time leaves out the time other processes held the core, so it is the
    steadier figure for single-threaded work; the wall time is what a user waits."""
    wall, cpu = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return statistics.median(wall), statistics.median(cpu), wall


def run_once(cmd: list[str], cwd: Path | None = None, stdout: bool = False
             ) -> tuple[float, float, int, int, str | None]:
    """(wall s, CPU s of the child, its peak RSS bytes, exit code, its stdout when `stdout`, else
    None) of one run of `cmd` (stderr discarded). The CPU time and peak RSS come from wait4, so they
    are this child's own (with its own children: a fit's worker processes), not those of all
    children so far."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.PIPE if stdout else subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, text=True)
    out = proc.stdout.read() if stdout else None
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    return wall, usage.ru_utime + usage.ru_stime, usage.ru_maxrss * 1024, proc.returncode, out


def fmt_time(seconds: float) -> str:
    if seconds != seconds:  # nan
        return "-"
    if seconds < 1e-3:
        return f"{seconds * 1e6:.1f} us"
    if seconds < 1.0:
        return f"{seconds * 1e3:.2f} ms"
    return f"{seconds:.2f} s"


def table(headers: list[str], rows: list[list[object]], align: str | None = None) -> str:
    """A GitHub-markdown table (so the output can be pasted into the README as is)."""
    cells = [[str(c) for c in r] for r in rows]
    widths = [max(len(h), *(len(r[i]) for r in cells)) if cells else len(h) for i, h in enumerate(headers)]
    align = align or ("l" + "r" * (len(headers) - 1))

    def line(vals):
        out = []
        for v, w, a in zip(vals, widths, align, strict=True):
            out.append(v.ljust(w) if a == "l" else v.rjust(w))
        return "| " + " | ".join(out) + " |"

    sep = "|" + "|".join(("-" * (w + 1) + ":") if a == "r" else ("-" * (w + 2))
                         for w, a in zip(widths, align, strict=True)) + "|"
    return "\n".join([line(headers), sep, *(line(r) for r in cells)])


def machine_info() -> str:
    import numpy as np
    import scipy

    cpu = platform.processor() or "?"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        load = "?"
    return (f"{_dt.datetime.now().isoformat(timespec='minutes')} | {cpu} | {os.cpu_count()} cores | load avg {load} | "
            f"Python {platform.python_version()} | numpy {np.__version__} | scipy {scipy.__version__}")


# ------------------------------------------------------------------------------ synthetic models
def _suffix_leg(doc: dict, k: int, dx: float) -> dict:
    """Copy of a one-leg document with every name suffixed by `_k` and every point moved by dx."""
    s = f"_{k}"

    def pt(name: str) -> str:
        return name + s

    out: dict = {"points": {}, "ground": [], "bodies": {}, "joints": {}, "drivers": {}}
    for name, (x, y) in doc["points"].items():
        out["points"][pt(name)] = [x + dx, y]
    out["ground"] = [pt(p) for p in doc["ground"]]
    for name, body in doc["bodies"].items():
        b = copy.deepcopy(body)
        b["points"] = [pt(p) for p in b["points"]]
        if isinstance(b.get("com"), str):
            b["com"] = pt(b["com"])
        out["bodies"][name + s] = b
    for name, joint in doc["joints"].items():
        j = copy.deepcopy(joint)
        j["bodies"] = [b if b == "ground" else b + s for b in j["bodies"]]
        j["point"] = pt(j.get("point") or name)  # the point defaults to the joint's name: keep it
        out["joints"][name + s] = j
    for name, drv in doc["drivers"].items():
        d = copy.deepcopy(drv)
        for key in ("axle", "pin", "from", "to"):
            if isinstance(d.get(key), str):
                d[key] = pt(d[key])
        for key in ("body", "relative_to"):
            if isinstance(d.get(key), str) and d[key] != "ground":
                d[key] = d[key] + s
        out["drivers"][name + s] = d
    return out


def multi_leg_text(base: str, copies: int, spacing: float) -> str:
    """YAML text of `copies` independent copies of the mechanism file `base` (in mechanisms/), all
    joined to the one ground, each with its own crank driver; placed `spacing` apart along x."""
    doc = yaml.safe_load((MECH / base).read_text())
    merged: dict = {k: v for k, v in doc.items() if k not in ("points", "ground", "bodies", "joints", "drivers",
                                                               "loops", "end_effector", "reference_point", "gait",
                                                               "expect")}
    merged["name"] = f"{doc['name']}_x{copies}"
    for key in ("points", "bodies", "joints", "drivers"):
        merged[key] = {}
    merged["ground"] = []
    for k in range(copies):
        leg = _suffix_leg(doc, k, k * spacing)
        for key in ("points", "bodies", "joints", "drivers"):
            merged[key].update(leg[key])
        merged["ground"].extend(leg["ground"])
    if "end_effector" in doc:
        merged["end_effector"] = doc["end_effector"] + "_0"
    return yaml.safe_dump(merged, sort_keys=False)


def compile_text(text: str, file: str = "<bench>"):
    from horseleg_cli.model.compile import compile_model
    from horseleg_cli.spec.load import parse_spec

    return compile_model(parse_spec(text, file))
