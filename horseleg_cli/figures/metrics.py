"""The `metrics` figure (the paper's Fig. 5): duty factor, step height, depth below the reference
point and toe speed against the swept parameter, one marker per run; for an end effector that is no
foot, its path metrics instead: stroke, path length, straightness and time ratio.

The metrics are `analysis.metrics.run_metrics` of each run under the file's one ground rule (the same
numbers `horseleg summary` prints). The x axis is the first parameter that varies across the file's
runs; when others vary too (a cartesian sweep), each of their combinations is a line of its own.
"""

from __future__ import annotations

from horseleg_cli.analysis.gait import walking_speed
from horseleg_cli.figures import style
from horseleg_cli.figures.data import FigureData, RunView

PANELS = (
    ("duty_factor", "duty factor (–)"),
    ("step_height", "step height (m)"),
    ("depth_below_pivot", "depth below {ref} (m)"),
)
SPEEDS = (("foot_speed_max", "max", "-"), ("foot_speed_min", "min", "--"))
PATH_PANELS = (
    ("stroke", "stroke (m)"),
    ("path_length", "path length (m)"),
    ("straightness", "straightness (m)"),
    ("time_ratio", "time ratio (–)"),
)


def _numeric(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def axis_parameter(data: FigureData) -> str | None:
    return next((k for k in data.swept if all(_numeric(r.parameters.get(k)) for r in data.all_runs)), None)


def applies(data: FigureData) -> str:
    if len(data.all_runs) < 2:
        return f"it needs a sweep, and the file holds one run ({data.all_runs[0].name})"
    if axis_parameter(data) is None:
        return "no numeric parameter varies across the file's runs"
    with_metrics = [r for r in data.runs if r.metrics]
    if len(with_metrics) < 2:
        notes = "; ".join(f"{r.name}: {r.note}" for r in data.runs if not r.metrics)
        return f"fewer than two of the selected runs have metrics ({notes})"
    return ""


def figure(data: FigureData):
    key = axis_parameter(data)
    others = [k for k in data.swept if k != key]
    runs = [r for r in data.runs if r.metrics]
    groups: dict[tuple, list[RunView]] = {}
    for r in runs:
        groups.setdefault(tuple(r.parameters.get(k) for k in others), []).append(r)
    colors = style.run_colors(len(groups))
    ref = data.geometry.reference_point or "the reference point"
    ee = data.geometry.end_effector or "end effector"
    fig, axes = style.new_figure(7.6, 6.0, 2, 2, sharex=True)
    panels = [*PANELS, ("speed", "speed (m/s)")] if data.foot else list(PATH_PANELS)
    for ax, (metric, ylabel) in zip(axes.ravel(), panels, strict=True):
        for (combo, members), c in zip(groups.items(), colors, strict=True):
            members = sorted(members, key=lambda r: float(r.parameters[key]))
            x = [float(r.parameters[key]) for r in members]
            name = ", ".join(f"{k} = {v}" for k, v in zip(others, combo, strict=True))
            if metric == "speed":
                suffix = f": {name}" if name else ""
                for mk, word, ls in SPEEDS:
                    ax.plot(x, [r.metrics[mk] for r in members], color=c, ls=ls, marker="o", ms=4,
                            label=f"{ee} speed, {word} over the cycle{suffix}")
                walk = [(a, walking_speed(r.metrics["stride_length"], r.metrics["duty_factor"], r.metrics["period"]))
                        for a, r in zip(x, members, strict=True)]
                walk = [(a, v) for a, v in walk if v is not None]
                if walk:
                    ax.plot(*zip(*walk, strict=True), color=c, ls=":", marker="s", ms=4,
                            label=f"walking speed stride / (duty · T){suffix}")
                continue
            y = [r.metrics.get(metric) for r in members]
            pts = [(a, b) for a, b in zip(x, y, strict=True) if b is not None]
            if not pts:
                continue
            ax.plot(*zip(*pts, strict=True), color=c, marker="o", ms=5, label=name or None)
            for r, (a, b) in zip(members, pts, strict=False):
                level = r.parameters.get(f"{key}_level")
                if level:
                    ax.annotate(level, (a, b), xytext=(0, 6), textcoords="offset points", ha="center",
                                fontsize=7, color="0.3")
        ax.set_ylabel(ylabel.format(ref=ref))
        ax.margins(x=0.08, y=0.15)
    for ax in axes[-1]:
        ax.set_xlabel(data.parameter_text(key))
    if data.foot:
        axes[1][1].legend(fontsize=7, loc="best")
    if others:
        style.legend_outside(fig, axes[0][0], ncol=min(len(groups), 3))
    if data.foot:
        fig.suptitle(f"{data.name}: gait metrics against {key}\nstance: {data.rule.describe()}", fontsize=10)
    else:
        share = 100 * data.setup.straight_fraction
        fig.suptitle(f"{data.name}: path metrics of {ee} against {key}\nstraightness over the straightest "
                     f"{share:g} % of the cycle; {ee} is no foot, so no gait metrics", fontsize=10)
    return fig
