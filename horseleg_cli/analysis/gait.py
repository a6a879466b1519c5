"""Gait metrics of an end-effector path over one crank period (defined for users in docs/metrics.md).

Pure numpy: nothing here prints, reads files or knows about HDF5. The CLI (`horseleg summary`,
`horseleg sweep`) reads the arrays and hands them in.

Conventions, stated once:

* **Window.** Every metric is taken over the samples with t in [t_end − T, t_end), where
  t_end = time[-1] and T is the crank period (`metrics_window`). The last sample (t = t_end) is left out
  because it repeats the phase of the first one.
* **The window is one period of a periodic signal.** The window's samples are joined into a loop: the
  linear interpolant runs from the last window sample to the first one shifted by T. Crossings,
  central differences and time averages all use this closed loop, so a time shift of a periodic
  signal changes the results only to interpolation accuracy.
* **Stance** is the set of times where y ≤ y_ref + tol, with y_ref the lowest sampled y of the window
  (or a fixed ground line) and tol from the `GroundRule`; with a stance direction it also needs
  ẋ > 0 ("+x") or ẋ < 0 ("-x"). y − threshold and ẋ are interpolated linearly between samples, so the
  **duty factor is the measure of that time set divided by T**, not a count of samples. A path that is
  piecewise linear between samples gets its exact duty factor.
* **Stance intervals** are reported as [touchdown, lift-off] pairs in absolute time (the same clock as
  `time`). Both instants always lie in [t_end − T, t_end). A stance that runs across the window edge
  is one interval, and then **lift-off < touchdown**: it touches down late in the window and lifts
  off early in it, one period later. Its duration is ``(liftoff − touchdown) mod T``
  (`stance_duration`). The list is sorted by touchdown, so a wrapping interval comes last.
  Two special cases: a foot in stance for the whole period gives the single interval
  [t_end − T, t_end] (lift-off − touchdown = T, no touchdown instant exists); a foot never in stance
  gives []. Stance sets of zero measure (a single touching sample) are not intervals.
* **Speeds and accelerations** come from the velocity / acceleration samples when they are given
  (|v|, |a| at the window samples). Without them, periodic central differences on the window (second
  order, valid for uneven spacing) stand in: velocity from position, acceleration from velocity.
* **Instants relative to touchdown / lift-off** are signed: t − t_event, taken to the nearest event on
  the periodic clock, so in [−T/2, T/2). Negative means before the event.
* **The main stance** is the longest stance interval (the first of equals); its touchdown t_td starts
  it, and the **main swing** runs from the lift-off before it (on the periodic clock) to t_td: the
  whole rest of the period when there is one interval. T_st and T_sw are their durations.
* **Speed trend at touchdown**, from |v| interpolated linearly on the closed loop of samples:
  `speed_rise_before_touchdown` = (|v|(t_td) − |v|(t_td − 0.2 T_sw)) / (0.2 T_sw), the mean of d|v|/dt
  over the last 20 % of the main swing (positive: the foot speeds up into touchdown), and
  `speed_drop_after_touchdown` = (|v|(t_td) − |v|(t_td + 0.2 T_st)) / (0.2 T_st), the mean of −d|v|/dt
  over the first 20 % of the main stance (positive: it slows down after touchdown); m/s². None
  without a touchdown (never or always in stance).
* **Driver effort by phase**: `effort_mean_stance` and `effort_mean_swing` are the time averages of the
  effort's closed-loop linear interpolant over the stance set (every interval) and over the rest of
  the period, integrated exactly; None when that set is empty.
"""

from __future__ import annotations

import math
import numbers
import re
from dataclasses import asdict, dataclass, field

import numpy as np

from horseleg_cli.spec.units import LENGTH

__all__ = [
    "GaitMetrics",
    "GroundRule",
    "driver_metrics",
    "gait_metrics",
    "metrics_window",
    "specific_resistance",
    "stance_duration",
    "walking_speed",
]

_DIRECTIONS = ("+x", "-x")
_NUMBER = r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
_PERCENT_RE = re.compile(rf"^\s*({_NUMBER})\s*%\s*$")
_LENGTH_RE = re.compile(rf"^\s*({_NUMBER})\s*({'|'.join(sorted(LENGTH, key=len, reverse=True))})?\s*$")


