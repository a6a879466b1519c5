"""Generate docs/reproduction.md from the product's own runs of both shipped horse models, through
the Python API (`import horseleg_cli as hl`). Nobody types it.

    .venv/bin/python tools/make_reproduction_report.py [--output docs/reproduction.md]

Everything runs in this process, per model (the file's own settings: dt 1 ms, 4 s, inverse):

    runs = hl.sweep(MECH, drivers={"L3": ["min", "avg", "max"]}, analysis="inverse")
    run.metrics()                              # every metric the report prints
    run.metrics(ground_tolerance="N%")         # the duty factors under other stance rules
    hl.plot(sweep.h5, kind, output, runs=["L3=avg"], ground_tolerance=...)

and both models are checked against the paper as the targets files state it (its values, tolerances
and findings are written there once, not here):

    paper = hl.load_targets("mechanisms/targets/horse_leg.targets.yaml").targets_only().replace(run=None)
    hl.check([both models], [paper, "mechanisms/targets/horse_leg_findings.targets.yaml", duty targets per rule])
    hl.check(MECH, [the same targets under the model's best stance rule])

The report shows what check gives for each target (wanted, got, margin, pass); it computes no metric
and decides no pass. The best stance rule is the one whose three duty-factor targets cost least,
Σ r² over check's residuals (fit's cost on them). The trade-off front is read from the cache that
tools/tradeoff_front.py writes (the recipe of docs/fitting.md). The figures of all three runs are
the gallery's (`make figures`), linked, not drawn again.

The tables are built by the pure functions `*_rows` (a row: its leading cells and one `Cell` per
model), so tests/test_reproduction_report.py checks them on made-up data without running anything.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import shutil
import sys
import tempfile
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import NamedTuple

import horseleg_cli as hl

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_MECHANISMS = ("mechanisms/horse_leg.yaml", "mechanisms/horse_leg_gait.yaml")
PAPER_TARGETS = "mechanisms/targets/horse_leg.targets.yaml"  # Table 2, depths, duty factors, findings at avg
FINDINGS_TARGETS = "mechanisms/targets/horse_leg_findings.targets.yaml"  # trends over L3, the speed readings
FRONT_CACHE = "docs/figures/reproduction/front/tradeoff_front.json"
FRONT_FIGURE = "docs/figures/reproduction/front/tradeoff_front.png"
MODEL_DOCS = {  # model -> its doc (relative to docs/) and what it was built for, for the intro
    "horse_leg": ("horse_leg_model.md", "the reconstruction of Fig. 2c fitted to Table 2 first: its five loops' angle "
                  "ranges, at the price of a linkage that does not look like a leg"),
    "horse_leg_gait": ("horse_leg_gait.md", "the leg-shaped model on Jansen's core, fitted for the look of a hind "
                       "limb and its gait first, Table 2 last"),
}
LEVELS = ("min", "avg", "max")  # the L3 levels both files declare
GRID = tuple(k / 10 for k in range(5, 301))  # stance tolerances, % of the step height: 0.5 % to 30 %
# our figures of one run beside the paper's: file name, kind, what the paper calls it
FIGURES = {
    "fig6bc_kinematics": ("kinematics", "Fig. 6b, 6c: toe speed and acceleration, L3 = avg"),
    "fig6d_torque": ("torque", "Fig. 6d: driving torque and power, L3 = avg"),
}
# the gallery's figures of all three runs (make figures), linked: kind, what the paper calls it
GALLERY = {
    "mechanism": "Fig. 2c: the linkage",
    "loops": "Fig. 4: loop output against input angle",
    "metrics": "Fig. 5: gait metrics against L3",
    "trajectory": "Fig. 6a and 2c: toe paths",
}
# metrics the paper plots without a number: what, key, unit, format
OTHER = (
    ("step height", "step_height", "m", ".4f"),
    ("stride", "stride_length", "m", ".4f"),
    ("toe speed, minimum", "foot_speed_min", "m/s", ".4f"),
    ("toe speed, maximum", "foot_speed_max", "m/s", ".4f"),
    ("walking speed, stride / (duty factor · T)", "walking_speed", "m/s", ".4f"),
    ("toe acceleration, maximum", "foot_acceleration_max", "m/s²", ".3f"),
    ("crank effort, peak", "drivers.crank.effort_peak", "N m", ".4f"),
    ("crank power, mean of the positive part", "drivers.crank.power_mean_positive", "W", ".4f"),
)


class Cell(NamedTuple):
    """One model's entry in a row: what is shown, and whether it meets the paper (None: no target)."""

    text: str
    ok: bool | None = None


