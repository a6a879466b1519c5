"""Figures against time (or against the crank angle, `--x angle`), stance shaded for a foot:
`kinematics` (the end effector's speed and acceleration, the paper's Fig. 6b and 6c), `torque`
(every driver's effort and power, Fig. 6d), `energy` (kinetic, potential and their sum) and
`coordinates` (every body's x, y and φ), the last two for any run, a dynamic one without a crank
included.

Speeds and accelerations are the magnitudes of the stored velocity and acceleration datasets; the
efforts, powers, energies and coordinates are the stored datasets; the stance spans are the
metrics'. Each figure shows the runs' window (one crank cycle, or the whole run without a crank)
and says which in its title.
"""

from __future__ import annotations

import numpy as np

from horseleg_cli.errors import UsageError
from horseleg_cli.figures import style
from horseleg_cli.figures.data import FigureData, RunView

X_AXES = ("time", "angle")


class Abscissa:
    """What a figure against time puts on its x axis: the time t (s), or the crank angle θ (deg):
    the value of the first rotational driver, shifted by whole turns so that the window starts in
    [0°, 360°)."""

    def __init__(self, data: FigureData, kind: str = "time"):
        if kind not in X_AXES:
            raise UsageError(f"--x {kind}: this figure is drawn against time or angle")
        if kind == "angle" and data.crank is None:
            raise UsageError("--x angle: the mechanism has no rotational driver, so no crank angle; plot against time")
        self.kind, self.crank = kind, data.crank

    @property
    def label(self) -> str:
        return "time t (s)" if self.kind == "time" else f"crank angle θ of {self.crank} (deg)"

    def values(self, run: RunView) -> np.ndarray:
        """The x of the run's window samples."""
        w = run.window
        if self.kind == "time":
            return run.time[w]
        theta = np.degrees(run.fetch(f"drivers/{self.crank}/value")[w])
        return theta - 360.0 * np.floor(theta[0] / 360.0)

    def spans(self, run: RunView) -> list[tuple[float, float]]:
        """The run's stance spans in x; none against an angle that does not turn one way."""
        spans = run.stance_spans()
        if self.kind == "time" or not spans:
            return spans
        t, x = run.time[run.window], self.values(run)
        step = np.diff(x)
        if not (np.all(step > 0) or np.all(step < 0)):
            return []
        return sorted(tuple(sorted((float(np.interp(a, t, x)), float(np.interp(b, t, x))))) for a, b in spans)


def _shade(ax, runs: list[RunView], colors: list, x: Abscissa) -> None:
    """Grey stance spans for one run. For several, each run's spans in its own colour, faint over the
    whole height and solid in a band of its own at the top (a gait diagram), so overlaps stay legible."""
    if len(runs) == 1:
        style.shade_stance(ax, x.spans(runs[0]))
        return
    band = _band(len(runs))
    for k, (run, c) in enumerate(zip(runs, colors, strict=True)):
        spans = x.spans(run)
        style.shade_stance(ax, spans, color=c, alpha=0.07, label=None)
        for a, b in spans:
            ax.axvspan(a, b, 1 - (k + 1) * band, 1 - k * band, color=c, alpha=0.8, lw=0, zorder=0.6)


def _band(runs: int) -> float:
    return min(0.05, 0.3 / runs)


def _room_for_bands(ax, runs: int) -> None:
    """Raise the top of the axis so the stance bands sit above the data."""
    if runs < 2:
        return
    lo, hi = ax.get_ylim()
    share = runs * _band(runs)
    ax.set_ylim(lo, hi + (hi - lo) * share / (1 - share))


def _stance_legend(ax, runs: list[RunView], colors: list) -> None:
    if not any(r.stance for r in runs):
        return
    if len(runs) == 1:
        return  # the grey span carries its own "stance" label
    ax.fill_between([], [], color="0.6", alpha=0.5, label="stance (bands at the top, in each run's colour)")


def _window_note(runs: list[RunView]) -> str:
    return runs[0].window_text


def _flat_power_note(axes) -> None:
    """A driver held still does no work: its power is round-off (1e-16 W). Show it as the flat zero
    it is, on the scale of the others, instead of magnifying the noise."""
    peaks = [max((float(np.max(np.abs(ln.get_ydata()))) for ln in row[1].get_lines()[1:]), default=0.0)
             for row in axes]
    scale = max(peaks, default=0.0)
    for row, peak in zip(axes, peaks, strict=True):
        if scale > 0 and peak <= 1e-9 * scale:
            row[1].set_ylim(-0.05 * scale, 0.05 * scale)
            row[1].text(0.5, 0.8, f"|P| ≤ {peak:.1g} W: held still, does no work", transform=row[1].transAxes,
                        ha="center", fontsize=8, color="0.3")


