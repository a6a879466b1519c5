"""Does the mechanism complete its cycle? `validate` asks this by default (`--pose-only` skips it).

A linkage can assemble at its reference pose and still lock up part-way round (a crank that cannot
turn fully, a dead point at some L3 level). So the whole cycle is run at a coarse step, one crank
period (else the file's analysis duration), at every combination of the distance drivers' named
levels, and the first stop is reported with its joints and driver values.

`check_full_cycle` is the one entry point. Each cycle is an ordinary kinematic run
(`simulation.run.execute`, so the batched solver with its sequential fallback, and the messages of
`simulate`), all of them on the model the caller compiled and one workspace (one parse, one LU plan).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field

from horseleg_cli.core.workspace import Workspace, workspace_for
from horseleg_cli.errors import RunInterrupted
from horseleg_cli.model.compile import Model
from horseleg_cli.simulation.run import RunOptions, RunRequest, execute, period_of, resolve_drivers
from horseleg_cli.spec.load import Override

STEPS_PER_CYCLE = 360  # one degree of crank per step


@dataclass
class CycleResult:
    """One driver-level combination's cycle: `status` "ok" or why it stopped (lockup, ...)."""

    levels: tuple[tuple[str, str], ...]
    status: str
    message: str = ""
    details: list[str] = field(default_factory=list)
    t_end: float = 0.0
    samples: int = 0

    @property
    def label(self) -> str:
        return levels_label(self.levels)


def levels_label(levels) -> str:
    """Driver levels ((name, level) pairs, or a mapping) as text: "L3=min, L4=max"."""
    return ", ".join(f"{d}={lv}" for d, lv in dict(levels).items()) or "the file's driver settings"


def level_combinations(model: Model) -> list[tuple[tuple[str, str], ...]]:
    """Every combination of the named levels of the drivers that declare them ([()] if none)."""
    axes = [[(d.name, lv) for lv in d.levels] for d in model.drivers if d.levels]
    return [tuple(c) for c in itertools.product(*axes)]


def check_full_cycle(
    model: Model, text: str, file: str, overrides: Sequence[Override] = (), steps: int = STEPS_PER_CYCLE,
    workspace: Workspace | None = None,
) -> list[CycleResult]:
    """Run the cycle at every level combination (kinematically, `steps` samples a cycle), every one in
    `workspace` (None: one made here for them all). Empty when the mechanism is not fully driven
    (only a dynamic run can move it). A stop signal stops the check (RunInterrupted): part of a
    cycle tells nothing."""
    if model.mobility_after_drivers != 0 or not model.drivers:
        return []
    ws = workspace_for(model, workspace)
    results = []
    for levels in level_combinations(model):
        functions, _ = resolve_drivers(model, levels)
        period = period_of(model, functions)
        t_end = period if period is not None else (model.analysis.t_end or 1.0)
        options = RunOptions(analysis="kinematic", t_end=t_end, dt=t_end / steps)
        try:
            outcome = execute(RunRequest(text, file, 0, "cycle", options, tuple(overrides), levels), workspace=ws,
                              keep_stopped=False)
        except KeyboardInterrupt:
            raise RunInterrupted(f"{file}: the cycle check was interrupted") from None
        results.append(
            CycleResult(levels, outcome.status, outcome.message, list(outcome.details), t_end, len(outcome.trajectory))
        )
    return results