class Row(NamedTuple):
    lead: tuple[str, ...]  # the leading cells: the target or quantity, the paper's value, ...
    cells: dict[str, Cell]  # model -> its cell


MISSING = Cell("—", None)


def yes(ok: bool) -> str:
    return "yes" if ok else "**no**"


def render(headers: list[str], rows: list[Row], models: list[str], titles: Mapping[str, str] | None = None) -> list[str]:
    """A markdown table: the leading columns, then one column per model (`titles`: its header)."""
    titles = titles or {}
    out = ["| " + " | ".join([*headers, *(titles.get(m, f"`{m}`") for m in models)]) + " |",
           "|" + "---|" * (len(headers) + len(models))]
    for row in rows:
        cells = []
        for m in models:
            c = row.cells.get(m, MISSING)
            cells.append(c.text if c.ok is None else f"{c.text} · {yes(c.ok)}")
        out.append("| " + " | ".join([*row.lead, *cells]) + " |")
    return out


# ------------------------------------------------------------------------------ check's rows
def got_text(row: dict) -> str:
    """What check got, as the report shows it: a loop's range, a trend's values, a number."""
    if row.get("error"):
        return "not checked: " + str(row.get("got", "")).split(";")[0]
    if "range" in row:
        lo, hi = row["range"]
        return f"{lo:.1f}–{hi:.1f}"
    if "values" in row:
        return ", ".join(f"{v:.3g}" for v in row["values"])
    got = row.get("got")
    if not isinstance(got, int | float):
        return "—" if got is None else str(got)
    return f"{got:.4g}" + (f" {row['unit']}" if row.get("unit") else "")


def cell_of(row: dict | None) -> Cell:
    if row is None:
        return MISSING
    margin = row.get("margin")
    margin_text = "" if margin is None else f" ({margin:+.3g})"
    note = f" ({row['note']})" if row.get("got") is None and row.get("note") else ""  # why nothing was got
    return Cell(got_text(row) + margin_text + note, bool(row["pass"]))


def by_file(report: dict, files: Mapping[str, str]) -> dict[str, dict[str, dict]]:
    """check's rows per model, by target name (`files`: model -> the mechanism file checked)."""
    model_of = {f: m for m, f in files.items()}
    out: dict[str, dict[str, dict]] = {m: {} for m in files}
    for row in report["targets"]:
        out[model_of[row["file"]]][row["name"]] = row
    return out


def check_rows(rows: Mapping[str, Mapping[str, dict]], names: Iterable[str]) -> list[Row]:
    """One row per target name: the name, what it wants (the targets file's words), then what check
    got for each model, with its margin and pass."""
    out = []
    for name in names:
        first = next((r[name] for r in rows.values() if name in r), None)
        wanted = first["wanted"] if first is not None and not first.get("error") else "—"
        out.append(Row((name, wanted), {m: cell_of(r.get(name)) for m, r in rows.items()}))
    return out


def misses(rows: Mapping[str, Mapping[str, dict]]) -> dict[str, list[str]]:
    """Per model, the names of the targets it misses, in order."""
    return {m: [name for name, row in r.items() if not row["pass"]] for m, r in rows.items()}


def changed_by_rule(first: Mapping[str, Mapping[str, dict]],
                    second: Mapping[str, Mapping[str, dict]]) -> dict[str, list[tuple[str, bool, bool]]]:
    """Per model, the targets whose pass differs between two checks: (name, pass in the first,
    pass in the second)."""
    return {m: [(name, bool(row["pass"]), bool(second[m][name]["pass"])) for name, row in r.items()
                if name in second.get(m, {}) and bool(row["pass"]) != bool(second[m][name]["pass"])]
            for m, r in first.items()}


