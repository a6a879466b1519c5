"""The linkage drawn at an instant (bars, filled triangles, blocks, pins, ground pivots, distance
drivers, joint names), and the `mechanism` figure: several instants of one crank cycle overlaid,
light to dark, with the end-effector path and the ground line of the gait rule.

Every position is the `points/<p>/position` dataset of the run; which points make a body, which are
pins and which are fixed comes from the stored mechanism file (`data.Geometry`).
"""

from __future__ import annotations

import numpy as np
from matplotlib import colormaps
from matplotlib.patches import Polygon, Rectangle

from horseleg_cli.errors import UsageError
from horseleg_cli.figures import style
from horseleg_cli.figures.data import FigureData, Geometry, RunView

PATH_COLOR = "tab:orange"
ACTUATOR_COLOR = "tab:red"
GROUND_COLOR = "0.35"
MAX_PANELS = 4


# ------------------------------------------------------------------------------------ one pose
class Scene:
    """A run's positions over its window, and the sizes derived from the linkage's extent."""

    def __init__(self, data: FigureData, run: RunView):
        self.data, self.run, self.geometry = data, run, data.geometry
        names = [p for p in self.geometry.points if run.has(f"points/{p}/position")]
        self.positions = {p: run.position(p) for p in names}
        w = run.window
        xy = np.concatenate([v[w] for v in self.positions.values()]) if self.positions else np.zeros((1, 2))
        xy = xy[np.all(np.isfinite(xy), axis=1)]
        self.lo, self.hi = xy.min(axis=0), xy.max(axis=0)
        self.size = float(max(np.max(self.hi - self.lo), 1e-9))  # the linkage's extent, m
        self.centre = 0.5 * (self.lo + self.hi)

    def at(self, i: int) -> dict[str, np.ndarray]:
        return {p: v[i] for p, v in self.positions.items()}

    def body_angle(self, body: str, i: int) -> float:
        path = f"bodies/{body}/q"
        return float(self.run.fetch(path)[i, 2]) if self.run.has(path) else 0.0


def draw_ground_symbol(ax, xy, size: float, zorder: float = 1.8) -> None:
    """A fixed pivot: a small triangle standing on a hatched base."""
    x, y = float(xy[0]), float(xy[1])
    h = 0.045 * size
    ax.add_patch(Polygon([(x, y), (x - 0.65 * h, y - h), (x + 0.65 * h, y - h)], closed=True, fc="0.93",
                         ec=GROUND_COLOR, lw=1.1, zorder=zorder))
    ax.add_patch(Rectangle((x - h, y - 1.4 * h), 2 * h, 0.4 * h, fc="none", ec="none", hatch="//////",
                           zorder=zorder))
    ax.plot([x - h, x + h], [y - h, y - h], color=GROUND_COLOR, lw=1.3, zorder=zorder)


def draw_slider_rails(ax, scene: Scene) -> None:
    """A grounded slider's rail: a hatched line along its axis over the range the point travels."""
    for s in scene.geometry.sliders:
        if not s.grounded or s.point not in scene.positions:
            continue
        p = scene.positions[s.point][scene.run.window]
        u = np.array(s.axis)
        n = np.array([-u[1], u[0]])
        along = p @ u
        c = float(np.mean(p @ n))
        a, b = along.min() - 0.12 * scene.size, along.max() + 0.12 * scene.size
        h = 0.027 * scene.size  # under the block of `_block`
        p0, p1 = a * u + (c - h) * n, b * u + (c - h) * n
        ax.plot([p0[0], p1[0]], [p0[1], p1[1]], color=GROUND_COLOR, lw=1.0, zorder=1)
        q0, q1 = p1 - 0.6 * h * n, p0 - 0.6 * h * n
        ax.add_patch(Polygon([p0, p1, q0, q1], closed=True, fc="none", ec="none", hatch="//////", zorder=1))


