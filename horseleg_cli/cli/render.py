"""What the commands print on stdout: the run table (`simulate`, `sweep`, `summary`), the loop
table (`classify`), the check report (`check`, `fit`), the fit report, and the `validate` and
`info` reports. Each takes what the API returned and prints it; nothing here computes.
"""

from __future__ import annotations

from rich import box
from rich.table import Table

from horseleg_cli.cli.console import err, fmt, out, shown

# ------------------------------------------------------------------------------ the run table
METRIC_ROWS = [
    ("duty_factor", "duty factor", 4),
    ("step_height", "step height m", 4),
    ("depth_below_pivot", "depth below pivot m", 4),
    ("stride_length", "stride m", 4),
    ("foot_speed_min", "foot speed min m/s", 4),
    ("foot_speed_max", "foot speed max m/s", 4),
    ("foot_acceleration_max", "foot accel max m/s^2", 4),
    ("ground_tolerance", "ground tolerance m", 3),
    ("constraint_violation_max", "constraint violation m", 2),
]
GAIT_KEYS = {"duty_factor", "step_height", "stride_length"}
RUNS_AS_COLUMNS = 6  # up to this many runs side by side (the paper's layout); more, one row per run
SHORT_LABEL = 14  # run labels up to this long head their column; longer ones become #N with a legend


def _run_number(entry: dict) -> str:
    head = entry["name"].split("_", 1)[0]
    return f"#{int(head)}" if head.isdigit() else entry["name"]


def print_run_table(entries: list[dict], title: str, rule_text: str | None = None) -> None:
    """The runs' status and metrics on stdout. One run is headed by its mechanism's name; several
    by their labels when those are short (`L3=min`), else by their run numbers with a legend of what
    each run is, so a column never has to be cut to fit (a pipe gets 120 columns). Up to
    RUNS_AS_COLUMNS runs stand side by side, metrics as rows; more runs get one row each."""
    if not entries:  # a sweep stopped before its first run, or a file damaged past its runs
        out.print(shown(title))
        out.print("no runs")
        return
    rows: list[tuple[str, list[str]]] = [("status", [str(e["status"]) for e in entries])]
    for key, head, digits in METRIC_ROWS:
        values = [(e.get("metrics") or {}).get(key) for e in entries]
        if any(v is not None for v in values):
            rows.append((head, [fmt(v, digits) for v in values]))
    drivers = sorted({d for e in entries for d in ((e.get("metrics") or {}).get("drivers") or {})})
    for d in drivers:
        for key, head in (("effort_peak", "|effort| max"), ("power_mean_positive", "mean P+ W")):
            values = [(((e.get("metrics") or {}).get("drivers") or {}).get(d) or {}).get(key) for e in entries]
            rows.append((f"{d} {head}", [fmt(v) for v in values]))
    single = len(entries) == 1
    labels = [e["name"].split("_", 1)[-1] for e in entries]
    short = len(set(labels)) == len(labels) and max(map(len, labels)) <= SHORT_LABEL
    if single:
        heads = [str(entries[0].get("mechanism") or labels[0])]
    else:
        heads = labels if short else [_run_number(e) for e in entries]
    table = Table()
    if len(entries) <= RUNS_AS_COLUMNS:
        table.add_column("metric")
        for h in heads:
            table.add_column(shown(h), justify="right")
        for head, values in rows:
            table.add_row(head, *values)
    else:
        table.add_column("run")
        for head, _ in rows:
            table.add_column(head, justify="right" if head != "status" else "left")
        for i, h in enumerate(heads):
            table.add_row(shown(h), *[values[i] for _, values in rows])
    out.print(shown(title))  # above the table, not as its title: a narrow table would fold it
    out.print(table)
    if not single and not short:
        for e, h in zip(entries, heads, strict=True):
            out.print(f"  {shown(h)} = {shown(e['name'])}")
    with_gait = any(GAIT_KEYS & set(e.get("metrics") or {}) for e in entries)
    if rule_text and with_gait:
        out.print(f"stance: {shown(rule_text)}; metrics over the last crank period, see docs/metrics.md")
    elif not with_gait and not any(e.get("note") for e in entries):
        out.print("no gait metrics: the file names no end_effector (the foot point whose path they describe)")
    for e in entries:
        if e.get("note"):
            out.print(f"  {shown(e['name'])}: {shown(e['note'])}")


# ----------------------------------------------------------------------------- the loop table
def _range_text(r) -> str:
    if not r:
        return "-"
    lo, hi = r
    return f"{lo:.1f} to {hi:.1f}" if lo < 0 else f"{lo:.1f}-{hi:.1f}"