# ------------------------------------------------------------------------------ the stance rule
def rule_targets(targets: hl.Targets, percent: float) -> hl.Targets:
    """The same targets, every metric and trend under the stance rule y <= min y + percent % of the
    step height (a target's own stance direction kept)."""
    def at(t: dict) -> dict:
        if "metric" not in t and "trend" not in t:
            return t
        return {**t, "gait": {**(t.get("gait") or {}), "ground_tolerance": f"{percent:g}%"}}

    return targets.map_targets(at)


def grid_targets(paper: hl.Targets, duty: list[str], grid: Iterable[float]) -> hl.Targets:
    """The paper's duty-factor targets `duty`, once per stance rule of `grid`, named
    '<target> at <p>%': one check then reads every rule's duty factors off the same three runs."""
    chosen = [t for t in paper.targets if t["name"] in duty]
    at_each = [{**t, "name": f"{t['name']} at {p:g}%", "gait": {"ground_tolerance": f"{p:g}%"}}
               for p in grid for t in chosen]
    return paper.replace(targets=at_each)


def rule_costs(rows: Mapping[str, dict], duty: list[str], grid: Iterable[float]) -> dict[float, float]:
    """Per stance rule of `grid`, Σ r² of the duty-factor targets under it (fit's cost on them)."""
    return {p: sum(rows[f"{name} at {p:g}%"]["r"] ** 2 for name in duty) for p in grid}


def best_rule(costs: Mapping[float, float]) -> float:
    """The rule of least cost (the smaller tolerance of equals)."""
    return min(costs, key=lambda p: (costs[p], p))


def rule_rows(own: Mapping[str, float], best: Mapping[str, float], costs: Mapping[str, Mapping[float, float]],
              rows: Mapping[str, Mapping[str, dict]], duty: list[str]) -> list[Row]:
    """The duty factors at each file's own rule (`own`) and at each model's best rule, with the cost
    of each (p: % of the step height)."""
    out = []
    for label, pick in (("the file's own rule", own.__getitem__), ("the best rule", best.__getitem__)):
        cells = {}
        for m in rows:
            p = pick(m)
            duties = " / ".join(f"{rows[m][f'{n} at {p:g}%']['got']:.3f}" for n in duty)
            cells[m] = Cell(f"{p:g} %: {duties}, Σ r² = {costs[m][p]:.3g}")
        out.append(Row((label,), cells))
    return out


# ------------------------------------------------------------------------------ metrics' rows
def metric(metrics: Mapping, key: str):
    for part in key.split("."):
        metrics = metrics.get(part) if isinstance(metrics, Mapping) else None
    return metrics


def metric_rows(metrics: Mapping[str, Mapping[str, Mapping]], quantities=OTHER) -> list[Row]:
    """Metrics the paper plots without a number, per L3 level: ours, no target."""
    rows = []
    for what, key, unit, fmt in quantities:
        for lv in LEVELS:
            cells = {}
            for m, per in metrics.items():
                x = metric(per.get(lv, {}), key)
                cells[m] = MISSING if x is None else Cell(format(x, fmt))
            rows.append(Row((f"{what} ({unit})", lv), cells))
    return rows


def figure_rows(figs: Mapping[str, str], models: list[str], caption: str) -> list[str]:
    """One figure per model, next to each other (a one-row table with a column per model)."""
    return ["| " + " | ".join(f"`{m}`" for m in models) + " |", "|" + "---|" * len(models),
            "| " + " | ".join(f"![{caption}, {m}]({figs[m]})" for m in models) + " |"]


# ------------------------------------------------------------------------------ the runs
def rel(path: Path, start: Path) -> str:
    return Path(os.path.relpath(path, start)).as_posix()