# ---------------------------------------------------------------------------------- kinematics
def kinematics_applies(data: FigureData) -> str:
    return data.end_effector_lacks("velocity", "acceleration")


def kinematics(data: FigureData, x: str = "time"):
    ee = data.geometry.end_effector
    xs = Abscissa(data, x)
    runs = data.drawable()
    colors = style.run_colors(len(runs))
    fig, axes = style.new_figure(6.4, 5.6, 2, 1, sharex=True)
    ax_v, ax_a = axes[0][0], axes[1][0]
    for ax in (ax_v, ax_a):
        _shade(ax, runs, colors, xs)
    for run, c in zip(runs, colors, strict=True):
        w = run.window
        t = xs.values(run)
        v = run.fetch(f"points/{ee}/velocity")[w]
        a = run.fetch(f"points/{ee}/acceleration")[w]
        ax_v.plot(t, np.hypot(v[:, 0], v[:, 1]), color=c, lw=1.4, label=run.label)
        ax_a.plot(t, np.hypot(a[:, 0], a[:, 1]), color=c, lw=1.4)
    _stance_legend(ax_v, runs, colors)
    ax_v.set_ylabel(f"speed |v| of {ee} (m/s)")
    ax_a.set_ylabel(f"acceleration |a| of {ee} (m/s²)")
    ax_a.set_xlabel(xs.label)
    for ax in (ax_v, ax_a):
        ax.set_ylim(bottom=0)
        ax.margins(x=0)
        _room_for_bands(ax, len(runs))
    fig.suptitle(f"{data.name}: speed and acceleration of {ee}\n{_window_note(runs)}", fontsize=10)
    style.legend_outside(fig, ax_v, ncol=2)
    return fig


# -------------------------------------------------------------------------------------- torque
def _effort_drivers(runs: list[RunView]) -> list[str]:
    names = dict.fromkeys(d for r in runs for d in r.driver_names if r.has(f"drivers/{d}/effort"))
    return list(names)


def torque_applies(data: FigureData) -> str:
    if not any(r.driver_names for r in data.runs):
        return "the mechanism has no drivers"
    if not _effort_drivers(data.runs):
        kinds = ", ".join(sorted({r.analysis for r in data.runs}))
        return (f"the runs are {kinds}: no driver efforts are stored; simulate with --analysis inverse "
                "(or dynamic) to get them")
    return ""


def torque(data: FigureData, x: str = "time"):
    xs = Abscissa(data, x)
    runs = [r for r in data.drawable() if _effort_drivers([r])]
    drivers = _effort_drivers(runs)
    colors = style.run_colors(len(runs))
    fig, axes = style.new_figure(8.4, 2.5 * len(drivers) + 1.2, len(drivers), 2, sharex=True)
    for row, d in enumerate(drivers):
        ax_e, ax_p = axes[row]
        for ax in (ax_e, ax_p):
            _shade(ax, runs, colors, xs)
            ax.axhline(0.0, color="0.3", lw=0.7, zorder=1)
        unit = None
        for run, c in zip(runs, colors, strict=True):
            if not run.has(f"drivers/{d}/effort"):
                continue
            w = run.window
            t = xs.values(run)
            unit = run.unit(f"drivers/{d}/effort") or unit
            ax_e.plot(t, run.fetch(f"drivers/{d}/effort")[w], color=c, lw=1.4, label=run.label)
            ax_p.plot(t, run.fetch(f"drivers/{d}/power")[w], color=c, lw=1.4)
        what = "torque" if unit == "N m" else "force" if unit == "N" else "effort"
        ax_e.set_ylabel(f"{d} {what} ({unit or '-'})")
        ax_p.set_ylabel(f"{d} power (W)")
        for ax in (ax_e, ax_p):
            ax.margins(x=0)
            _room_for_bands(ax, len(runs))
        if row == 0:
            _stance_legend(ax_e, runs, colors)
            ax_e.set_title("effort the driver applies")
            ax_p.set_title("power delivered to the mechanism")
    for ax in axes[-1]:
        ax.set_xlabel(xs.label)
    _flat_power_note(axes)
    fig.suptitle(f"{data.name}: driver efforts and power\n{_window_note(runs)}", fontsize=10)
    style.legend_outside(fig, axes[0][0], ncol=2 if len(runs) > 1 else 2)
    return fig


