"""tools/make_reproduction_report.py and tools/tradeoff_front.py: the report's table builders on
made-up check rows and metrics (nothing is run); tools/ defines no physics and no metric; the
report and the front reach the product through `import horseleg_cli as hl` alone; the front's
recipe is docs/fitting.md's, character for character."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest
from conftest import load_tool

ROOT = Path(__file__).resolve().parent.parent
TOOLS = ROOT / "tools"

rep = load_tool("make_reproduction_report")


def _row(name: str, got, passed: bool, *, margin=None, wanted="w", **extra) -> dict:
    return {"name": name, "got": got, "pass": passed, "margin": margin, "wanted": wanted, "r": 0.0, "unit": "",
            **extra}


def _checks() -> dict[str, dict[str, dict]]:
    """Two models' check rows: 'good' holds everything, 'bad' misses the duty factor and the trend."""
    good = {
        "duty@min": _row("duty@min", 0.18, True, margin=0.0282, wanted="0.1782 +/- 0.03"),
        "three_bar.beta@min": _row("three_bar.beta@min", "[93.8, 124.2]", True, margin=4.8, range=[93.8, 124.2]),
        "depth grows with L3": _row("depth grows with L3", 0.01, True, margin=0.01, values=[0.1, 0.11, 0.125]),
    }
    bad = {
        "duty@min": _row("duty@min", 0.07, False, margin=-0.0782, wanted="0.1782 +/- 0.03"),
        "three_bar.beta@min": _row("three_bar.beta@min", "[141.3, 167.5]", False, margin=-42.5, range=[141.3, 167.5]),
        "depth grows with L3": _row("depth grows with L3", -0.004, False, margin=-0.004, values=[0.107, 0.104, 0.1]),
    }
    return {"good": good, "bad": bad}


def test_check_rows_show_wanted_got_margin_and_pass_per_model():
    rows = _checks()
    lines = rep.render(["target", "wanted"], rep.check_rows(rows, ["duty@min", "three_bar.beta@min",
                                                                  "depth grows with L3"]), ["good", "bad"])
    assert lines[0] == "| target | wanted | `good` | `bad` |"
    assert lines[2] == "| duty@min | 0.1782 +/- 0.03 | 0.18 (+0.0282) · yes | 0.07 (-0.0782) · **no** |"
    assert lines[3] == "| three_bar.beta@min | w | 93.8–124.2 (+4.8) · yes | 141.3–167.5 (-42.5) · **no** |"
    assert lines[4] == ("| depth grows with L3 | w | 0.1, 0.11, 0.125 (+0.01) · yes "
                        "| 0.107, 0.104, 0.1 (-0.004) · **no** |")


def test_a_target_one_model_lacks_shows_a_dash_and_titles_label_the_rule():
    rows = _checks()
    del rows["bad"]["three_bar.beta@min"]
    table = rep.render(["target", "wanted"], rep.check_rows(rows, ["three_bar.beta@min"]), ["good", "bad"],
                       {"good": "`good`, 9.6 %", "bad": "`bad`, 2 %"})
    assert table[0] == "| target | wanted | `good`, 9.6 % | `bad`, 2 % |"
    assert table[2].endswith("| — |")


def test_misses_and_what_the_rule_changed():
    default = _checks()
    best = _checks()
    best["bad"]["duty@min"] = _row("duty@min", 0.17, True, margin=0.022)
    assert rep.misses(default) == {"good": [], "bad": ["duty@min", "three_bar.beta@min", "depth grows with L3"]}
    assert rep.changed_by_rule(default, best) == {"good": [], "bad": [("duty@min", False, True)]}
    lines = rep.rule_conclusions(default, best, {"good": 2.0, "bad": 2.0}, {"good": 2.0, "bad": 9.6})
    assert "- `good`, 2 % → 2 %: none." in lines
    assert "- `bad`, 2 % → 9.6 %: duty@min holds (at 2 % it fails)." in lines


def test_the_best_rule_is_the_least_sum_of_squared_residuals():
    names = ["duty@min", "duty@max"]
    grid = [1.0, 2.0, 3.0]
    r = {(1.0, "duty@min"): 3.0, (1.0, "duty@max"): 0.0, (2.0, "duty@min"): 1.0, (2.0, "duty@max"): -1.0,
         (3.0, "duty@min"): 0.0, (3.0, "duty@max"): -2.0}
    rows = {f"{n} at {p:g}%": {"r": r[(p, n)]} for p in grid for n in names}
    costs = rep.rule_costs(rows, names, grid)
    assert costs == {1.0: 9.0, 2.0: 2.0, 3.0: 4.0}
    assert rep.best_rule(costs) == 2.0
    assert rep.best_rule({1.0: 2.0, 2.0: 2.0}) == 1.0  # the smaller of equals


def test_rule_variants_set_every_metric_targets_stance_and_the_grid_names_each_rule():
    import horseleg_cli as hl

    t = hl.loads_targets("""schema_version: 1
targets:
  - {name: duty@min, metric: duty_factor, drivers: {L3: min}, value: 0.1782, tolerance: 0.03}
  - {name: duty@max, metric: duty_factor, drivers: {L3: max}, value: 0.3267, tolerance: 0.03,
     gait: {stance_direction: +x}}
  - {name: beta, loop: three_bar, angle: output, range: [94, 124], tolerance: 5}
  - {name: up, trend: depth_below_pivot, over: {L3: [min, max]}}
""")
    at = rep.rule_targets(t, 9.6).targets
    assert [g.get("gait") for g in at] == [{"ground_tolerance": "9.6%"},
                                           {"stance_direction": "+x", "ground_tolerance": "9.6%"}, None,
                                           {"ground_tolerance": "9.6%"}]
    grid = rep.grid_targets(t, ["duty@min", "duty@max"], [0.5, 2.0]).targets
    assert [g["name"] for g in grid] == ["duty@min at 0.5%", "duty@max at 0.5%", "duty@min at 2%", "duty@max at 2%"]
    assert grid[3]["gait"] == {"ground_tolerance": "2%"} and grid[3]["value"] == 0.3267