def collect(mech_file: str, tmp: Path, figdir: Path) -> dict:
    """Everything the report shows for one model that is not a check: the sweep's metrics, at the
    file's rule and the duty factors over GRID, and the sweep saved for the figures."""
    mech = hl.load(ROOT / mech_file)
    runs = hl.sweep(mech, drivers={"L3": list(LEVELS)}, analysis="inverse")
    by_level = {r.parameters["L3_level"]: r for r in runs}
    metrics = {lv: r.metrics() for lv, r in by_level.items()}
    curves = {lv: [r.metrics(ground_tolerance=f"{p:g}%")["duty_factor"] for p in GRID] for lv, r in by_level.items()}
    sweep = runs.save(tmp / f"{mech.name}.h5")
    if figdir.exists():
        shutil.rmtree(figdir)  # no stale figure
    figdir.mkdir(parents=True)
    own = runs.rule.rule.percent  # the file's gait block, as a percentage of the step height
    if own is None or own not in GRID:
        raise SystemExit(f"{mech_file}: the report compares stance rules given as a percentage of the step "
                         f"height on its grid ({GRID[0]:g} % to {GRID[-1]:g} %); the file's is {runs.rule.describe()}")
    first = runs[0]
    settings = f"{first.analysis}, dt {first.attrs['dt']:g} s, t_end {first.attrs['t_end']:g} s"
    return {"mech": mech, "file": mech_file, "sweep": sweep, "metrics": metrics, "curves": curves, "own_rule": own,
            "settings": settings,
            "rule": runs.rule.describe(), "levels": mech.levels["L3"], "figdir": figdir}


def draw_figures(d: dict, best: float, doc_dir: Path) -> dict[str, dict[float, str]]:
    """Fig. 6 of the L3 = avg run at the file's own rule and at the model's best (stance is shaded)."""
    out: dict[str, dict[float, str]] = {}
    for name, (kind, _caption) in FIGURES.items():
        out[name] = {}
        for p in dict.fromkeys((d["own_rule"], best)):
            path = d["figdir"] / f"{name}_{p:g}pct.png"
            hl.plot(d["sweep"], kind, path, runs=["L3=avg"], ground_tolerance=f"{p:g}%", force=True)
            out[name][p] = rel(path, doc_dir)
    return out