# -------------------------------------------------------------------------------------- energy
def energy_applies(data: FigureData) -> str:
    if not any(r.has("energy/kinetic") and r.has("energy/potential") for r in data.runs):
        return "the runs hold no energy datasets"
    return ""


def energy(data: FigureData, x: str = "time"):
    """Kinetic, potential and total energy, and the change of the total over the window: a
    conservative dynamic run keeps it to the integrator's error, a driven one shows the drivers' work."""
    xs = Abscissa(data, x)
    runs = [r for r in data.drawable() if r.has("energy/kinetic") and r.has("energy/potential")]
    colors = style.run_colors(len(runs))
    fig, axes = style.new_figure(6.8, 5.8, 2, 1, sharex=True)
    ax_e, ax_d = axes[0][0], axes[1][0]
    for run, c in zip(runs, colors, strict=True):
        w = run.window
        t = xs.values(run)
        kinetic, potential = run.fetch("energy/kinetic")[w], run.fetch("energy/potential")[w]
        total = kinetic + potential
        ax_e.plot(t, total, color=c, lw=1.6, label=f"{run.label}: T + V")
        ax_e.plot(t, kinetic, color=c, lw=1.0, ls="--", label=f"{run.label}: kinetic T")
        ax_e.plot(t, potential, color=c, lw=1.0, ls=":", label=f"{run.label}: potential V")
        ax_d.plot(t, total - total[0], color=c, lw=1.4)
    ax_e.set_ylabel("energy (J)")
    ax_d.set_ylabel("T + V − its first value (J)")
    ax_d.axhline(0.0, color="0.3", lw=0.7, zorder=1)
    ax_d.set_xlabel(xs.label)
    for ax in (ax_e, ax_d):
        ax.margins(x=0)
    kinds = ", ".join(sorted({r.analysis for r in runs}))
    fig.suptitle(f"{data.name}: energy ({kinds} run{'s' if len(runs) > 1 else ''})\n{_window_note(runs)}",
                 fontsize=10)
    style.legend_outside(fig, ax_e, ncol=3)
    return fig


# --------------------------------------------------------------------------------- coordinates
COORDINATES = (("x", "x (m)", 1.0), ("y", "y (m)", 1.0), ("phi", "φ (deg)", 180.0 / np.pi))


def coordinates_applies(data: FigureData) -> str:
    if not any(p.startswith("bodies/") and p.endswith("/q") for r in data.runs for p in r.dataset_paths):
        return "the runs hold no body coordinates"
    return ""


def coordinates(data: FigureData, x: str = "time"):
    """Every body's coordinates (x, y of its centre of mass, its angle φ from the reference pose)
    for one run: the first selected one (the note says so when there are more)."""
    xs = Abscissa(data, x)
    runs = data.drawable()
    run = runs[0]
    note = "" if len(runs) == 1 else (f"coordinates: drew {run.name}, the first of {len(runs)} runs "
                                      "(choose with --run)")
    bodies = [p.split("/")[1] for p in run.dataset_paths if p.startswith("bodies/") and p.endswith("/q")]
    colors = style.run_colors(len(bodies))
    fig, axes = style.new_figure(6.8, 7.2, 3, 1, sharex=True)
    t = xs.values(run)
    for b, c in zip(bodies, colors, strict=True):
        q = run.fetch(f"bodies/{b}/q")[run.window]
        for k, (ax, (_, _, scale)) in enumerate(zip(axes[:, 0], COORDINATES, strict=True)):
            ax.plot(t, q[:, k] * scale, color=c, lw=1.3, label=b if k == 0 else None)
    for ax, (_, ylabel, _) in zip(axes[:, 0], COORDINATES, strict=True):
        ax.set_ylabel(ylabel)
        ax.margins(x=0)
    axes[-1][0].set_xlabel(xs.label)
    head = run.label if run.label != data.name else f"{run.analysis} run"
    fig.suptitle(f"{data.name}: body coordinates ({head})\n{run.window_text}", fontsize=10)
    style.legend_outside(fig, axes[0][0], ncol=min(len(bodies), 5))
    return fig, note
