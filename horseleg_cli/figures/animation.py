"""One crank cycle of a run as an animated GIF: the links, the joints and the end-effector path
drawn so far. Frames are rendered with Agg and written by Pillow (no ffmpeg), on one shared
adaptive palette, which keeps a horse-leg cycle of 60 frames near 1 MB."""

from __future__ import annotations

from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from PIL import Image

from horseleg_cli.figures import style
from horseleg_cli.figures.data import FigureData, RunView
from horseleg_cli.figures.mechanism import (
    Scene,
    draw_ground_line,
    draw_path,
    draw_pose,
    draw_static,
    strobe_colors,
)
from horseleg_cli.io.outputs import published

DPI = 80
PALETTE_COLORS = 96


def frames(data: FigureData, run: RunView, count: int) -> list[Image.Image]:
    """The frames of one cycle (``count`` instants), each a palette image."""
    scene = Scene(data, run)
    span = scene.hi - scene.lo + 0.3 * scene.size
    width = 5.6
    height = min(max(width * float(span[1] / span[0]), 3.5), 7.5) + 0.5
    fig, axes = style.new_figure(width, height)
    fig.set_dpi(DPI)
    canvas = FigureCanvasAgg(fig)
    ax = axes[0][0]
    draw_static(ax, scene)
    draw_ground_line(ax, scene)
    ax.set_xlim(scene.lo[0] - 0.15 * scene.size, scene.hi[0] + 0.15 * scene.size)
    ax.set_ylim(scene.lo[1] - 0.15 * scene.size, scene.hi[1] + 0.15 * scene.size)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    title = data.name if run.label == data.name else f"{data.name}, {run.label}"
    ax.set_title(title, fontsize=9)
    color = strobe_colors(2)[-1]
    rgbs: list[Image.Image] = []
    time = run.time
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)  # axes, grid, ground: drawn once, then blitted
    for i in run.instants(count):
        canvas.restore_region(background)
        arts = draw_path(ax, scene, upto=i, label=False) + draw_pose(ax, scene, i, color, detail=True)
        arts.append(ax.text(0.02, 0.97, f"t = {time[i]:.3f} s", transform=ax.transAxes, va="top", fontsize=9,
                            bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="0.7", alpha=0.9)))
        for a in arts:
            ax.draw_artist(a)
        rgbs.append(Image.frombuffer("RGBA", canvas.get_width_height(), bytes(canvas.buffer_rgba())).convert("RGB"))
        for a in arts:
            a.remove()
    # one palette for every frame, from the last one (it holds the whole path), so colours do not flicker
    palette = rgbs[-1].quantize(colors=PALETTE_COLORS, method=Image.Quantize.MEDIANCUT)
    return [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in rgbs]


def write_gif(images: list[Image.Image], path: Path, fps: float, force: bool) -> Path:
    duration = int(round(1000.0 / fps))
    with published(path, force) as tmp:
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:], duration=duration, loop=0,
                       optimize=True)
    return path


def animate(data: FigureData, run: RunView, path: Path, *, fps: float = 20.0, count: int = 60,
            force: bool = False) -> tuple[Path, int]:
    """Write the GIF; returns (path, frames)."""
    images = frames(data, run, count)
    write_gif(images, path, fps, force)
    return path, len(images)