def draw_rule_figure(data: Mapping[str, dict], paper_duty: Mapping[str, float], best: Mapping[str, float],
                     path: Path) -> None:
    """Duty factor against the stance tolerance, one panel per model, the paper's values marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {"min": "tab:blue", "avg": "tab:orange", "max": "tab:green"}
    fig, axes = plt.subplots(1, len(data), figsize=(5.2 * len(data), 4.2), sharey=True, layout="constrained")
    for ax, (m, d) in zip(axes if len(data) > 1 else [axes], data.items(), strict=True):
        for lv in LEVELS:
            ax.plot(GRID, d["curves"][lv], color=colours[lv], lw=1.6, label=f"L3 = {lv}")
            ax.axhline(paper_duty[lv], color=colours[lv], lw=0.9, ls="--")
        own = d["own_rule"]
        ax.axvline(own, color="0.4", lw=0.9, ls=":")
        ax.axvline(best[m], color="black", lw=0.9, ls="-.")
        ax.text(own, 0.02, f" {own:g} % (the file's rule)", transform=ax.get_xaxis_transform(), fontsize=7,
                va="bottom", color="0.3")
        ax.text(best[m], 0.92, f" {best[m]:g} % (best)", transform=ax.get_xaxis_transform(), fontsize=7,
                va="top")
        ax.set_xscale("log")
        ax.set_xticks([0.5, 1, 2, 5, 10, 20, 30], labels=["0.5", "1", "2", "5", "10", "20", "30"])
        ax.set_xlabel("stance: toe y <= min y + tolerance [% of the step height]")
        ax.set_title(m)
        ax.grid(True, which="major", lw=0.3, alpha=0.5)
    axes_list = list(axes) if len(data) > 1 else [axes]
    axes_list[0].set_ylabel("duty factor")
    axes_list[0].plot([], [], color="0.3", ls="--", lw=0.9, label="the paper (dashed, same colour)")
    axes_list[0].legend(fontsize=7, loc="upper left")
    fig.suptitle("Duty factor against the stance rule; the paper does not state its rule", fontsize=10)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)


# ------------------------------------------------------------------------------ the front
def front_section(cache: Path, figure: Path, doc_dir: Path) -> list[str]:
    """The trade-off front's section, from the cache tools/tradeoff_front.py writes (nothing if it
    has not been made)."""
    if not cache.exists():
        return []
    data = json.loads(cache.read_text())
    lines = ["## The trade-off: Table 2 against the gait figures", "",
             "No fit on this front, and neither shipped model, gives Table 2 and the paper's depths and duty "
             "factors together. "
             "The front is the recipe of [fitting.md](fitting.md#a-trade-off-front-table-2-against-the-gait): "
             "`hl.fit` of `horse_leg.yaml` with its own targets file, every Table 2 target weighted w (the "
             "gait targets keep weight 1), the lower leg searched by differential evolution around the shipped "
             "design; every fit and both shipped models scored by `hl.check` with the same targets at the "
             "targets file's settings (dt 10 ms) and the files' own stance rule "
             f"(`tools/tradeoff_front.py`, {data.get('duration', 'about 10 minutes')}; this report reads its "
             "cached result). x: the worst Table 2 residual, y: the root mean square of the six depth and "
             "duty-factor residuals, both in tolerances (1 = at the tolerance the targets file gives each). "
             "The duty factors here are under the files' own stance rule: a looser rule moves them (above), "
             "not the depths.", "",
             f"![Table 2 against the gait figures]({rel(figure, doc_dir)})", "",
             "| fit or model | worst Table 2 residual | gait RMS | depths min / avg / max (m) "
             "| duty factors min / avg / max | findings held |", "|---|---|---|---|---|---|"]

    def row(name: str, r: dict) -> str:
        return (f"| {name} | {r['table2_worst']:.2f} | {r['gait_rms']:.2f} | "
                + " / ".join(f"{x:.3f}" for x in r["depths"]) + " | "
                + " / ".join(f"{x:.3f}" for x in r["duty_factors"]) + f" | {r['findings_held']} of {r['findings']} |")

    lines += [row(f"fit, Table 2 weight w = {float(w):g}", r)
              for w, r in sorted(data["weights"].items(), key=lambda kv: float(kv[0]))]
    lines += [row(name, r) for name, r in data["models"].items()]
    return [*lines, ""]


# ------------------------------------------------------------------------------ the page
def build(data: dict[str, dict], checks: dict, *, now: str, version: str, doc_dir: Path) -> list[str]:
    """The report's lines. `checks`: the check rows per rule ("default", "best": model -> name ->
    row), the targets' names by section, each model's best rule and its costs, the figures."""
    models = list(data)
    default, best_rows = checks["default"], checks["best"]
    best, names = checks["best_rule"], checks["names"]
    files = {m: data[m]["file"] for m in models}
    own = {m: data[m]["own_rule"] for m in models}
    titles = {m: f"`{m}`, {best[m]:g} %" for m in models}
    own_titles = {m: f"`{m}`, {own[m]:g} %" for m in models}
    lines = [
        "# Reproduction of the paper's figures, both horse models",
        "",
        f"Generated by `tools/make_reproduction_report.py` (`make report`) on {now} with horseleg {version}, "
        "through the Python API, from runs of " + " and ".join(f"`{files[m]}`" for m in models)
        + ". Do not edit by hand: rerun the script.",
        "",
        "The repository ships two reconstructions of the paper's horse hind limb:",
        "",
    ]
    lines += [f"- **`{m}`** ([{MODEL_DOCS[m][0]}]({MODEL_DOCS[m][0]})): {MODEL_DOCS[m][1]}."
              for m in models if m in MODEL_DOCS]
    lines += [
        "",
        "The paper's values, tolerances and findings are not written in this report: they are targets, in "
        f"[`{PAPER_TARGETS}`](../{PAPER_TARGETS}) (Table 2, the depths, the duty factors and the findings at "
        f"L3 = avg; the file `horse_leg.yaml` is fitted to) and [`{FINDINGS_TARGETS}`](../{FINDINGS_TARGETS}) "
        "(Table 2's loop classes, the trends over L3 and the readings of the paper's speed; never fitted). "
        "Every row below is what "
        "`hl.check` reports for one target: what it wants, what the model gives with its margin (negative: "
        "outside), and whether it holds. The sweeps and checks run at each mechanism file's own settings "
        "(its `analysis` block: " + "; ".join(f"`{m}` {data[m]['settings']}" for m in models) + "; the targets "
        "files' coarser `run` block is dropped); metrics are taken over the last crank period, T = "
        + ", ".join(sorted({f"{data[m]['metrics'][lv]['period']:.4g} s" for m in models for lv in LEVELS})) + ".",
        "",
        "```python",
        "import horseleg_cli as hl",
        f"paper = hl.load_targets(\"{PAPER_TARGETS}\").targets_only().replace(run=None)",
        "hl.check([" + ", ".join(f'"{files[m]}"' for m in models) + f'], [paper, "{FINDINGS_TARGETS}"])',
        "```",
        "",
        "L3 levels: " + "; ".join(f"`{m}` " + ", ".join(f"{k} = {v:.4f} m" for k, v in data[m]["levels"].items())
                                  for m in models) + ".",
        "",
        "## The stance rule is ours, not the paper's",
        "",
        "The paper gives duty factors (" + ", ".join(f"{checks['paper_duty'][lv]:g}" for lv in LEVELS)
        + " at L3 = " + ", ".join(LEVELS) + ") without saying when the toe counts as on the "
        "ground. The mechanism files say it in their `gait` block: " + "; ".join(
            f"`{m}`: {data[m]['rule']}" for m in models) + ". That rule is our choice, and the duty factor "
        "depends on it strongly: below, each model's three duty factors against the tolerance of the rule "
        "(one sweep per model, `run.metrics(ground_tolerance=\"p%\")` at p from 0.5 % to 30 % in steps of "
        "0.1 %), the paper's three values dashed.",
        "",
        f"![duty factor against the stance tolerance]({checks['rule_figure']})",
        "",
        "**The best rule** of a model is the tolerance p whose three duty-factor targets of "
        f"`{Path(PAPER_TARGETS).name}` (" + "; ".join(checks["duty_wanted"]) + ") cost least under it: Σ r² "
        "over the three, r = (duty factor − paper) / tolerance as `hl.check` computes it (fit's cost on "
        "those targets), over the same grid. Per model, the duty factors (min / avg / max) and that cost:",
        "",
        *render(["rule"], rule_rows(own, best, checks["costs"], checks["grid_rows"], checks["duty"]), models),
        "",
        *rule_conclusions(default, best_rows, own, best),
        "",
        "## The linkage (Fig. 2c)",
        "",
        *figure_rows(checks["gallery"]["mechanism"], models, GALLERY["mechanism"]),
        "",
        "The figures of all three L3 levels are the gallery's (`make figures`, [figures/README.md]"
        "(figures/README.md)): the same sweep, drawn by `hl.plot`.",
        "",
        "## Gait figures (paper §IV-B, Fig. 5)",
        "",
        *figure_rows(checks["gallery"]["metrics"], models, GALLERY["metrics"]),
        "",
        *figure_rows(checks["gallery"]["trajectory"], models, GALLERY["trajectory"]),
        "",
        "At each file's own rule (its tolerance, % of the step height, in the header):",
        "",
        *render(["target", "wanted"], check_rows(default, names["gait"]), models, own_titles),
        "",
        "At each model's best rule (its tolerance in the header; the depths do not depend on it):",
        "",
        *render(["target", "wanted"], check_rows(best_rows, names["gait"]), models, titles),
        "",
        "**The paper's minimum velocity at the maximum L3.** The paper does not say which velocity, so "
        f"each reading is a target of its own (`{Path(FINDINGS_TARGETS).name}`):",
        "",
        *render(["target", "wanted"], check_rows(default, names["speed"]), models, own_titles),
        "",
        "The walking speed under each model's best rule:",
        "",
        *render(["target", "wanted"], check_rows(best_rows, [n for n in names["speed"] if "walking" in n]),
                models, titles),
        "",
        "Other metrics per level (the paper plots them without a number; `run.metrics()` at each file's own "
        "rule):",
        "",
        *render(["quantity", "L3"], metric_rows({m: data[m]["metrics"] for m in models}), models),
        "",
        "## Table 2: sub-loops",
        "",
        *figure_rows(checks["gallery"]["loops"], models, GALLERY["loops"]),
        "",
        "Angle ranges, in degrees: check's loop targets (the range of the declared input or output angle "
        "over the last crank period; the margin is the worse end's, inside the tolerance when "
        "positive). They do not depend on the stance rule.",
        "",
        *render(["target", "wanted"], check_rows(default, names["table2"]), models),
        "",
        "Each loop's type / label / transmission (check's `classify` targets: the loop classified as "
        "`horseleg classify` does, over the runs at every L3 level):",
        "",
        *render(["target", "wanted"], check_rows(default, names["types"]), models),
        "",
        "## Qualitative findings (L3 = avg, Fig. 6; the trends over 7 lengths)",
        "",
        "At each file's own rule (stance shaded in the figures):",
        "",
        *figure_rows({m: checks["figures"][m]["fig6bc_kinematics"][own[m]] for m in models}, models,
                     FIGURES["fig6bc_kinematics"][1]),
        "",
        *figure_rows({m: checks["figures"][m]["fig6d_torque"][own[m]] for m in models}, models,
                     FIGURES["fig6d_torque"][1]),
        "",
        *render(["target", "wanted"], check_rows(default, names["findings"]), models, own_titles),
        "",
        "At each model's best rule:",
        "",
        *figure_rows({m: checks["figures"][m]["fig6bc_kinematics"][best[m]] for m in models}, models,
                     FIGURES["fig6bc_kinematics"][1] + ", stance at the best rule"),
        "",
        *figure_rows({m: checks["figures"][m]["fig6d_torque"][best[m]] for m in models}, models,
                     FIGURES["fig6d_torque"][1] + ", stance at the best rule"),
        "",
        *render(["target", "wanted"], check_rows(best_rows, names["findings"]), models, titles),
        "",
    ]
    lines += checks["front"]
    lines += ["## Misses", ""]
    missed_default, missed_best = misses(default), misses(best_rows)
    for m in models:
        doc = MODEL_DOCS.get(m, (None,))[0]
        flat = missed_default[m]
        total = len(default[m])
        lines += [f"### `{m}`: {len(flat)} of {total} targets missed at the file's rule ({own[m]:g} %), "
                  f"{len(missed_best[m])} at its best ({best[m]:g} %)", ""]
        if flat:
            lines += [f"- at {own[m]:g} %: {'; '.join(flat)}"]
            lines += [f"- at {best[m]:g} %: {'; '.join(missed_best[m]) or 'none'}"]
            if doc:
                lines += ["", f"See [{doc}]({doc}) for why this model gives way where it does."]
        else:
            lines += ["None: every target is met."]
        lines.append("")
    return lines


def rule_conclusions(default, best_rows, own: Mapping[str, float], best: Mapping[str, float]) -> list[str]:
    """Which verdicts the stance rule decides: the targets whose pass differs between each file's
    own rule and the model's best."""
    changed = changed_by_rule(default, best_rows)
    lines = ["**What depends on the rule.** The duty factors, the walking speed and every finding measured "
             "from touchdown or by phase (the speed trend into and out of touchdown, the instant of the "
             "acceleration peak, the crank torque in stance and in swing) are taken under the stance rule; "
             "the depths, step heights, strides, speed and acceleration extremes, torque peaks and Table 2's "
             "angle ranges are not. Between the file's rule and the best rule these verdicts change:", ""]
    for m, rows in changed.items():
        head = f"- `{m}`, {own[m]:g} % → {best[m]:g} %: "
        if rows:
            lines.append(head + "; ".join(f"{name} {'holds' if b else 'fails'} (at {own[m]:g} % it "
                                          f"{'holds' if a else 'fails'})" for name, a, b in rows) + ".")
        else:
            lines.append(head + "none.")
    lines += ["", "Every other verdict below is the same under both rules."]
    return lines