def print_loop_table(result: dict, title: str) -> None:
    """One row per loop and level, as in the paper's Table 2 (transposed to fit a terminal)."""
    table = Table(title=title, title_justify="left", box=box.SIMPLE_HEAD, pad_edge=False)
    for head, justify in (
        ("loop", "left"),
        ("level", "left"),
        ("alpha deg", "right"),
        ("beta deg", "right"),
        ("transm.", "left"),
        ("k", "right"),
        ("type", "left"),
        ("label", "left"),
    ):
        table.add_column(head, justify=justify, no_wrap=True)
    for lp in result["loops"]:
        tr = lp.get("transmission") or {}
        ranges = [(lv, r) for lv, r in (lp.get("ranges") or {}).items() if r] or [("-", {})]
        for i, (lv, r) in enumerate(ranges):
            first = i == 0
            table.add_row(
                shown(lp["name"]) if first else "",
                shown(lv),
                _range_text(r.get("alpha_deg")),
                _range_text(r.get("beta_deg")),
                ("linear" if tr.get("linear") else "non-lin.") if first and tr else "",
                fmt(tr.get("k"), 3) if first else "",
                shown(lp.get("type") or "-") if first else "",
                shown(lp.get("label") or "-") if first else "",
            )
    out.print(table)
    for lp in result["loops"]:
        g = (lp.get("grashof") or {}).get("class")
        extra = f", Grashof {g}, Muller-style code {lp.get('muller_code')}" if g else ""
        mu = lp.get("transmission_angle_deg")
        mu_text = f", transmission angle {_range_text(mu)} deg" if mu else ""
        sign = (lp.get("transmission") or {}).get("sign")
        out.print(
            f"  {shown(lp['name'])}: {shown('-'.join(lp['joints']))}"
            f"{', sign ' + sign if sign else ''}{shown(extra)}{mu_text}"
        )
    for note in result.get("notes") or []:
        out.print(f"  {shown(note)}")


# ---------------------------------------------------------------------------- the check report
def print_report(reports) -> None:
    """Per file its targets: target, wanted, got, margin, pass; then the verdict."""
    for r in reports:
        if r.skipped:
            out.print(f"{shown(r.file)}: not checked: {shown(r.skipped)}")
            continue
        title = r.file + (f"  (targets: {', '.join(r.sources)})" if r.sources and r.sources != [r.file] else "")
        table = Table(title=shown(title), title_justify="left", box=box.SIMPLE_HEAD, pad_edge=False)
        for head, justify in (("target", "left"), ("wanted", "left"), ("got", "right"), ("margin", "right"),
                              ("pass", "left")):
            table.add_column(head, justify=justify, overflow="fold")
        for e in r.evaluations:
            verdict = "[green]pass[/]" if e.passed else "[yellow]skipped[/]" if e.skipped else "[bold red]FAIL[/]"
            table.add_row(shown(e.name), shown(e.wanted), shown(e.got_text), e.margin_text, verdict)
        out.print(table)
        for e in r.evaluations:
            if not e.passed and e.note and not e.error and not e.skipped:
                out.print(f"  {shown(e.name)}: {shown(e.note)}  ({shown(e.location)})")
        if r.error is not None:
            first = r.error.details[0] if r.error.details else r.error.message
            more = f" (and {len(r.error.details) - 1} more, on stderr)" if len(r.error.details) > 1 else ""
            out.print(f"  [bold red]cannot check {shown(r.file)}:[/] {shown(first)}{more}")
    n = sum(len(r.evaluations) for r in reports)
    unevaluated = sum(bool(e.skipped) for r in reports for e in r.evaluations)
    failed = sum(not e.passed and not e.skipped for r in reports for e in r.evaluations)
    bad = [r.file for r in reports if r.error is not None]
    left_out = sum(bool(r.skipped) for r in reports)
    if any(r.stopped for r in reports):
        head = "[bold red]STOPPED[/]"
    else:
        head = "[bold green]passed[/]" if not failed else "[bold red]FAILED[/]"
    tail = f"; {len(bad)} file(s) could not be checked" if bad else ""
    tail += f"; {unevaluated} not evaluated (the check was stopped)" if unevaluated else ""
    tail += f"; {left_out} file(s) without targets skipped" if left_out else ""
    out.print(f"{head}: {n - failed - unevaluated} of {n} targets hold in {len(reports) - left_out} file(s){tail}")