def test_metric_rows_per_level():
    metrics = {"good": {lv: {"step_height": 0.05, "drivers": {"crank": {"effort_peak": 0.25}}} for lv in rep.LEVELS},
               "bad": {"min": {"step_height": 0.04}}}
    rows = rep.metric_rows(metrics, [("step height", "step_height", "m", ".3f"),
                                     ("crank effort, peak", "drivers.crank.effort_peak", "N m", ".2f")])
    table = rep.render(["quantity", "L3"], rows, ["good", "bad"])
    assert "| step height (m) | min | 0.050 | 0.040 |" in table
    assert "| step height (m) | avg | 0.050 | — |" in table
    assert "| crank effort, peak (N m) | max | 0.25 | — |" in table


def test_figures_side_by_side():
    lines = rep.figure_rows({"good": "figures/g.png", "bad": "figures/b.png"}, ["good", "bad"], "Fig. 4")
    assert lines[0] == "| `good` | `bad` |"
    assert lines[2] == "| ![Fig. 4, good](figures/g.png) | ![Fig. 4, bad](figures/b.png) |"


# ------------------------------------------------------------------------------ what tools/ may hold
NUMERIC_MODULES = {"numpy", "scipy", "math", "cmath", "statistics", "decimal", "fractions"}
PHYSICS_NAMES = {"sin", "cos", "tan", "arcsin", "arccos", "arctan", "arctan2", "atan2", "hypot", "sqrt", "exp",
                 "log", "diff", "gradient", "trapz", "trapezoid", "interp", "linspace", "pi", "radians", "degrees"}


def _tool_sources() -> dict[str, ast.Module]:
    return {p.name: ast.parse(p.read_text(), str(p)) for p in sorted(TOOLS.glob("*.py"))}


def test_tools_define_no_physics():
    """No numeric library and no trigonometry, calculus or interpolation by name in tools/*.py:
    whatever a tool prints or draws is the product's (metrics, check, fit) or plain formatting."""
    problems = []
    for name, tree in _tool_sources().items():
        for node in ast.walk(tree):
            if isinstance(node, ast.Import | ast.ImportFrom):
                modules = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
                problems += [f"{name}:{node.lineno}: imports {m}" for m in modules
                             if m.split(".")[0] in NUMERIC_MODULES]
            if isinstance(node, ast.Attribute | ast.Name):
                word = node.attr if isinstance(node, ast.Attribute) else node.id
                if word in PHYSICS_NAMES:
                    problems.append(f"{name}:{node.lineno}: uses {word}")
    assert not problems, "\n".join(problems)


def test_the_check_could_fail():
    tree = ast.parse("import numpy as np\nx = np.hypot(1.0, 2.0)\n")
    words = {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)}
    assert words & PHYSICS_NAMES == {"hypot"}


@pytest.mark.parametrize("tool", ["make_reproduction_report.py", "tradeoff_front.py"])
def test_the_report_and_the_front_use_only_the_public_api(tool):
    """They import `horseleg_cli` and nothing under it, run no subprocess, load no sibling tool."""
    tree = ast.parse((TOOLS / tool).read_text())
    problems = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("horseleg_cli"):
            problems.append(f"{tool}:{node.lineno}: from {node.module} import ...")
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("horseleg_cli.") or a.name in ("subprocess", "importlib"):
                    problems.append(f"{tool}:{node.lineno}: import {a.name}")
                if a.name == "horseleg_cli" and a.asname != "hl":
                    problems.append(f"{tool}:{node.lineno}: import horseleg_cli as {a.asname}")
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "hl" \
                and node.attr.startswith("_") and not node.attr.endswith("__"):
            problems.append(f"{tool}:{node.lineno}: hl.{node.attr}")
    assert not problems, "\n".join(problems)


def test_the_front_runs_the_recipe_of_the_fitting_docs():
    doc = (ROOT / "docs" / "fitting.md").read_text()
    section = doc.split("## A trade-off front")[1].split("\n## ")[0]
    block = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    head, recipe = block.split("\n", 1)
    assert head == "import horseleg_cli as hl"
    tool = (TOOLS / "tradeoff_front.py").read_text()
    inside = tool.split("# --- recipe (docs/fitting.md, after its import line) ---\n")[1].split(
        "# --- end of recipe ---")[0]
    assert recipe.strip("\n") == inside.strip("\n")


def test_the_report_targets_apply_to_both_horse_models():
    """Planned (names, levels, metrics resolved) on both shipped files, without running anything."""
    import horseleg_cli as hl
    from horseleg_cli.check.evaluate import plan_check

    paper = hl.load_targets(ROOT / rep.PAPER_TARGETS).targets_only().replace(run=None)
    findings = hl.load_targets(ROOT / rep.FINDINGS_TARGETS)
    names = rep.section_names(paper, findings)
    assert len(names["table2"]) == 18 and len(names["types"]) == 5 and len(names["gait"]) == 6
    for mech in rep.DEFAULT_MECHANISMS:
        plan = plan_check((ROOT / mech).read_text(), mech, [paper.loaded, findings.loaded])
        assert len(plan.targets) == len(paper) + len(findings)
        assert {r.options.dt for r in plan.requests} == {None}  # no step of their own: the file's