# ------------------------------------------------------------------------------ main
def section_names(paper: hl.Targets, findings: hl.Targets) -> dict[str, list[str]]:
    """The target names of each table, in the targets files' order, by what they target."""
    t2 = [t["name"] for t in paper.targets if "loop" in t]
    gait = [t["name"] for t in paper.targets if t.get("metric") in ("depth_below_pivot", "duty_factor")]
    at_avg = [t["name"] for t in paper.targets if "metric" in t and t["name"] not in gait]
    types = [t["name"] for t in findings.targets if "classify" in t]
    trends = [t["name"] for t in findings.targets if "trend" in t]
    speed = [t["name"] for t in findings.targets if "metric" in t]
    return {"table2": t2, "types": types, "gait": gait, "findings": [*at_avg, *trends], "speed": speed}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--mechanism", action="append", help="a mechanism file (repeat; default: both horse models)")
    ap.add_argument("--output", default="docs/reproduction.md")
    args = ap.parse_args(argv)
    mechs = args.mechanism or list(DEFAULT_MECHANISMS)
    out = ROOT / args.output
    doc_dir = out.parent
    figroot = doc_dir / "figures" / out.stem
    paper = hl.load_targets(ROOT / PAPER_TARGETS).targets_only().replace(run=None)
    findings = hl.load_targets(ROOT / FINDINGS_TARGETS)
    names = section_names(paper, findings)
    duty = [t["name"] for t in paper.targets if t.get("metric") == "duty_factor"]
    paper_duty = {t["drivers"]["L3"]: t["value"] for t in paper.targets if t["name"] in duty}
    data = {}
    with tempfile.TemporaryDirectory() as tmp:
        for mech in mechs:
            model = Path(mech).stem
            print(f"{model}: sweep and metrics", file=sys.stderr, flush=True)
            data[model] = collect(mech, Path(tmp), figroot / model)
        files = {m: str(ROOT / d["file"]) for m, d in data.items()}
        print("check at the files' rule and the duty factors over the grid of rules", file=sys.stderr, flush=True)
        first = by_file(hl.check(list(files.values()), [paper, findings, grid_targets(paper, duty, GRID)]), files)
        grid_names = {f"{n} at {p:g}%" for p in GRID for n in duty}
        default = {m: {k: v for k, v in r.items() if k not in grid_names} for m, r in first.items()}
        costs = {m: rule_costs(r, duty, GRID) for m, r in first.items()}
        best = {m: best_rule(c) for m, c in costs.items()}
        best_rows = {}
        for m, f in files.items():
            print(f"{m}: check at its best rule, {best[m]:g} %", file=sys.stderr, flush=True)
            best_rows.update(by_file(hl.check(f, [rule_targets(paper, best[m]), rule_targets(findings, best[m])]),
                                     {m: f}))
        figures = {m: draw_figures(d, best[m], doc_dir) for m, d in data.items()}
    rule_figure = figroot / "stance_rule.png"
    draw_rule_figure(data, paper_duty, best, rule_figure)
    gallery = {kind: {m: f"figures/{m}/{kind}.png" for m in data} for kind in GALLERY}
    checks = {"default": default, "best": best_rows, "best_rule": best, "costs": costs, "grid_rows": first,
              "duty": duty, "names": names, "figures": figures, "gallery": gallery,
              "rule_figure": rel(rule_figure, doc_dir), "paper_duty": paper_duty,
              "duty_wanted": [default[next(iter(default))][n]["wanted"] for n in duty],
              "front": front_section(ROOT / FRONT_CACHE, ROOT / FRONT_FIGURE, doc_dir)}
    now = dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    lines = build(data, checks, now=now, version=hl.__version__, doc_dir=doc_dir)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines).rstrip("\n") + "\n")
    print(f"wrote {out.relative_to(ROOT)}; best rules " + ", ".join(f"{m} {p:g} %" for m, p in best.items()))


if __name__ == "__main__":
    main()
