"""Path metrics of a point, leg or not (defined for users in docs/metrics.md): stroke, time ratio,
path length and the straightest segment, over one crank cycle.

Pure numpy: nothing here prints, reads files or knows about HDF5.

Conventions, stated once:

* **Window.** The samples of `gait.metrics_window` ([t_end − T, t_end), T the crank period), joined
  into a closed loop as the gait metrics join them: the last sample is followed by the first, one
  period later.
* **Principal direction** u: the direction of the largest variance of the window's samples (the
  leading eigenvector of their covariance), turned so that its x component is positive (its y
  component for a vertical u). The **stroke** is the extent of the samples along u.
* **Time ratio**: the position s = u · p along u goes back and forth when it has
  one maximum and one minimum over the cycle (its differences, round-off aside, change sign twice).
  The instants of both extremes are refined by the parabola through the extreme sample and its two
  neighbours; the two strokes between them last T₁ ≥ T₂, and the time ratio is T₁ / T₂: the slower
  (working) stroke over the quicker (return) stroke, ≥ 1, as for a quick-return mechanism. None
  when s does not go back and forth (a loop with more extremes, a point that does not move).
* **Straightest segment** over a fraction f of the cycle: every run of consecutive samples spanning
  f of the window (round(f n) steps of its n samples; it may wrap round the loop) is fitted with its
  best line, the one whose largest distance from the samples is smallest (the minimum zone: two
  parallel lines enclosing the samples, as close together as they can be, the best line halfway);
  `straightness` is the smallest, over the segments, of that largest distance (half the zone's
  width: the segment is straight to ± straightness), and `straight_length` that segment's extent
  along its least-squares line. Segments as straight as the straightest to round-off (1e-12 of the
  stroke) are ties, and the longest of them is taken, so a path that is a line reports its longest
  straight run. The search ranks every start by its segment's RMS distance from its least-squares
  line (running sums: no start is skipped), then takes the minimum zone round the best start of
  each of up to `SEEDS` stretches of starts a quarter segment apart, within n / 64 starts of it
  (evenly spaced, then ever closer round the best, down to neighbouring starts). The minimum zone
  is flat round its optimum, so this finds the straightness to about 1e-6 of itself, though the
  segment it reports may lie a few samples off the exhaustive search's.
* **Path length**: the length of the closed polyline through the window's samples.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from horseleg_cli.analysis.gait import metrics_window

__all__ = ["DEFAULT_STRAIGHT_FRACTION", "STRAIGHTEST", "PathMetrics", "path_metrics", "principal_direction"]

DEFAULT_STRAIGHT_FRACTION = 0.25
SEEDS = 2  # separate stretches of straight segments the minimum zone is searched round
_CHUNK = 1 << 19  # samples gathered at a time by that search (bounds its memory to ~30 MB)
_TIE = 1e-12  # relative to the stroke: round-off between equally straight segments, and a still point


@dataclass
class PathMetrics:
    """Path metrics of one run's point (see the module docstring)."""

    stroke: float
    stroke_direction: list[float]
    time_ratio: float | None
    path_length: float
    straightness: float | None
    straight_length: float | None
    straight_fraction: float
    t_straight_start: float | None
    t_straight_end: float | None

    def to_json(self) -> dict:
        return {k: (v if v is None or isinstance(v, list) else float(v)) for k, v in asdict(self).items()}


def principal_direction(p: np.ndarray) -> np.ndarray:
    """The unit direction of the largest variance of the points p (n, 2), x component positive
    (y for a vertical direction); +x for points that do not spread."""
    d = p - p.mean(axis=0)
    sxx, syy, sxy = float(d[:, 0] @ d[:, 0]), float(d[:, 1] @ d[:, 1]), float(d[:, 0] @ d[:, 1])
    if sxx + syy == 0.0:
        return np.array([1.0, 0.0])
    theta = 0.5 * math.atan2(2.0 * sxy, sxx - syy)  # the leading eigenvector of [[sxx, sxy], [sxy, syy]]
    u = np.array([math.cos(theta), math.sin(theta)])
    if u[0] < 0 or (u[0] == 0 and u[1] < 0):
        u = -u
    return u


def _vertex(t: np.ndarray, s: np.ndarray) -> float:
    """The instant of the extreme of the parabola through three samples (t, s), kept between the
    outer two; the middle instant when they are in line."""
    (t0, t1, t2), (s0, s1, s2) = t, s
    den = (t1 - t0) * (s1 - s2) - (t1 - t2) * (s1 - s0)
    if den == 0.0:
        return float(t1)
    num = (t1 - t0) ** 2 * (s1 - s2) - (t1 - t2) ** 2 * (s1 - s0)
    return float(min(max(t1 - 0.5 * num / den, t0), t2))


