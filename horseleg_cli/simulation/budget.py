"""Budgets: how much work a command may start, checked before anything is allocated.

A run's size is known before it starts: its samples (the time grid, t_end / dt), the values each
sample holds (about 18 per body, 6 per named point, 7 per driver, plus the multipliers), hence the
memory its results take; a sweep's size is the product of its axes; a model's size is its number of
bodies (the dense rank check of `validate` and the dense Newton steps grow with its cube). What
exceeds a budget is refused with exit 2 and the numbers, and an option raises the budget:

| budget | default | option |
|---|---|---|
| samples of one run | 2,000,000 | `--max-samples` |
| memory of one run's results | 4 GiB | `--max-memory` |
| runs of one sweep | 10,000 | `--max-runs` |
| moving bodies of one model | 500 | `--max-bodies` |
| candidates one fit evaluates, over all its stages | 100,000 | `--max-evaluations` |

A fit's work is its candidates: it never starts a batch (a generation of differential evolution,
a finite-difference Jacobian of the polish, a compass step) that would take it past the budget, and
a search whose first batch alone exceeds it is refused before anything runs, as is a population
whose candidates would not fit in the memory budget.

The limits in force are process state (`current()`), set by the command (`limits(...)`) and handed
to each worker process, so `execute()` checks every run where it runs, without a parameter.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

from horseleg_cli.errors import BudgetError

GiB = 1024**3


@dataclass(frozen=True)
class Budget:
    max_samples: int = 2_000_000
    max_memory: int = 4 * GiB  # bytes
    max_runs: int = 10_000
    max_bodies: int = 500
    max_evaluations: int = 100_000


_current = Budget()


def current() -> Budget:
    return _current


def use(budget: Budget) -> None:
    """Set the limits of this process (a worker takes its leader's)."""
    global _current
    _current = budget


@contextmanager
def limits(budget: Budget) -> Iterator[Budget]:
    previous = current()
    use(budget)
    try:
        yield budget
    finally:
        use(previous)


_SIZE_RE = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:[eE][+-]?[0-9]+)?)\s*([kmgt]?)(i?b)?\s*$", re.IGNORECASE)


def parse_size(text: str, option: str = "--max-memory") -> int:
    """'4G', '512M', '2.5GiB', '1e9' -> bytes (K, M, G, T are powers of 1024)."""
    m = _SIZE_RE.match(str(text))
    if not m:
        raise BudgetError(f"{option}: '{text}' is not a size (e.g. 8G, 512M, or a number of bytes)")
    value = float(m.group(1)) * 1024 ** " kmgt".index((m.group(2) or " ").lower())
    if not (math.isfinite(value) and value > 0):
        raise BudgetError(f"{option}: '{text}' must be a positive size")
    return int(value)


def positive_count(value: int, option: str) -> int:
    if value < 1:
        raise BudgetError(f"{option} must be at least 1 (got {value})")
    return value


def bytes_text(n: float) -> str:
    if not math.isfinite(n):
        return "an unbounded amount"
    for unit, scale in (("TiB", 1024**4), ("GiB", GiB), ("MiB", 1024**2), ("KiB", 1024)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n:.0f} bytes"


def count_text(n: float) -> str:
    if not math.isfinite(n):
        return "more than 1e308"
    return f"{n:,.0f}" if n < 1e15 else f"{n:.3g}"


def samples_of(t_end: float, dt: float) -> float:
    """Samples of the time grid 0, dt, 2 dt, ..., t_end (an upper bound: the grid has a short last
    step when t_end is not a whole number of steps). A float, so 1e300 / 1e-9 is inf, not an error."""
    steps = t_end / dt
    return math.ceil(steps) + 1.0 if steps < 1e15 else steps + 1.0


def values_per_sample(model) -> int:
    """Numbers a run holds per sample, in its trajectory and in its results datasets together."""
    nb, npts, nd = model.n_bodies, len(model.point_names), model.functions.count
    return 18 * nb + 6 * npts + 7 * nd + 2 * model.pins.count + 3 * model.sliders.count + model.n_rows + 6


def check_bodies(n_bodies: int, file: str) -> None:
    b = current()
    if n_bodies > b.max_bodies:
        raise BudgetError(
            f"{file}: {n_bodies:,} moving bodies, more than the budget of {b.max_bodies:,} "
            f"(the constraint checks are dense: {3 * n_bodies:,} coordinates); --max-bodies raises it"
        )


def check_runs(n_runs: float) -> None:
    b = current()
    if n_runs > b.max_runs:
        raise BudgetError(
            f"the sweep has {count_text(n_runs)} combinations, more than the budget of {b.max_runs:,} runs; "
            "--max-runs raises it"
        )


def check_run(model, t_end: float, dt: float) -> None:
    """Refuse a run whose samples or memory exceed the budget, before its time grid exists."""
    b = current()
    check_bodies(model.n_bodies, model.name)
    n = samples_of(t_end, dt)
    if n > b.max_samples:
        raise BudgetError(
            f"the run asks for {count_text(n)} samples (t_end {t_end:g} s at dt {dt:g} s), more than the budget "
            f"of {b.max_samples:,}; --max-samples raises it, or take a larger --dt or a shorter --t-end"
        )
    per = values_per_sample(model)
    need = 8.0 * n * per
    if need > b.max_memory:
        raise BudgetError(
            f"the run's results would take about {bytes_text(need)} of memory ({count_text(n)} samples x {per} "
            f"values), more than the budget of {bytes_text(b.max_memory)}; --max-memory raises it, or take a "
            "larger --dt or a shorter --t-end"
        )


# What one fit candidate costs the leader besides its numbers (its objects, its key, its row in scipy's
# arrays), and how many batches of them it holds at once (`fit.search.Evaluator`: the batch it
# evaluates and the two before it). Measured on the README's four-bar (66 residuals, 5 parameters): a
# peak of 3,010 bytes per candidate of a batch, 3 x (512 + 8 x 71) = 3,240 here.
CANDIDATE_BYTES = 512
CANDIDATE_COPIES = 3


def check_evaluations(first: int, limit: int, what: str) -> None:
    """Refuse a search whose first batch, `first` candidates that must be evaluated together, is
    more than the `limit` of evaluations."""
    if first > limit:
        raise BudgetError(
            f"{what}: {first:,} evaluations before it can stop, more than the budget of {limit:,}; "
            "--max-evaluations raises it, or lower search.popsize"
        )


def check_candidates(population: int, values: int, what: str) -> None:
    """Refuse a population of `population` candidates of `values` numbers each (residuals and
    parameters) that would take more than the memory budget."""
    b = current()
    need = float(CANDIDATE_COPIES) * population * (CANDIDATE_BYTES + 8.0 * values)
    if need > b.max_memory:
        raise BudgetError(
            f"{what}: its candidates would take about {bytes_text(need)} of memory ({count_text(population)} "
            f"candidates of {values:,} numbers, {CANDIDATE_COPIES} batches held), more than the budget of "
            f"{bytes_text(b.max_memory)}; --max-memory raises it, or lower search.popsize"
        )
