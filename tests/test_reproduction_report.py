"""The side-by-side tables of tools/make_reproduction_report.py, on made-up data (nothing is run)."""

from __future__ import annotations

import math

from conftest import load_tool

rep = load_tool("make_reproduction_report")


def _metrics(duty: float, depth: float, *, rise=0.1, drop=0.1, rel=-0.2, swing=0.01, stance=-0.01) -> dict:
    return {
        "duty_factor": duty, "depth_below_pivot": depth, "step_height": 0.05, "stride_length": 0.2,
        "foot_speed_min": 0.01, "foot_speed_max": 0.2, "foot_acceleration_max": 0.5, "period": math.pi,
        "stance": [[1.0, 1.5]], "speed_rise_before_touchdown": rise, "speed_drop_after_touchdown": drop,
        "t_accel_max_rel_touchdown": rel,
        "drivers": {"crank": {"effort_peak": 0.3, "power_mean_positive": 0.1, "effort_mean_swing": swing,
                              "effort_mean_stance": stance}},
    }


def _loop(name: str, shift: float) -> dict:
    """A loop whose ranges are Table 2's moved by `shift` degrees at both ends."""
    ranges = {}
    for ang, per in rep.TABLE2[name].items():
        for lv, (lo, hi) in per.items():
            ranges.setdefault(lv, {})[f"{ang}_deg"] = [lo + shift, hi + shift]
    return {"name": name, "type": "crank-rocker", "label": "engineering",
            "transmission": {"linear": False, "linearity_index": 0.5, "k": 0.01}, "ranges": ranges}


def _model(mech: str, duty: dict, depth: dict, loops: list[dict], heights: list[float], **kw) -> dict:
    runs = {lv: {"metrics": _metrics(duty[lv], depth[lv], **kw)} for lv in rep.LEVELS}
    fine = [{"metrics": {"step_height": h, "depth_below_pivot": h}, "parameters": {"L3": 0.1 + 0.01 * i}}
            for i, h in enumerate(heights)]
    return {"mech": mech, "runs": runs, "classify": {"loops": loops}, "fine_runs": fine}


def _data() -> dict:
    # "good" sits on the paper's numbers and declares every loop; "bad" is off and lacks the foot loop
    good = _model("mechanisms/good.yaml", rep.PAPER_DUTY, rep.PAPER_DEPTH,
                  [_loop(n, 4.9) for n in rep.TABLE2], [0.1, 0.2, 0.3])
    bad = _model("mechanisms/bad.yaml", {lv: v + 0.1 for lv, v in rep.PAPER_DUTY.items()},
                 {lv: 2 * v for lv, v in rep.PAPER_DEPTH.items()},
                 [_loop(n, -5.1) for n in rep.TABLE2 if n != "foot"], [0.3, 0.2, 0.25],
                 rise=-0.1, rel=-1.5, swing=-0.01, stance=0.01)
    return {"good": good, "bad": bad}


def test_gait_table_has_paper_and_both_model_columns():
    data = _data()
    lines = rep.render(["quantity", "L3", "paper", "target"], rep.gait_rows(data), list(data))
    assert lines[0] == "| quantity | L3 | paper | target | `good` | `bad` |"
    assert len(lines) == 2 + 6
    duty_min = next(ln for ln in lines if ln.startswith("| duty factor | min"))
    assert "| 0.1782 |" in duty_min  # the paper's number
    cells = [c.strip() for c in duty_min.strip("|").split("|")]
    assert cells[4] == "0.1782 (+0.0000) · yes"
    assert cells[5] == "0.2782 (+0.1000) · **no**"
    depth_max = next(ln for ln in lines if ln.startswith("| depth below O2 (m) | max"))
    assert "0.2810" in depth_max and "+100.0%" in depth_max


def test_missing_loop_shows_a_dash_and_says_why():
    data = _data()
    rows, why = rep.table2_rows(data)
    foot = [r for r in rows if r.lead[0] == "foot"]
    assert len(foot) == 2  # the paper gives the foot loop at L3 = min only, alpha and beta
    assert all(r.cells["bad"] is rep.MISSING and r.cells["good"].text != "—" for r in foot)
    assert len(why) == 1 and "`bad`" in why[0] and "`foot`" in why[0] and "mechanisms/bad.yaml" in why[0]
    table = rep.render(["loop", "angle", "L3", "paper (deg)"], rows, list(data))
    assert any(ln.startswith("| foot | alpha | min | 107.4–169.7 |") and ln.endswith("| — |") for ln in table)
    three_bar_beta = next(r for r in rows if r.lead[:3] == ("three_bar", "beta", "min"))
    assert three_bar_beta.cells["good"].ok and not three_bar_beta.cells["bad"].ok  # 4.9° in, 5.1° out
    assert three_bar_beta.cells["bad"].text == "88.9–118.9 (-5.1 / -5.1)"


def test_findings_and_misses_per_model():
    data = _data()
    rows = rep.qualitative_rows(data)
    ok = {r.lead[0]: (r.cells["good"].ok, r.cells["bad"].ok) for r in rows}
    assert ok["toe speed rises before touchdown"] == (True, False)
    assert ok["toe speed drops after touchdown"] == (True, True)
    assert ok["acceleration peaks just before grounding"] == (True, False)  # -1.5 s lies beyond T/4
    assert ok["crank torque positive in swing, negative in stance"] == (True, False)
    assert ok["step height increases with L3"] == (True, False)
    sections = {"gait": rep.gait_rows(data), "Table 2 ranges": rep.table2_rows(data)[0], "findings": rows}
    assert rep.misses(sections, "good") == {}
    bad = rep.misses(sections, "bad")
    assert bad["gait"] == ["duty factor min", "duty factor avg", "duty factor max",
                           "depth below O2 (m) min", "depth below O2 (m) avg", "depth below O2 (m) max"]
    assert len(bad["Table 2 ranges"]) == 18  # every row of Table 2: 5.1° off, or the foot loop missing
    assert "foot alpha min" in bad["Table 2 ranges"]
    assert len(bad["findings"]) == 5


def test_figures_side_by_side():
    data = _data()
    for name, d in data.items():
        d["figs"] = {f: f"figures/reproduction/{name}/{f}.png" for f in rep.FIGURES}
    lines = rep.figure_rows(data, ["good", "bad"], "fig4_loops")
    assert lines[0] == "| `good` | `bad` |"
    assert "(figures/reproduction/good/fig4_loops.png)" in lines[2].split("|")[1]
    assert "(figures/reproduction/bad/fig4_loops.png)" in lines[2].split("|")[2]