def _time_ratio(tau: np.ndarray, s: np.ndarray, T: float, stroke: float) -> float | None:
    if not stroke > 0:
        return None
    ds = np.roll(s, -1) - s
    signs = np.sign(np.where(np.abs(ds) <= _TIE * stroke, 0.0, ds))
    signs = signs[signs != 0]
    if signs.size < 2 or int(np.count_nonzero(signs != np.roll(signs, 1))) != 2:
        return None
    tc = np.concatenate(([tau[-1] - T], tau, [tau[0] + T]))  # the loop's neighbours of every sample
    sc = np.concatenate((s[-1:], s, s[:1]))
    t_hi = _vertex(tc[np.argmax(s) + np.arange(3)], sc[np.argmax(s) + np.arange(3)])
    t_lo = _vertex(tc[np.argmin(s) + np.arange(3)], sc[np.argmin(s) + np.arange(3)])
    rise = (t_hi - t_lo) % T
    fall = T - rise
    if min(rise, fall) <= 0:
        return None
    return max(rise, fall) / min(rise, fall)


def _frames(p: np.ndarray, starts: np.ndarray, m: int):
    """For the m-sample segments of the periodic sample array p starting at `starts`, a chunk at a
    time: (slice of `starts`, the samples along and across the segment's least-squares line (S, m)
    each, the segment's extent along it (S,))."""
    n = len(p)
    step = max(1, _CHUNK // m)
    offsets = np.arange(m)
    centred = p - p.mean(axis=0)  # smaller numbers, less round-off in the sums
    for k in range(0, len(starts), step):
        idx = (starts[k : k + step, None] + offsets) % n
        x, y = centred[idx, 0], centred[idx, 1]
        x = x - x.mean(axis=1, keepdims=True)
        y = y - y.mean(axis=1, keepdims=True)
        sxx, syy, sxy = (x * x).sum(axis=1), (y * y).sum(axis=1), (x * y).sum(axis=1)
        theta = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)
        c, s = np.cos(theta)[:, None], np.sin(theta)[:, None]
        along, across = x * c + y * s, y * c - x * s
        yield slice(k, k + step), along, across, along.max(axis=1) - along.min(axis=1)


