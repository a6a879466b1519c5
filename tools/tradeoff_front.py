"""Run the trade-off front of docs/fitting.md ("A trade-off front") and keep its result for
docs/reproduction.md: the recipe below, a cache of what it returned, and a figure of it.

    .venv/bin/python tools/tradeoff_front.py            # refit every weight (the cache says how long), then plot
    .venv/bin/python tools/tradeoff_front.py --plot     # plot from the cache, docs/figures/reproduction/front/

The recipe between the markers is docs/fitting.md's, character for character after its import line
(tests/test_reproduction_report.py compares them): the fits through `hl.fit`, each fitted file scored
by `hl.check`, the scores plain arithmetic on check's residuals. Differential evolution with a small
budget does not find each weight's best design (a smaller weight can end with a worse gait), so the
plot joins only the points no other point beats on both axes.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import horseleg_cli as hl

ROOT = Path(__file__).resolve().parent.parent
CACHE = ROOT / "docs" / "figures" / "reproduction" / "front" / "tradeoff_front.json"
FIGURE = ROOT / "docs" / "figures" / "reproduction" / "front" / "tradeoff_front.png"
os.chdir(ROOT)  # the recipe's paths are the repository's, as in docs/fitting.md

# --- recipe (docs/fitting.md, after its import line) ---
START = "mechanisms/horse_leg.yaml"
TARGETS = hl.load_targets("mechanisms/targets/horse_leg.targets.yaml")
SCORING = TARGETS.targets_only()  # the same targets, checkable on any model with the five loops
GAIT = [t["name"] for t in TARGETS.targets if t.get("metric") in ("depth_below_pivot", "duty_factor")]
# the lower leg searched by differential evolution around the shipped design (a local polish alone
# stalls there: the design sits next to the edge where the tibia's parallelogram stops turning)
LOWER_SEARCH = {"method": "global", "around": 0.03, "popsize": 8, "maxiter": 10, "polish_iterations": 10}


def weighted(w):
    """The fit's targets with every Table 2 target at weight w, the lower stage searched globally."""
    stages = [dict(st, **LOWER_SEARCH) if st["name"] == "lower" else st for st in TARGETS.data["stages"]]
    return TARGETS.map_targets(lambda t: {**t, "weight": w} if "loop" in t else t).replace(stages=stages)


def score(mechanism):
    """The front's two axes from check's residuals, in tolerances (1 is at the tolerance): the worst
    Table 2 range end, and the root mean square of the depth and duty-factor residuals."""
    rows = hl.check(mechanism, SCORING)["targets"]
    table2 = [abs(r["r"]) for r in rows if r["kind"] == "loop"]
    gait = [r for r in rows if r["name"] in GAIT]
    findings = [r for r in rows if r["kind"] == "metric" and r["name"] not in GAIT]
    return {"table2_worst": max(table2), "gait_rms": (sum(r["r"] ** 2 for r in gait) / len(gait)) ** 0.5,
            "findings_held": sum(r["pass"] for r in findings), "findings": len(findings),
            "depths": [r["got"] for r in gait if r["name"].startswith("depth")],
            "duty_factors": [r["got"] for r in gait if r["name"].startswith("duty")]}


def front(weights=(0.0, 0.05, 0.25, 1.0, 4.0, 16.0), jobs=2):
    """One fit per Table 2 weight, each scored; both shipped models scored alike."""
    fits = {w: score(hl.fit(START, weighted(w), seed=0, jobs=jobs).mechanism) for w in weights}
    models = {m: score(m) for m in ("mechanisms/horse_leg.yaml", "mechanisms/horse_leg_gait.yaml")}
    return fits, models
# --- end of recipe ---


LABELS = {"mechanisms/horse_leg.yaml": "horse_leg.yaml (shipped, Table 2 first)",
          "mechanisms/horse_leg_gait.yaml": "horse_leg_gait.yaml (shipped, leg-shaped)"}


def run() -> dict:
    load = os.getloadavg()[0]
    start = time.perf_counter()
    fits, models = front()
    minutes = (time.perf_counter() - start) / 60
    duration = (f"{minutes:.0f} minutes on the 2 cores of the development machine, load {load:.1f} at the "
                f"start and {os.getloadavg()[0]:.1f} at the end")
    return {"duration": duration, "weights": {str(w): s for w, s in fits.items()},
            "models": {LABELS[m]: s for m, s in models.items()}}


def plot(data: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.6), layout="constrained")
    ws = sorted(data["weights"], key=float)
    xs = [data["weights"][w]["table2_worst"] for w in ws]
    ys = [data["weights"][w]["gait_rms"] for w in ws]
    ax.plot(xs, ys, "o", color="tab:blue", label="hl.fit of horse_leg.yaml, Table 2 weight w")
    shipped = next(iter(data["models"].values()))  # the Table-2 model: the same topology as the fits
    pts = sorted({(x, y) for x, y in zip(xs, ys, strict=True)} | {(shipped["table2_worst"], shipped["gait_rms"])})
    front_pts = [pt for pt in pts if not any(q[0] <= pt[0] and q[1] <= pt[1] and q != pt for q in pts)]
    ax.plot(*zip(*front_pts, strict=True), "-", color="tab:blue", lw=1, alpha=0.6,
            label="the front: no point better in both")
    groups: dict[tuple[float, float], list[str]] = {}  # fits that ended at the same design share a label
    for w, x, y in zip(ws, xs, ys, strict=True):
        groups.setdefault((round(x, 6), round(y, 6)), []).append(w)
    for i, ((x, y), group) in enumerate(sorted(groups.items())):
        held = data["weights"][group[0]]
        ax.annotate(f"w = {', '.join(f'{float(w):g}' for w in group)} ({held['findings_held']}/{held['findings']} "
                    "findings)", (x, y), textcoords="offset points", xytext=(6, 6 if i % 2 else -12), fontsize=8)
    for (label, m), marker, colour in zip(data["models"].items(), ("s", "D"), ("black", "tab:red"), strict=True):
        ax.plot([m["table2_worst"]], [m["gait_rms"]], marker, color=colour, ms=8, linestyle="none",
                label=f"{label}: {m['findings_held']}/{m['findings']} findings")
    ax.axvline(1.0, color="0.6", lw=0.8, ls="--")
    ax.axhline(1.0, color="0.6", lw=0.8, ls="--")
    ax.set_xscale("log")
    ax.set_xlim(0.2, 80.0)
    ticks = [0.2, 0.5, 1, 2, 5, 10, 20, 50]
    ax.set_xticks(ticks, labels=[f"{t:g}" for t in ticks])
    ax.set_ylim(0.0, None)
    ax.text(1.0, 0.1, " Table 2 at its tolerance", fontsize=7, color="0.4", va="bottom")
    ax.text(0.21, 1.0, "gait at its tolerance", fontsize=7, color="0.4", va="bottom")
    ax.set_xlabel("worst Table 2 range end off the paper [its tolerances]")
    ax.set_ylabel("gait: RMS of the depth and duty-factor residuals [tolerances]")
    ax.set_title("Table 2 against the gait figures: no geometry gives both")
    ax.legend(fontsize=7, loc="upper left")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--plot", action="store_true", help="only plot, from the cached JSON")
    args = ap.parse_args(argv)
    if not args.plot:
        data = run()
        CACHE.parent.mkdir(parents=True, exist_ok=True)
        CACHE.write_text(json.dumps(data, indent=1) + "\n")
    plot(json.loads(CACHE.read_text()), FIGURE)
    print(f"wrote {FIGURE.relative_to(ROOT)}", file=sys.stderr)


if __name__ == "__main__":
    main()
