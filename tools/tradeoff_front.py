"""The trade-off between the paper's Table 2 and its gait figures, as a front of `horseleg fit` runs
with different weights (docs/reproduction.md shows the plot).

    .venv/bin/python tools/tradeoff_front.py            # refit every weight (~10 min on two cores), then plot
    .venv/bin/python tools/tradeoff_front.py --plot     # plot from the cache, docs/figures/reproduction/front/

Each point of the front is `horseleg fit mechanisms/horse_leg.yaml` with the Table-2-faithful
model's own targets file, every Table 2 target's weight set to one value w (the gait targets keep
theirs), started from the shipped file, its lower-leg stage searched by differential evolution
around that start (LOWER_SEARCH; seed 0, `--jobs 2`). Each fitted file is then scored, like both shipped models,
by `horseleg check --targets` with the same targets (their parameters dropped, so the leg-shaped
model, whose fields differ but whose five loops and metrics have the same names, is scored alike):

- x: the worst Table 2 range end, degrees off the paper (the 18 rows of the targets file);
- y: the gait residual, the root mean square of the depth and duty-factor residuals at the three
  L3 levels, each in units of its tolerance (10 % of a depth, 0.03 of a duty factor): 1 is "at the
  tolerance".

A geometry that gave both would sit near the origin; none does. Differential evolution with a small
budget does not find each weight's best design (a smaller weight can end with a worse gait), so
the plot joins only the points no other point beats on both axes.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
HORSELEG = Path(sys.executable).with_name("horseleg")
TARGETS = ROOT / "mechanisms" / "targets" / "horse_leg.targets.yaml"
CACHE = ROOT / "docs" / "figures" / "reproduction" / "front" / "tradeoff_front.json"
FIGURE = ROOT / "docs" / "figures" / "reproduction" / "front" / "tradeoff_front.png"
WEIGHTS = (0.0, 0.05, 0.25, 1.0, 4.0, 16.0)  # the shipped file's Table 2 weight is 4
MODELS = {"horse_leg.yaml (shipped, Table 2 first)": "mechanisms/horse_leg.yaml",
          "horse_leg_gait.yaml (shipped, leg-shaped)": "mechanisms/horse_leg_gait.yaml"}
GAIT = ("depth@", "duty@")
# the lower leg searched by differential evolution around the shipped design (a local polish alone
# stalls there: the design sits next to the edge where the tibia's parallelogram stops assembling)
LOWER_SEARCH = {"method": "global", "around": 0.03, "popsize": 8, "maxiter": 10, "polish_iterations": 10}


def horseleg(*args: str, ok=(0,)) -> str:
    res = subprocess.run([str(HORSELEG), *args], capture_output=True, text=True, cwd=ROOT)
    if res.returncode not in ok:
        raise SystemExit(f"horseleg {' '.join(args)} failed ({res.returncode}):\n{res.stderr}")
    return res.stdout


def score(mechanism: Path, scoring: Path, tolerance: dict[str, float]) -> dict:
    """The two axes of the front for one file, from `horseleg check --json`; `tolerance`: each
    Table 2 target's, by name (a loop target's r is its error over its tolerance)."""
    rows = json.loads(horseleg("check", str(mechanism), "--targets", str(scoring), "--json", ok=(0, 9)))["targets"]
    table2 = [abs(t["r"]) * tolerance[t["name"]] for t in rows if t["kind"] == "loop"]
    gait = [t["r"] for t in rows if t["name"].startswith(GAIT)]
    findings = [t for t in rows if t["kind"] == "metric" and not t["name"].startswith(GAIT)]
    return {"table2_worst_deg": max(table2), "gait_rms": math.sqrt(sum(r * r for r in gait) / len(gait)),
            "findings_held": sum(t["pass"] for t in findings), "findings": len(findings),
            "depths": [t["got"] for t in rows if t["name"].startswith("depth@")],
            "duty_factors": [t["got"] for t in rows if t["name"].startswith("duty@")]}


def run(tmp: Path) -> dict:
    spec = yaml.safe_load(TARGETS.read_text())
    scoring = tmp / "scoring.targets.yaml"
    scoring.write_text(yaml.safe_dump({"schema_version": 1, "run": spec["run"], "targets": spec["targets"]},
                                      sort_keys=False))
    tolerance = {t["name"]: float(t["tolerance"]) for t in spec["targets"] if "loop" in t}
    out = {"weights": {}, "models": {}}
    for label, path in MODELS.items():
        out["models"][label] = score(ROOT / path, scoring, tolerance)
    for w in WEIGHTS:
        stages = [dict(st, **LOWER_SEARCH) if st["name"] == "lower" else st for st in spec["stages"]]
        weighted = dict(spec, stages=stages,
                        targets=[dict(t, weight=w) if "loop" in t else t for t in spec["targets"]])
        targets = tmp / f"w{w}.targets.yaml"
        targets.write_text(yaml.safe_dump(weighted, sort_keys=False))
        fitted = tmp / f"w{w}.yaml"
        horseleg("fit", "mechanisms/horse_leg.yaml", "--targets", str(targets), "-o", str(fitted), "--jobs", "2",
                 "--json", ok=(0, 9))
        out["weights"][str(w)] = score(fitted, scoring, tolerance)
        print(f"Table 2 weight {w:g}: {out['weights'][str(w)]}", flush=True)
    return out


def plot(data: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.6), layout="constrained")
    ws = sorted(data["weights"], key=float)
    xs = [data["weights"][w]["table2_worst_deg"] for w in ws]
    ys = [data["weights"][w]["gait_rms"] for w in ws]
    ax.plot(xs, ys, "o", color="tab:blue", label="horseleg fit of horse_leg.yaml, Table 2 weight w")
    shipped = next(iter(data["models"].values()))  # the Table-2 model: the same topology as the fits
    pts = sorted({(x, y) for x, y in zip(xs, ys, strict=True)} | {(shipped["table2_worst_deg"], shipped["gait_rms"])})
    front = [pt for pt in pts if not any(q[0] <= pt[0] and q[1] <= pt[1] and q != pt for q in pts)]
    ax.plot(*zip(*front, strict=True), "-", color="tab:blue", lw=1, alpha=0.6,
            label="the front: no point better in both")
    groups: dict[tuple[float, float], list[str]] = {}  # fits that ended at the same design share a label
    for w, x, y in zip(ws, xs, ys, strict=True):
        groups.setdefault((round(x, 6), round(y, 6)), []).append(w)
    for i, ((x, y), group) in enumerate(sorted(groups.items())):
        held = data["weights"][group[0]]
        ax.annotate(f"w = {', '.join(f'{float(w):g}' for w in group)} ({held['findings_held']}/{held['findings']} "
                    "findings)", (x, y), textcoords="offset points", xytext=(6, 6 if i % 2 else -12), fontsize=8)
    for (label, m), marker, colour in zip(data["models"].items(), ("s", "D"), ("black", "tab:red"), strict=True):
        ax.plot([m["table2_worst_deg"]], [m["gait_rms"]], marker, color=colour, ms=8, linestyle="none",
                label=f"{label}: {m['findings_held']}/{m['findings']} findings")
    ax.axvline(5.0, color="0.6", lw=0.8, ls="--")
    ax.axhline(1.0, color="0.6", lw=0.8, ls="--")
    ax.set_xscale("log")
    ax.set_xlim(1.0, 400.0)
    ax.set_ylim(0.0, None)
    ax.text(5.0, 0.1, " Table 2 tolerance (5 deg)", fontsize=7, color="0.4", va="bottom")
    ax.text(1.05, 1.0, "gait at its tolerance", fontsize=7, color="0.4", va="bottom")
    ax.set_xlabel("worst Table 2 range end off the paper [deg]")
    ax.set_ylabel("gait residual: RMS of depth and duty-factor errors [tolerances]")
    ax.set_title("Table 2 against the gait figures: no geometry gives both")
    ax.legend(fontsize=7, loc="upper left")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)


def report_section(out_dir: Path) -> list[str]:
    """docs/reproduction.md's section on the trade-off, from the cached front (links relative to
    `out_dir`); nothing if the front has not been made."""
    if not CACHE.exists():
        return []
    data = json.loads(CACHE.read_text())
    rel = Path(os.path.relpath(FIGURE, out_dir)).as_posix()
    lines = ["## The trade-off: Table 2 against the gait figures", "",
             "No geometry of either topology gives Table 2 and the paper's depths and duty factors together. "
             "The front below is `horseleg fit` of `horse_leg.yaml` with its own targets file, every Table 2 "
             "target weighted w (the gait targets keep weight 1), the lower leg searched by differential "
             "evolution around the shipped design; every point, and both shipped models, scored by `horseleg "
             "check` with the same targets (`tools/tradeoff_front.py`, about 10 minutes; this report reads its "
             "cached result). x: the worst Table 2 range end off the paper; y: the root mean square of the six "
             "depth and duty-factor residuals, in tolerances (1 = at the tolerance).", "",
             f"![Table 2 against the gait figures]({rel})", "",
             "| fit or model | worst Table 2 end (deg) | gait RMS (tolerances) | depths min / avg / max (m) "
             "| duty factors min / avg / max | findings held |", "|---|---|---|---|---|---|"]

    def row(name: str, r: dict) -> str:
        return (f"| {name} | {r['table2_worst_deg']:.1f} | {r['gait_rms']:.2f} | "
                + " / ".join(f"{x:.3f}" for x in r["depths"]) + " | "
                + " / ".join(f"{x:.3f}" for x in r["duty_factors"]) + f" | {r['findings_held']} of {r['findings']} |")

    lines += [row(f"fit, Table 2 weight w = {float(w):g}", r)
              for w, r in sorted(data["weights"].items(), key=lambda kv: float(kv[0]))]
    lines += [row(name, r) for name, r in data["models"].items()]
    lines += ["", "The paper: depths 0.073 / 0.1924 / 0.281 m, duty factors 0.1782 / 0.227 / 0.3267, five findings.",
              ""]
    return lines


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--plot", action="store_true", help="only plot, from the cached JSON")
    args = ap.parse_args(argv)
    if not args.plot:
        with tempfile.TemporaryDirectory() as tmp:
            data = run(Path(tmp))
        CACHE.parent.mkdir(parents=True, exist_ok=True)
        CACHE.write_text(json.dumps(data, indent=1) + "\n")
    data = json.loads(CACHE.read_text())
    plot(data, FIGURE)
    print(f"wrote {FIGURE.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