# ----------------------------------------------------------------------------------------- rule
@dataclass(frozen=True)
class GroundRule:
    """How stance is decided. One rule applies to every run of a file; it is never tuned per run.

    - `tolerance`: absolute tolerance in m. When given it takes precedence, and `percent` is cleared.
    - `percent`: tolerance as a percentage of each run's step height (default 2 %).
    - `ground_line`: a fixed ground y (m); stance is then y ≤ ground_line + tol instead of
      y ≤ min y + tol.
    - `stance_direction`: "+x" or "-x"; stance then also needs the x-velocity to point that way.
    """

    tolerance: float | None = None
    percent: float | None = 2.0
    ground_line: float | None = None
    stance_direction: str | None = None

    def __post_init__(self) -> None:
        if self.tolerance is not None:
            tol = _finite_number(self.tolerance, "ground tolerance")
            if tol < 0:
                raise ValueError(f"ground tolerance must be >= 0 m, got {tol:g}")
            object.__setattr__(self, "tolerance", tol)
            object.__setattr__(self, "percent", None)
        elif self.percent is not None:
            pct = _finite_number(self.percent, "ground tolerance percentage")
            if pct < 0:
                raise ValueError(f"ground tolerance percentage must be >= 0, got {pct:g} %")
            object.__setattr__(self, "percent", pct)
        else:
            raise ValueError("a ground rule needs a tolerance: an absolute length in m or a percentage "
                             "of the step height")
        if self.ground_line is not None:
            object.__setattr__(self, "ground_line", _finite_number(self.ground_line, "ground line"))
        if self.stance_direction is not None and self.stance_direction not in _DIRECTIONS:
            raise ValueError(f"stance direction must be one of {', '.join(_DIRECTIONS)}, "
                             f"got {self.stance_direction!r}")

    @classmethod
    def parse(cls, text_or_number: str | float | None = None, *, ground_line: str | float | None = None,
              stance_direction: str | None = None) -> GroundRule:
        """Build a rule from user input.

        The tolerance is either a percentage of the step height, written "N%" ("2%", "0.5 %"), or an
        absolute length: a plain number in m (0.001, "1e-3") or a string with a unit m, cm or mm
        ("1mm", "0.25 mm", "2cm"). None gives the default, 2 % of the step height. `ground_line` takes
        the same length forms. `stance_direction` is "+x", "-x" or None.
        """
        direction = None if stance_direction is None else str(stance_direction).strip().lower()
        if direction in ("", "none"):
            direction = None
        line = None if ground_line is None else _parse_length(ground_line, "ground line")
        if text_or_number is None:
            return cls(ground_line=line, stance_direction=direction)
        if isinstance(text_or_number, str):
            m = _PERCENT_RE.match(text_or_number)
            if m:
                return cls(percent=float(m.group(1)), ground_line=line, stance_direction=direction)
        tol = _parse_length(text_or_number, "ground tolerance",
                            extra="or a percentage of the step height such as '2%'")
        return cls(tolerance=tol, ground_line=line, stance_direction=direction)

    def tolerance_for(self, step_height: float) -> float:
        """The tolerance in m this rule gives a run with this step height."""
        if self.tolerance is not None:
            return float(self.tolerance)
        return float(self.percent) / 100.0 * float(step_height)

    def describe(self) -> str:
        """One line for reports, e.g. "y <= min y + 2 % of step height"."""
        base = "min y" if self.ground_line is None else f"{self.ground_line:g} m (ground line)"
        tol = f"{self.tolerance:g} m" if self.tolerance is not None else f"{self.percent:g} % of step height"
        text = f"y <= {base} + {tol}"
        if self.stance_direction is not None:
            sign = ">" if self.stance_direction == "+x" else "<"
            text += f", and x-velocity {sign} 0 (stance direction {self.stance_direction})"
        return text