# ------------------------------------------------------------------------------ the fit report
def print_fit(fr) -> None:
    """A fit (api.workflows.FitResult): the fitted parameters, the targets on the fitted file (as
    `check` prints them), the constraints and the stages."""
    from horseleg_cli.check.evaluate import FileReport

    plan, outcome, output = fr.plan, fr.outcome, fr.output
    table = Table(title=f"{output}: fitted parameters", title_justify="left", box=box.SIMPLE_HEAD, pad_edge=False)
    for head, justify in (("parameter", "left"), ("start", "right"), ("fitted", "right"), ("bounds", "left")):
        table.add_column(head, justify=justify)
    bounds = {p.path: f"[{p.low:g}, {p.high:g}]" for p in plan.free}
    bounds.update({t.path: f"= {t.scale:g} x {plan.free[t.source].path} + {t.offset:g}" for t in plan.tied})
    for path, value in outcome.values.items():
        table.add_row(shown(path), fmt(outcome.start[path], 8), fmt(value, 10), shown(bounds[path]))
    out.print(table)
    print_report([FileReport(str(output), fr.targets, None, [plan.source.file], 0)])
    ctable = Table(title="constraints", title_justify="left", box=box.SIMPLE_HEAD, pad_edge=False)
    for head in ("constraint", "wanted", "got", "pass"):
        ctable.add_column(head, overflow="fold")
    for c in fr.constraints:
        got = fmt(c["got"], 4) if isinstance(c["got"], float) else str(c["got"])
        ctable.add_row(shown(c["name"]), shown(c["wanted"]), shown(got),
                       "[green]pass[/]" if c["pass"] else "[bold red]FAIL[/]")
    out.print(ctable)
    for s in outcome.stages:
        costs = f"cost {fmt(s.cost_start, 4)} -> {fmt(s.cost, 4)}"
        extra = f", {s.generations} generations" if s.method == "global" else ""
        polished = ", polished" if s.polished else ""
        note = f"; {s.note}" if s.note else ""
        out.print(f"{shown(s.name)} ({s.method}{extra}{polished}): {costs}, {s.evaluations} evaluations in "
                  f"{s.seconds:.1f} s{shown(note)}")
    out.print(f"cost {fr.cost:.6g}; {outcome.evaluations} evaluations, {outcome.evaluations_per_second:.3g} per "
              f"second; wrote {shown(str(output))}")


# --------------------------------------------------------------------------- validate and info
def print_validation(report: dict) -> None:
    """`validate`'s verdict, mobility and rank, the cycle, and its warnings (on stderr)."""
    from horseleg_cli.simulation.cycle_check import levels_label

    cycles = report["cycle"]
    stopped = [c for c in cycles or [] if c["status"] != "ok"]
    n, joints = report["bodies"], report["joints"]
    pins, sliders = report["pairwise_pins"], report["translational_joints"]
    verdict = "[bold red]not valid[/]" if stopped else "[bold green]valid[/]"
    out.print(f"{verdict} {shown(report['file'])}: {n} moving bodies, {joints} joints ({pins} pairwise pins, "
              f"{sliders} sliders), {len(report['drivers'])} driver(s)")
    out.print(
        f"  mobility by Eq. (1): 3 x {n} - {3 * n - report['mobility']} = {report['mobility']}; "
        f"after drivers: {report['mobility_after_drivers']}; rank of Phi_q at the assembled pose: "
        f"{report['rank']} of {report['constraint_rows']} rows"
    )
    shift = report.get("reference_shift")
    if shift:
        out.print(f"  reference pose: assembled within {shift['m']:.2g} m and {shift['rad']:.2g} rad of the drawn "
                  "coordinates")
    if cycles is None:
        out.print("  cycle: not checked (--pose-only)")
    elif not cycles:
        out.print("  cycle: not checked (not fully driven: only a dynamic run moves it)")
    else:
        done = [c for c in cycles if c["status"] == "ok"]
        out.print(f"  cycle: {len(done)} of {len(cycles)} driver setting(s) complete a whole cycle "
                  f"({', '.join(levels_label(c['levels']) for c in cycles)})")
    for p in report["warnings"]:
        err.print(f"  [yellow]warning:[/] {shown(p)}")


def print_info(data: dict, all_datasets: bool = False) -> None:
    """A results file's attributes, and per run its status, samples, parameters and datasets."""
    from horseleg_cli.api.results import short_last_step

    a, runs = data["attrs"], data["runs"]
    out.print(
        f"[bold]{shown(data['file'])}[/]: {shown(a.get('format'))} v{shown(a.get('format_version'))}, "
        f"horseleg {shown(a.get('software_version'))}, created {shown(a.get('created'))}"
    )
    out.print(f"  command: {shown(a.get('command'))}")
    for r in runs:
        at = r["attrs"]
        out.print(
            f"[bold]{shown(r['name'])}[/]: {shown(at.get('analysis'))}, status {shown(at.get('status'))}, "
            f"{shown(at.get('samples'))} samples, dt {shown(at.get('dt'))} s, t_end {shown(fmt(at.get('t_end')))} s"
        )
        if short_last_step(r["last_step"], at.get("dt")):
            out.print(
                f"  the last step is short: {fmt(r['last_step'], 6)} s (t_end is not a whole number of dt; "
                "the time grid always ends at t_end)"
            )
        params = at.get("parameters") or {}
        if params:
            out.print("  parameters: " + ", ".join(f"{shown(k)}={shown(fmt(v))}" for k, v in params.items()))
        if len(runs) == 1 or all_datasets:
            for d in r["datasets"]:
                out.print(f"    {shown(d['path']):<40} {str(tuple(d['shape'])):<14} {shown(d['unit'] or '')}")
        else:
            out.print(f"  {len(r['datasets'])} datasets")
    if data["sweep"]:
        out.print("  /sweep table present")