def _zone_fits(p: np.ndarray, starts: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    """(largest distance from the best line, the minimum zone's centre line; extent along the
    least-squares line) of each segment. In the frame of the segment's least-squares line (u along,
    v across) the best line is the Chebyshev fit v ≈ δ u + c: the width max(v − δ u) − min(v − δ u)
    is convex and piecewise linear in δ, minimised by golden section over the bracket that must hold
    it (|δ| ≤ 2 W₀ / extent, W₀ the width across the least-squares line). Tilting the frame by δ
    instead of turning it changes a distance by a factor 1 + O(δ²): (straightness / length)²
    relatively."""
    dev, ext = np.empty(len(starts)), np.empty(len(starts))
    for at, along, across, length in _frames(p, starts, m):
        dev[at], ext[at] = 0.5 * _least_width(along, across, length), length
    return dev, ext


_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0
_SECTIONS = 48  # golden-section steps: the bracket shrinks to 1e-10 of itself


def _least_width(u: np.ndarray, v: np.ndarray, length: np.ndarray) -> np.ndarray:
    """min over δ of max(v − δ u) − min(v − δ u), per row of the (S, m) arrays u, v."""

    def width(delta: np.ndarray) -> np.ndarray:
        w = v - delta[:, None] * u
        return w.max(axis=1) - w.min(axis=1)

    w0 = v.max(axis=1) - v.min(axis=1)
    half = np.where(length > 0, 2.0 * w0 / np.where(length > 0, length, 1.0), 0.0)
    lo, hi = -half, half
    x1, x2 = hi - _GOLDEN * (hi - lo), lo + _GOLDEN * (hi - lo)
    f1, f2 = width(x1), width(x2)
    for _ in range(_SECTIONS):
        left = f1 < f2  # the least width lies in [lo, x2]
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        x1, x2 = np.where(left, hi - _GOLDEN * (hi - lo), x2), np.where(left, x1, lo + _GOLDEN * (hi - lo))
        f_new = width(np.where(left, x1, x2))
        f1, f2 = np.where(left, f_new, f2), np.where(left, f1, f_new)
    return np.minimum(np.minimum(f1, f2), w0)


def _ranking(p: np.ndarray, m: int, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For the segment of m samples at every start of the closed loop p: (the RMS distance of its
    samples from its least-squares line, from running sums; its extent along the path's principal
    direction u)."""
    n = len(p)
    c = p - p.mean(axis=0)
    ext = np.concatenate((c, c[: m - 1]))  # the loop unrolled, so every segment is contiguous
    x, y = ext[:, 0], ext[:, 1]

    def sums(v: np.ndarray) -> np.ndarray:
        run = np.concatenate(([0.0], np.cumsum(v)))
        return run[m : m + n] - run[:n]

    sx, sy, sxx, syy, sxy = sums(x), sums(y), sums(x * x), sums(y * y), sums(x * y)
    cxx, cyy, cxy = sxx - sx * sx / m, syy - sy * sy / m, sxy - sx * sy / m
    smallest = 0.5 * (cxx + cyy) - np.hypot(0.5 * (cxx - cyy), cxy)
    along = np.lib.stride_tricks.sliding_window_view(ext @ u, m)
    return np.sqrt(np.maximum(smallest, 0.0) / m), along.max(axis=1) - along.min(axis=1)


def _straightest(p: np.ndarray, fraction: float, u: np.ndarray, scale: float) -> tuple[float, float, int, int]:
    """(straightness, straight length, first sample, samples) of the straightest segment of the
    closed loop of samples p. Every start is ranked by its segment's RMS distance from its
    least-squares line (ties: the longer first); around the best of up to `SEEDS` separate stretches
    of starts (within n / 64 of it) the minimum zone is taken at evenly spaced starts, then ever
    closer ones round the best so far, down to neighbouring starts."""
    n = len(p)
    m = max(int(round(fraction * n)), 1) + 1  # f n steps; m = n + 1 is the whole loop, back to its start
    rms, reach = _ranking(p, m, u)
    order = np.lexsort((-reach, rms > rms.min() + _TIE * scale))
    seeds: list[int] = []
    apart = max(m // 4, 1)
    for i in order:
        if all(min(abs(int(i) - j), n - abs(int(i) - j)) >= apart for j in seeds):
            seeds.append(int(i))
            if len(seeds) == SEEDS:
                break
    span = max(1, n // 64)  # the minimum zone around each seed, coarse to fine
    step = max(1, span // 4)
    starts = np.unique(np.concatenate([np.arange(j - span, j + span + 1, step) % n for j in seeds]))
    zone, length = _zone_fits(p, starts, m)
    while True:
        k = _pick(zone, length, scale)
        if step == 1:
            return float(zone[k]), float(length[k]), int(starts[k]), m
        step = max(1, step // 4)
        near = np.setdiff1d(np.arange(starts[k] - 3 * step, starts[k] + 3 * step + 1, step) % n, starts)
        more, longer = _zone_fits(p, near, m)
        starts, zone, length = np.concatenate((starts, near)), np.concatenate((zone, more)), \
            np.concatenate((length, longer))


def _pick(zone: np.ndarray, length: np.ndarray, scale: float) -> int:
    """The straightest segment, the longest of those as straight to round-off."""
    ties = np.flatnonzero(zone <= zone.min() + _TIE * scale)
    return int(ties[np.argmax(length[ties])])


STRAIGHTEST = ("straightness", "straight_length", "t_straight_start", "t_straight_end")  # the search's


def path_metrics(time, position, *, period: float, fraction: float = DEFAULT_STRAIGHT_FRACTION,
                 straightest: bool = True) -> PathMetrics:
    """Path metrics of a point's path `position` (N, 2), m, sampled at `time` (N,), s, over the last
    crank `period` T (s). `fraction`: the straightest segment spans this fraction of the cycle, in
    (0, 1]; without `straightest` it is not sought (its metrics, `STRAIGHTEST`, are None: a caller
    that reads none of them, a fit's evaluation, saves the search). ValueError for non-finite
    positions, or a run shorter than one period."""
    t = np.asarray(time, dtype=float)
    pos = np.asarray(position, dtype=float)
    if pos.shape != (t.size, 2):
        raise ValueError(f"position must have shape ({t.size}, 2), got {pos.shape}")
    if not 0 < fraction <= 1:
        raise ValueError(f"the straight fraction must be in (0, 1], got {fraction:g}")
    w = metrics_window(t, period)
    p, tw = pos[w], t[w]
    if not np.all(np.isfinite(p)):
        raise ValueError("position holds non-finite values in the metrics window")
    u = principal_direction(p)
    s = p @ u
    stroke = float(s.max() - s.min())
    seg = np.diff(np.concatenate((p, p[:1])), axis=0)
    length = float(np.hypot(seg[:, 0], seg[:, 1]).sum())
    ratio = _time_ratio(tw - (t[-1] - period), s, float(period), stroke)
    if not straightest:
        return PathMetrics(stroke=stroke, stroke_direction=[float(u[0]), float(u[1])], time_ratio=ratio,
                           path_length=length, straightness=None, straight_length=None,
                           straight_fraction=float(fraction), t_straight_start=None, t_straight_end=None)
    dev, ext, first, m = _straightest(p, fraction, u, stroke if stroke > 0 else 1.0)
    n = len(p)
    t_start, t_end = float(tw[first % n]), float(tw[(first + m - 1) % n])  # the end may come first
    return PathMetrics(stroke=stroke, stroke_direction=[float(u[0]), float(u[1])], time_ratio=ratio,
                       path_length=length, straightness=dev, straight_length=ext,
                       straight_fraction=float(fraction), t_straight_start=t_start, t_straight_end=t_end)
