"""The `trajectory` figure (the paper's Fig. 6a and Fig. 2c): every run's end-effector path over
one crank cycle, overlaid. A foot's path has its stance, its lowest point and its depth below the
reference point marked; any other end effector's its straightest segment (`path_metrics`), the
stretch of the cycle the straightness metrics describe."""

from __future__ import annotations

import numpy as np

from horseleg_cli.figures import style
from horseleg_cli.figures.data import FigureData
from horseleg_cli.figures.mechanism import draw_ground_symbol


def applies(data: FigureData) -> str:
    """"" when the figure can be drawn, else why not."""
    return data.end_effector_lacks("position")


def figure(data: FigureData):
    ee = data.geometry.end_effector
    ref = data.geometry.reference_point
    runs = data.drawable()
    colors = style.run_colors(len(runs))
    fig, axes = style.new_figure(6.4, 5.2)
    ax = axes[0][0]
    all_xy = []
    ref_xy = None
    for run, c in zip(runs, colors, strict=True):
        w = run.window
        p = run.position(ee)[w]
        t = run.time[w]
        all_xy.append(p)
        m = run.metrics or {}
        text = run.label
        if m and data.foot:
            text += f": step {m['step_height']:.3f} m, duty {m['duty_factor']:.3f}"
        elif m:
            ratio = f", time ratio {m['time_ratio']:.3f}" if m.get("time_ratio") is not None else ""
            text += f": stroke {m['stroke']:.3f} m{ratio}"
        ax.plot(p[:, 0], p[:, 1], color=c, lw=1.5, label=text, zorder=3)
        if m and not data.foot:
            _straightest(ax, t, p, m, c)
        on = np.zeros(len(t), dtype=bool)
        for a, b in run.stance_spans():
            on |= (t >= a) & (t <= b)
        if on.any():
            q = np.where(on[:, None], p, np.nan)
            ax.plot(q[:, 0], q[:, 1], color=c, lw=4.5, alpha=0.4, solid_capstyle="butt", zorder=2)
        _direction_arrow(ax, p, c)
        if run.flat_path or not data.foot:
            continue  # the lowest point and the depth are a foot's; a path without height has none
        i = int(np.argmin(p[:, 1]))
        low = p[i]
        ax.plot(*low, marker="v", ms=8, mfc=c, mec="k", mew=0.8, ls="none", zorder=5)
        depth = m.get("depth_below_pivot")
        if depth is not None:
            y_ref = float(low[1]) + float(depth)
            ax.annotate("", xy=low, xytext=(low[0], y_ref),
                        arrowprops=dict(arrowstyle="<->", color=c, lw=1.0, shrinkA=0, shrinkB=0), zorder=4)
            ax.annotate(f"{depth:.3f} m", (low[0], 0.5 * (low[1] + y_ref)), xytext=(4, 0),
                        textcoords="offset points", color=c, fontsize=8, va="center", rotation=90, zorder=6)
            all_xy.append(np.array([[low[0], y_ref]]))
            if ref and ref_xy is None and run.has(f"points/{ref}/position"):
                rxy = run.position(ref)[-1]
                ax.axhline(y_ref, color="0.45", lw=0.8, ls="--", zorder=1)
                all_xy.append(rxy[None, :])
                ref_xy = rxy
    xy = np.concatenate(all_xy)
    size = float(np.max(xy.max(axis=0) - xy.min(axis=0)))
    if ref_xy is not None:
        draw_ground_symbol(ax, ref_xy, size, zorder=6)
        right = ref_xy[0] > 0.5 * (xy[:, 0].min() + xy[:, 0].max())
        ax.annotate(ref, ref_xy, xytext=(-8 if right else 8, 6), textcoords="offset points", fontsize=8,
                    ha="right" if right else "left")
    if ref_xy is not None:
        ax.plot([], [], color="0.45", lw=0.8, ls="--", label=f"y of the reference point {ref}: depth measured from it")
    if data.foot and not all(r.flat_path for r in runs):
        ax.plot([], [], marker="v", ms=8, mfc="white", mec="k", ls="none", label="lowest point")
    if not data.foot and any(r.metrics for r in runs):
        share = 100 * data.setup.straight_fraction
        ax.plot([], [], color="0.5", lw=5, alpha=0.35, label=f"straightest {share:g} % of the cycle: largest "
                "distance from its line over its length")
    if any(r.stance_spans() for r in runs):
        ax.plot([], [], color="0.5", lw=4.5, alpha=0.4, label="stance (" + data.rule.describe() + ")")
    ax.margins(0.08)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{data.name}: end-effector path of {ee}\n{runs[0].window_text}", fontsize=10)
    style.legend_outside(fig, ax, ncol=1)
    return fig


def _straightest(ax, t: np.ndarray, p: np.ndarray, m: dict, color) -> None:
    """The straightest segment of the path, thick and faint under it, with its numbers."""
    a, b = m["t_straight_start"], m["t_straight_end"]
    on = (t >= a) & (t <= b) if a < b else (t >= a) | (t <= b)  # a segment may wrap round the cycle
    if not on.any():
        return
    q = np.where(on[:, None], p, np.nan)
    ax.plot(q[:, 0], q[:, 1], color=color, lw=5, alpha=0.35, solid_capstyle="butt", zorder=2)
    mid = p[on][len(p[on]) // 2]
    ax.annotate(f"±{m['straightness'] * 1e3:.3g} mm over {m['straight_length']:.3g} m", mid, xytext=(6, -12),
                textcoords="offset points", color=color, fontsize=8, zorder=6)


def _direction_arrow(ax, p: np.ndarray, color) -> None:
    """An arrow head along the path where it moves fastest, pointing the way the toe travels."""
    if len(p) < 3:
        return
    step = np.hypot(*np.diff(p, axis=0).T)
    i = int(np.argmax(step))
    j = min(i + 1, len(p) - 1)
    ax.annotate("", xy=p[j], xytext=p[i], arrowprops=dict(arrowstyle="-|>", color=color, lw=0, mutation_scale=14),
                zorder=4)