def draw_pose(ax, scene: Scene, i: int, color, *, detail: bool, zorder: float = 2.0) -> list:
    """Draw the linkage at sample ``i``; ``detail`` adds pins, joint names and driver names.
    Returns the artists (so an animation can remove them)."""
    g: Geometry = scene.geometry
    pos = scene.at(i)
    arts: list = []
    lw = 2.4 if detail else 0.9
    for b in g.bodies:
        pts = [pos[p] for p in b.points if p in pos]
        if not pts:
            continue
        if b.kind == "rigid" and len(pts) == 1:  # a block (slider), turned with its body
            arts.append(_block(ax, pts[0], scene.body_angle(b.name, i), 0.09 * scene.size, color, detail, zorder))
        elif len(pts) >= 3:
            poly = Polygon(np.array(pts), closed=True, fc=color, alpha=0.3 if detail else 0.06, ec="none",
                           zorder=zorder)
            ax.add_patch(poly)
            xs = [p[0] for p in pts] + [pts[0][0]]
            ys = [p[1] for p in pts] + [pts[0][1]]
            arts += [poly, *ax.plot(xs, ys, color=color, lw=lw, solid_joinstyle="round", zorder=zorder + 0.1)]
        else:
            xs, ys = [p[0] for p in pts], [p[1] for p in pts]
            arts += ax.plot(xs, ys, color=color, lw=lw, solid_capstyle="round", zorder=zorder + 0.1)
    for name, p, q in g.actuators:
        if p in pos and q in pos:
            arts += ax.plot([pos[p][0], pos[q][0]], [pos[p][1], pos[q][1]], color=ACTUATOR_COLOR,
                            lw=1.8 if detail else 1.0, ls=(0, (4, 2)), zorder=zorder + 0.2)
            if detail:
                mid = 0.5 * (pos[p] + pos[q])
                arts.append(ax.annotate(name, mid, xytext=(0, 0), textcoords="offset points", fontsize=8,
                                        color=ACTUATOR_COLOR, ha="center", va="center", fontweight="bold",
                                        bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.8),
                                        zorder=zorder + 3))
    if detail:
        pins = [pos[p] for p in g.pins if p in pos]
        if pins:
            arr = np.array(pins)
            arts += ax.plot(arr[:, 0], arr[:, 1], ls="none", marker="o", ms=5.5, mfc="white", mec=color, mew=1.4,
                            zorder=zorder + 1)
        arts += _labels(ax, scene, pos, zorder + 3)
    return arts


def _block(ax, xy, phi: float, size: float, color, detail: bool, zorder: float):
    w, h = size, 0.6 * size
    c, s = np.cos(phi), np.sin(phi)
    rotation = np.array([[c, s], [-s, c]])  # row vectors: p @ R turns p by phi
    corners = np.array([[-w / 2, -h / 2], [w / 2, -h / 2], [w / 2, h / 2], [-w / 2, h / 2]]) @ rotation
    patch = Polygon(corners + np.asarray(xy), closed=True, fc=color, alpha=0.35 if detail else 0.15, ec=color,
                    lw=1.2, zorder=zorder)
    ax.add_patch(patch)
    return patch


def _labels(ax, scene: Scene, pos: dict[str, np.ndarray], zorder: float) -> list:
    """Point names, pushed away from the middle of the pose so they sit outside the bars."""
    arts = []
    pts = np.array(list(pos.values()))
    centre = pts.mean(axis=0)
    for name, p in pos.items():
        d = p - centre
        n = float(np.hypot(*d))
        u = d / n if n > 1e-12 else np.array([0.0, 1.0])
        arts.append(ax.annotate(name, p, xytext=(9 * u[0], 9 * u[1]), textcoords="offset points", fontsize=7.5,
                                ha="center", va="center",
                                bbox=dict(boxstyle="round,pad=0.1", fc="white", ec="none", alpha=0.75),
                                zorder=zorder))
    return arts


def draw_static(ax, scene: Scene) -> None:
    """What does not move: ground pivots, slider rails, the ground line of the gait rule."""
    for p in scene.geometry.pivots or scene.geometry.ground:
        if p in scene.positions:
            draw_ground_symbol(ax, scene.positions[p][0], scene.size)
    draw_slider_rails(ax, scene)


def draw_ground_line(ax, scene: Scene) -> None:
    """The gait rule's ground (the lowest toe point, or the fixed ground line) and its stance threshold."""
    if scene.run.ground is None:
        return
    base, threshold = scene.run.ground
    a, b = scene.lo[0] - 0.08 * scene.size, scene.hi[0] + 0.08 * scene.size
    depth = 0.04 * scene.size
    ax.plot([a, b], [base, base], color=GROUND_COLOR, lw=1.2, zorder=1, label=scene.data.ground_text)
    ax.add_patch(Rectangle((a, base - depth), b - a, depth, fc="none", ec="0.6", lw=0, hatch="////", zorder=1))
    if threshold - base > 1e-3 * scene.size:
        ax.plot([a, b], [threshold, threshold], color=GROUND_COLOR, lw=0.8, ls=":", zorder=1,
                label="stance threshold")