def _finite_number(value, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{what} must be a number, got {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise ValueError(f"{what} must be finite, got {value!r}")
    return out


def _parse_length(value, what: str, extra: str = "") -> float:
    """A length in m from a number (m) or a string "0.001", "1mm", "2 cm", "0.5m"."""
    forms = "a number in m, or a length with a unit such as '1mm', '0.5cm', '0.001m'"
    if extra:
        forms += f", {extra}"
    if isinstance(value, str):
        m = _LENGTH_RE.match(value)
        if not m:
            raise ValueError(f"cannot read {what} {value!r}: expected {forms}")
        out = float(m.group(1)) * LENGTH[m.group(2) or "m"]
    else:
        try:
            out = _finite_number(value, what)
        except ValueError:
            raise ValueError(f"cannot read {what} {value!r}: expected {forms}") from None
    if not math.isfinite(out):
        raise ValueError(f"{what} must be finite, got {value!r}")
    if what == "ground tolerance" and out < 0:
        raise ValueError(f"ground tolerance must be >= 0, got {value!r}")
    return out


# --------------------------------------------------------------------------------------- window
def _check_time(time) -> np.ndarray:
    t = np.asarray(time, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError("time must be a 1-D array of at least 2 samples")
    if not np.all(np.isfinite(t)):
        raise ValueError("time holds non-finite values")
    if not np.all(np.diff(t) > 0):
        raise ValueError("time must be strictly increasing")
    return t


def _check_period(period) -> float:
    T = _finite_number(period, "period")
    if T <= 0:
        raise ValueError(f"period must be > 0 s, got {T:g}")
    return T


def metrics_window(time, period: float) -> slice:
    """The samples with t in [t_end − T, t_end), as a slice of `time` (t_end = time[-1]).

    Raises ValueError when the run is shorter than one period, i.e. time[-1] − time[0] < T − dt/2
    with dt the median step. Comparisons allow 1e-6 dt of rounding, so a sample at t_end − T is in.
    """
    t = _check_time(time)
    T = _check_period(period)
    dt = float(np.median(np.diff(t)))
    span = float(t[-1] - t[0])
    if span < T - dt / 2:
        raise ValueError(
            f"the run covers {span:.6g} s, shorter than one crank period T = {T:.6g} s; gait metrics are "
            f"taken over [t_end - T, t_end), so the run must last at least {T:.6g} s")
    eps = 1e-6 * dt
    i0 = int(np.searchsorted(t, t[-1] - T - eps, side="left"))
    i1 = int(np.searchsorted(t, t[-1] - eps, side="left"))
    if i1 - i0 < 3:
        raise ValueError(f"only {i1 - i0} samples fall in the metrics window of T = {T:.6g} s; "
                         "at least 3 are needed")
    return slice(i0, i1)


def _window(time, period):
    """(slice, tau, t0, T): tau = window times − t0, t0 = t_end − T."""
    t = _check_time(time)
    T = _check_period(period)
    w = metrics_window(t, T)
    t0 = float(t[-1]) - T
    return w, t[w] - t0, t0, T


# ---------------------------------------------------------------------------- periodic helpers
def _periodic_derivative(tau: np.ndarray, f: np.ndarray, T: float) -> np.ndarray:
    """Second-order central differences on the closed loop of window samples (uneven spacing)."""
    f = np.asarray(f, dtype=float)
    tp = np.concatenate(([tau[-1] - T], tau, [tau[0] + T]))
    fp = np.concatenate((f[-1:], f, f[:1]), axis=0)
    hm = (tp[1:-1] - tp[:-2])
    hp = (tp[2:] - tp[1:-1])
    if f.ndim > 1:
        hm = hm[:, None]
        hp = hp[:, None]
    return (hm**2 * fp[2:] - hp**2 * fp[:-2] + (hp**2 - hm**2) * fp[1:-1]) / (hm * hp * (hm + hp))


def _sublevel(a: np.ndarray, b: np.ndarray, strict: bool) -> tuple[np.ndarray, np.ndarray]:
    """On each segment u ∈ [0, 1] of the linear function (1−u) a + u b, the closure of the set where it
    is ≤ 0 (or < 0 if strict), as [lo, hi]; NaN where empty."""
    if strict:
        ina, inb = a < 0, b < 0
    else:
        ina, inb = a <= 0, b <= 0
    with np.errstate(divide="ignore", invalid="ignore"):
        u = a / (a - b)
    lo = np.full(a.shape, np.nan)
    hi = np.full(a.shape, np.nan)
    both = ina & inb
    lo[both], hi[both] = 0.0, 1.0
    leave = ina & ~inb
    lo[leave], hi[leave] = 0.0, u[leave]
    enter = ~ina & inb
    lo[enter], hi[enter] = u[enter], 1.0
    return lo, hi


def _stance_set(tau: np.ndarray, f: np.ndarray, g: np.ndarray | None, T: float):
    """Stance = {f ≤ 0} ∩ {g < 0} on the closed loop of samples, both interpolated linearly.

    Returns (measure, intervals) with intervals [start, end] in loop time, start in [0, T), end taken
    mod T (so end < start for an interval that wraps), or [[0, T]] for stance all round.
    """
    tc = np.concatenate((tau, [tau[0] + T]))
    h = np.diff(tc)
    fc = np.concatenate((f, f[:1]))
    lo, hi = _sublevel(fc[:-1], fc[1:], strict=False)
    if g is not None:
        gc = np.concatenate((g, g[:1]))
        lo2, hi2 = _sublevel(gc[:-1], gc[1:], strict=True)
        empty = np.isnan(lo) | np.isnan(lo2)
        lo, hi = np.maximum(lo, lo2), np.minimum(hi, hi2)  # NaN where either is empty
        lo[empty] = np.nan
        hi[empty] = np.nan
    valid = ~np.isnan(lo) & (hi >= lo)
    n = valid.size
    length = np.where(valid, (hi - lo) * h, 0.0)
    measure = float(length.sum())
    full = bool(np.all(valid) and np.all(lo == 0.0) and np.all(hi == 1.0))
    if full:
        return T, [[0.0, T]]
    # pieces joined to their predecessor at a node
    cont = np.zeros(n, dtype=bool)
    cont[1:] = valid[1:] & valid[:-1] & (hi[:-1] == 1.0) & (lo[1:] == 0.0)
    starts = np.flatnonzero(valid & ~cont)
    comps = []  # (first piece, last piece, length)
    for k, s in enumerate(starts):
        e = s
        stop = starts[k + 1] if k + 1 < starts.size else n
        while e + 1 < stop and cont[e + 1]:
            e += 1
        comps.append([int(s), int(e), float(length[s:e + 1].sum())])
    # periodic wrap: the last piece ends at the loop's end and the first begins at its start
    if (len(comps) > 1 and valid[0] and lo[0] == 0.0 and valid[-1] and hi[-1] == 1.0
            and comps[0][0] == 0 and comps[-1][1] == n - 1):
        last = comps.pop()
        comps[0] = [last[0], comps[0][1], last[2] + comps[0][2]]
    tiny = 1e-12 * T
    out = []
    for s, e, L in comps:
        if L <= tiny:
            continue
        start = (tc[s] + lo[s] * h[s]) % T
        end = (tc[e] + hi[e] * h[e]) % T
        out.append([float(start), float(end)])
    out.sort(key=lambda iv: iv[0])
    return measure, out


def stance_duration(interval, period: float) -> float:
    """Duration of a [touchdown, lift-off] interval under this module's convention: lift-off −
    touchdown, plus T when the interval wraps the window edge (lift-off < touchdown)."""
    td, lo = float(interval[0]), float(interval[1])
    d = lo - td
    return d if d > 0 else d + float(period)


def _nearest_offset(t: float, events: list[float], T: float) -> float | None:
    """Signed t − event to the nearest event on the periodic clock, in [−T/2, T/2)."""
    if not events:
        return None
    d = (t - np.asarray(events, dtype=float) + T / 2) % T - T / 2
    return float(d[np.argmin(np.abs(d))])


# --------------------------------------------------------------------------------------- metrics
@dataclass
class GaitMetrics:
    """Gait metrics of one run (see the module docstring for the conventions)."""

    duty_factor: float
    step_height: float
    stride_length: float
    depth_below_pivot: float | None
    foot_speed_min: float
    foot_speed_max: float
    foot_acceleration_max: float
    stance: list[list[float]]
    ground_tolerance: float
    stance_threshold: float  # the y (m) stance is measured against: min y or the ground line, + tol
    t_speed_min: float
    t_speed_max: float
    t_accel_max: float
    # signed instants relative to the nearest touchdown / lift-off, s (None without both events)
    t_speed_min_rel_touchdown: float | None = None
    t_speed_min_rel_liftoff: float | None = None
    t_speed_max_rel_touchdown: float | None = None
    t_speed_max_rel_liftoff: float | None = None
    t_accel_max_rel_touchdown: float | None = None
    t_accel_max_rel_liftoff: float | None = None
    # the speed trend into and out of the main stance's touchdown, m/s^2 (None without a touchdown)
    speed_rise_before_touchdown: float | None = None
    speed_drop_after_touchdown: float | None = None
    # stride / (duty factor * T), m/s: the foot covers its stride on the ground (None: never in stance)
    walking_speed: float | None = None
    period: float = field(default=float("nan"))

    def to_json(self) -> dict:
        """The metric names of docs/metrics.md (plus the timing and threshold keys); plain Python floats."""
        out = {}
        for key, value in asdict(self).items():
            if key == "stance":
                out[key] = [[float(a), float(b)] for a, b in value]
            else:
                out[key] = None if value is None else float(value)
        return out

    def scalars(self) -> dict:
        """The scalar metrics only (no `stance` list), e.g. for the columns of a sweep table; None
        becomes NaN."""
        return {k: (float("nan") if v is None else v) for k, v in self.to_json().items() if k != "stance"}


def _as_xy(a, n: int, what: str) -> np.ndarray:
    arr = np.asarray(a, dtype=float)
    if arr.shape != (n, 2):
        raise ValueError(f"{what} must have shape ({n}, 2), got {arr.shape}")
    return arr


def gait_metrics(time, position, velocity=None, acceleration=None, *, period: float, rule: GroundRule,
                 reference_y: float | None = None) -> GaitMetrics:
    """Gait metrics of the end-effector path over [t_end − T, t_end).

    `time` (N,), `position` (N, 2) in m; `velocity` and `acceleration` (N, 2) or None (then periodic
    central differences); `period` T in s; `rule` the ground rule; `reference_y` the y of the
    reference joint for the depth below pivot (None: depth is None).
    """
    t = _check_time(time)
    n = t.size
    pos = _as_xy(position, n, "position")
    vel = None if velocity is None else _as_xy(velocity, n, "velocity")
    acc = None if acceleration is None else _as_xy(acceleration, n, "acceleration")
    if not isinstance(rule, GroundRule):
        raise ValueError(f"rule must be a GroundRule, got {type(rule).__name__}")
    w, tau, t0, T = _window(t, period)

    p = pos[w]
    if not np.all(np.isfinite(p)):
        raise ValueError("position holds non-finite values in the metrics window")
    v = _periodic_derivative(tau, p, T) if vel is None else vel[w]
    a = _periodic_derivative(tau, v, T) if acc is None else acc[w]
    if not (np.all(np.isfinite(v)) and np.all(np.isfinite(a))):
        raise ValueError("velocity or acceleration holds non-finite values in the metrics window")

    x, y = p[:, 0], p[:, 1]
    stride = float(x.max() - x.min())
    y_min = float(y.min())
    height = float(y.max() - y_min)
    tol = rule.tolerance_for(height)
    base = y_min if rule.ground_line is None else float(rule.ground_line)
    threshold = base + tol

    g = None
    if rule.stance_direction is not None:
        sign = 1.0 if rule.stance_direction == "+x" else -1.0
        g = -sign * v[:, 0]  # stance needs g < 0
    measure, loop_intervals = _stance_set(tau, y - threshold, g, T)
    duty = min(max(measure / T, 0.0), 1.0)
    stance = [[t0 + s, t0 + e] for s, e in loop_intervals]
    whole = len(loop_intervals) == 1 and loop_intervals[0] == [0.0, T]
    touchdowns = [] if whole else [iv[0] for iv in loop_intervals]
    liftoffs = [] if whole else [iv[1] for iv in loop_intervals]

    speed = np.hypot(v[:, 0], v[:, 1])
    accel = np.hypot(a[:, 0], a[:, 1])
    i_min, i_max, i_acc = int(np.argmin(speed)), int(np.argmax(speed)), int(np.argmax(accel))

    def rel(i: int, events: list[float]) -> float | None:
        return _nearest_offset(float(tau[i]), events, T)

    rise, drop = _speed_change_at_touchdown(tau, speed, T, loop_intervals) if touchdowns else (None, None)

    return GaitMetrics(
        duty_factor=float(duty),
        step_height=height,
        stride_length=stride,
        depth_below_pivot=None if reference_y is None else float(reference_y) - y_min,
        foot_speed_min=float(speed[i_min]),
        foot_speed_max=float(speed[i_max]),
        foot_acceleration_max=float(accel[i_acc]),
        stance=stance,
        ground_tolerance=float(tol),
        stance_threshold=float(threshold),
        t_speed_min=float(t[w][i_min]),
        t_speed_max=float(t[w][i_max]),
        t_accel_max=float(t[w][i_acc]),
        t_speed_min_rel_touchdown=rel(i_min, touchdowns),
        t_speed_min_rel_liftoff=rel(i_min, liftoffs),
        t_speed_max_rel_touchdown=rel(i_max, touchdowns),
        t_speed_max_rel_liftoff=rel(i_max, liftoffs),
        t_accel_max_rel_touchdown=rel(i_acc, touchdowns),
        t_accel_max_rel_liftoff=rel(i_acc, liftoffs),
        speed_rise_before_touchdown=rise,
        speed_drop_after_touchdown=drop,
        walking_speed=walking_speed(stride, duty, T),
        period=T,
    )


def _main_stance(intervals: list[list[float]], T: float) -> tuple[float, float, float]:
    """(touchdown, stance duration, swing duration) of the longest stance interval, in loop time; the
    swing is the gap from the lift-off before it."""
    durations = [stance_duration(iv, T) for iv in intervals]
    k = int(np.argmax(durations))
    td = intervals[k][0]
    before = intervals[k - 1][1]  # the previous interval's lift-off (itself when there is one)
    swing = (td - before) % T
    return td, durations[k], swing if swing > 0 else T - durations[k]


def _speed_change_at_touchdown(tau: np.ndarray, speed: np.ndarray, T: float,
                               intervals: list[list[float]]) -> tuple[float | None, float | None]:
    """(rise, drop): the mean d|v|/dt over the last 20 % of the swing before the main touchdown, and
    the mean -d|v|/dt over the first 20 % of the stance after it. None where that phase has no
    duration (a stance of one instant, or one that leaves no swing): there is nothing to average."""
    td, t_st, t_sw = _main_stance(intervals, T)
    at_td = _loop_value(tau, speed, T, td)
    rise = (at_td - _loop_value(tau, speed, T, td - 0.2 * t_sw)) / (0.2 * t_sw) if t_sw > 0 else None
    drop = (at_td - _loop_value(tau, speed, T, td + 0.2 * t_st)) / (0.2 * t_st) if t_st > 0 else None
    return rise, drop


def _loop_value(tau: np.ndarray, f: np.ndarray, T: float, t: float) -> float:
    """The closed-loop linear interpolant of the window samples at loop time t (any real t)."""
    tc = np.concatenate((tau, [tau[0] + T]))
    fc = np.concatenate((f, f[:1]))
    return float(np.interp(tau[0] + (t - tau[0]) % T, tc, fc))


def _loop_integral(tau: np.ndarray, f: np.ndarray, T: float, start: float, end: float) -> float:
    """∫ of the closed-loop linear interpolant over [start, end] on the periodic clock (end < start:
    the interval wraps; end − start = T: the whole period), exactly."""
    tc = np.concatenate((tau, [tau[0] + T]))
    fc = np.concatenate((f, f[:1]))
    h = np.diff(tc)
    F = np.concatenate(([0.0], np.cumsum(0.5 * (fc[:-1] + fc[1:]) * h)))

    def G(t: float) -> float:  # ∫ from tau[0] to t, t in [tau[0], tau[0] + T]
        k = int(np.clip(np.searchsorted(tc, t, side="right") - 1, 0, len(h) - 1))
        u = (t - tc[k]) / h[k]
        return float(F[k] + h[k] * (fc[k] * u + 0.5 * (fc[k + 1] - fc[k]) * u * u))

    length = end - start if 0 <= end - start <= T else (end - start) % T
    a = tau[0] + (start - tau[0]) % T
    b = a + length
    if b <= tc[-1]:
        return G(b) - G(a)
    return (F[-1] - G(a)) + G(b - T)


def driver_metrics(time, effort, power, *, period: float, stance: list[list[float]] | None = None) -> dict:
    """Effort and power of one driver over [t_end − T, t_end).

    Keys: `effort_peak` (max |effort|), `effort_peak_signed` (the effort at that sample),
    `t_effort_peak`, `power_mean` (time average of the closed-loop linear interpolant),
    `power_mean_positive` and `power_mean_negative` (time averages of max(P, 0) and min(P, 0) of that
    interpolant, integrated exactly; they sum to `power_mean`), and `effort_mean_stance`,
    `effort_mean_swing`: the effort's time average over the stance intervals `stance` (as
    `gait_metrics` gives them, absolute time) and over the rest of the period (None when that part
    is empty, or without `stance`). Plain Python floats.
    """
    t = _check_time(time)
    eff = np.asarray(effort, dtype=float)
    pw = np.asarray(power, dtype=float)
    if eff.shape != t.shape or pw.shape != t.shape:
        raise ValueError(f"effort and power must have shape {t.shape}, got {eff.shape} and {pw.shape}")
    w, tau, t0, T = _window(t, period)
    e, P = eff[w], pw[w]
    if not (np.all(np.isfinite(e)) and np.all(np.isfinite(P))):
        raise ValueError("effort or power holds non-finite values in the metrics window")
    i = int(np.argmax(np.abs(e)))
    h = np.diff(np.concatenate((tau, [tau[0] + T])))
    p0, p1 = P, np.concatenate((P[1:], P[:1]))
    pos = np.where((p0 >= 0) & (p1 >= 0), 0.5 * (p0 + p1) * h, 0.0)
    mixed = (p0 >= 0) != (p1 >= 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        top = np.maximum(p0, p1)
        tri = 0.5 * top**2 / (np.abs(p0) + np.abs(p1)) * h
    pos = np.where(mixed, tri, pos)
    total = float(np.sum(0.5 * (p0 + p1) * h))
    positive = float(pos.sum())
    mean_stance = mean_swing = None
    if stance is not None:
        on = min(sum(stance_duration(iv, T) for iv in stance), T)
        integral = sum(_loop_integral(tau, e, T, a - t0, a - t0 + stance_duration([a, b], T)) for a, b in stance)
        whole = _loop_integral(tau, e, T, 0.0, T)
        mean_stance = integral / on if on > 0 else None
        mean_swing = (whole - integral) / (T - on) if on < T else None
    return {
        "effort_peak": float(abs(e[i])),
        "effort_peak_signed": float(e[i]),
        "t_effort_peak": float(t[w][i]),
        "power_mean": total / T,
        "power_mean_positive": positive / T,
        "power_mean_negative": (total - positive) / T,
        "effort_mean_stance": mean_stance,
        "effort_mean_swing": mean_swing,
    }


def walking_speed(stride: float, duty_factor: float, period: float) -> float | None:
    """v = stride / (duty factor · T): the foot covers the stride on the ground in the stance time
    (docs/metrics.md, a reading). None when the duty factor or stride is zero."""
    if duty_factor <= 0 or stride <= 0:
        return None
    return float(stride) / (float(duty_factor) * _check_period(period))


def specific_resistance(power_mean_positive: float, total_mass: float, stride: float, duty_factor: float,
                        period: float, g: float = 9.81) -> float | None:
    """P / (m g v) with P the mean positive power, m the total mass and v = stride / (duty · T).

    None when the walking speed is undefined (duty factor or stride zero). ValueError for a
    non-positive mass or g.
    """
    m = _finite_number(total_mass, "total mass")
    gg = _finite_number(g, "g")
    if m <= 0 or gg <= 0:
        raise ValueError(f"total mass and g must be > 0, got {m:g} kg and {gg:g} m/s^2")
    v = walking_speed(stride, duty_factor, period)
    if v is None:
        return None
    return float(power_mean_positive) / (m * gg * v)