def draw_path(ax, scene: Scene, upto: int | None = None, *, label: bool = True) -> list:
    """The end-effector path over the window (up to sample ``upto``), its stance part thicker."""
    ee = scene.geometry.end_effector
    if not ee or ee not in scene.positions:
        return []
    w = scene.run.window
    t = scene.run.time[w]
    p = scene.positions[ee][w]
    n = len(t) if upto is None else max(upto - w.start + 1, 1)
    t, p = t[:n], p[:n]
    arts = ax.plot(p[:, 0], p[:, 1], color=PATH_COLOR, lw=1.3, zorder=1.5,
                   label=f"end-effector path ({ee})" if label else None)
    on = np.zeros(len(t), dtype=bool)
    for a, b in scene.run.stance_spans():
        on |= (t >= a) & (t <= b)
    if on.any():
        q = np.where(on[:, None], p, np.nan)
        arts += ax.plot(q[:, 0], q[:, 1], color=PATH_COLOR, lw=4.0, alpha=0.55, solid_capstyle="butt", zorder=1.4,
                        label="stance" if label else None)
    return arts


def strobe_colors(count: int) -> list:
    """Light to dark; the last (the detailed pose) darkest."""
    ramp = colormaps["Blues"]
    return [ramp(0.3 + 0.45 * k / max(count - 2, 1)) for k in range(count - 1)] + [ramp(1.0)]


def default_instants(geometry: Geometry) -> int:
    """Six instants, four for a linkage of many bodies (more would hide it)."""
    return 6 if len(geometry.bodies) <= 8 else 4


def panels(data: FigureData) -> tuple[list[RunView], str]:
    """The runs to draw side by side: all selected, or up to MAX_PANELS spread over a long sweep
    when no --run was given (the note says which)."""
    runs = data.drawable()
    if len(runs) <= MAX_PANELS or data.explicit_runs:
        return runs, ""
    idx = sorted({int(round(k * (len(runs) - 1) / (MAX_PANELS - 1))) for k in range(MAX_PANELS)})
    picked = [runs[i] for i in idx]
    return picked, (f"mechanism: {len(runs)} runs; drew {', '.join(r.name for r in picked)} "
                    "(choose with --run)")


def figure(data: FigureData, *, at: float | None = None, count: int | None = None):
    """The `mechanism` figure: a panel per run, equal axes, shared limits."""
    runs, note = panels(data)
    count = count or default_instants(data.geometry)
    scenes = [Scene(data, r) for r in runs]
    lo = np.min([s.lo for s in scenes], axis=0)
    hi = np.max([s.hi for s in scenes], axis=0)
    size = float(np.max(hi - lo))
    span = hi - lo + 0.25 * size
    aspect = float(span[1] / span[0])
    per = min(5.2, max(3.4, 9.6 / len(scenes)))
    fig, axes = style.new_figure(per * len(scenes), min(per * aspect + 0.9, 8.5), 1, len(scenes),
                                 sharex=True, sharey=True)
    for ax, sc in zip(axes[0], scenes, strict=True):
        if at is not None:
            t = sc.run.time
            if not (t[0] - 1e-9 <= at <= t[-1] + 1e-9):
                raise UsageError(f"--at {at:g}: outside run {sc.run.name}'s time span [{t[0]:g}, {t[-1]:g}] s")
            idx, colors = [int(np.argmin(np.abs(t - at)))], [strobe_colors(1)[-1]]
        else:
            idx = sc.run.instants(count)
            colors = strobe_colors(len(idx))
        draw_static(ax, sc)
        draw_ground_line(ax, sc)
        draw_path(ax, sc)
        for k, (i, c) in enumerate(zip(idx, colors, strict=True)):
            draw_pose(ax, sc, i, c, detail=k == len(idx) - 1, zorder=2 + k)
        t = sc.run.time
        when = (f"t = {t[idx[0]]:.3f} s" if len(idx) == 1 else
                f"{len(idx)} instants, t = {t[idx[0]]:.2f} … {t[idx[-1]]:.2f} s (light → dark)")
        ax.set_title(when if sc.run.label == data.name else f"{sc.run.label}\n{when}", fontsize=9)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("x (m)")
        if ax is axes[0][0]:
            ax.set_ylabel("y (m)")
    axes[0][0].set_xlim(lo[0] - 0.12 * size, hi[0] + 0.12 * size)
    axes[0][0].set_ylim(lo[1] - 0.12 * size, hi[1] + 0.12 * size)
    fig.suptitle(f"{data.name}: the linkage over one crank cycle", fontsize=10)
    style.legend_outside(fig, axes[0][0], ncol=4 if len(scenes) > 1 else 2)
    return fig, note
