"""How a run is made: one tree of settings, each default written once here and merged once.

The layers, lowest first:

1. `DEFAULTS`, below;
2. the mechanism file's `analysis:` block (`spec.schema.Analysis`, whose field defaults are these;
   the compiled model holds it as `model.analysis`, a `Settings` in SI);
3. a targets file's `run:` block (`spec.targets.RunSettings`), and for fit's search runs its
   `search.dt`;
4. the command line, or the Python API's keyword arguments.

Every layer above the file is a `RunOptions`: the same fields, each None where that layer leaves it
to the one below. `Settings.merged(*layers)` applies them in order, once, where a run starts
(`simulation.run.execute`). One rule holds across layers: a layer that sets Baumgarte's alpha but not
beta sets beta back to its default, sqrt(2 alpha), so a beta written for another alpha never stays.

The solver tolerances of the kinematic Newton iterations (`core.kinematics.KinematicSettings`) are
not in this tree: no file, targets file or option sets them; they are constants of the solver.

This module is plain Python (no pydantic, no numpy), so the command line can show the lists below in
its help without loading either.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

ANALYSES = ("kinematic", "inverse", "dynamic")
INTEGRATORS = ("euler", "semi-implicit-euler", "rk4", "RK45", "DOP853", "Radau", "BDF", "LSODA")
FIXED_STEP = INTEGRATORS[:3]  # the rest are scipy's adaptive methods
LINEAR_SOLVERS = ("auto", "dense", "sparse")
# the position solver of kinematic and inverse runs: the closed-form one where the mechanism decomposes
# (auto), or either, forced (core.kinematics.kinematic_method)
KINEMATICS = ("auto", "constructive", "newton")
# the datasets a run keeps: every one of docs/results-format.md (all), or (motion, a sweep member's
# default) all but the body rates and the joint reactions, half a run's bytes that no command reads
STORES = ("all", "motion")
STANDARD_GRAVITY = 9.81  # m/s^2, downwards, where the file gives no gravity


def baumgarte_beta(alpha: float, beta: float | None) -> float:
    """Baumgarte's beta: as given, else sqrt(2 alpha) (critical damping of the constraint error)."""
    return math.sqrt(2.0 * alpha) if beta is None else beta


@dataclass(frozen=True)
class RunOptions:
    """One layer of settings above the mechanism file (a targets file's `run:` block, the command
    line, the API's keywords): None leaves a field to the layers below."""

    analysis: str | None = None
    t_end: float | None = None
    dt: float | None = None
    integrator: str | None = None
    alpha: float | None = None
    beta: float | None = None
    rtol: float | None = None
    atol: float | None = None
    linear_solver: str = "auto"  # "auto" is the default and leaves the choice to the solver
    kinematics: str = "auto"  # the position solver of kinematic and inverse runs (KINEMATICS)
    store: str = "all"  # the datasets a run keeps (STORES); recorded as the run attribute `store`

    def validate(self) -> RunOptions:
        """Refuse values that make no sense, before anything runs (UsageError, exit code 2)."""
        from horseleg_cli.errors import UsageError

        for name in ("t_end", "dt", "rtol", "atol"):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and v > 0):
                raise UsageError(f"--{name.replace('_', '-')} must be a positive finite number (got {v})")
        for name in ("alpha", "beta"):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and v >= 0):
                raise UsageError(f"--{name} must be a finite number >= 0 (got {v})")
        for name, allowed in (("analysis", ANALYSES), ("integrator", INTEGRATORS), ("linear_solver", LINEAR_SOLVERS),
                              ("kinematics", KINEMATICS), ("store", STORES)):
            v = getattr(self, name)
            if v is not None and v not in allowed:
                raise UsageError(f"unknown --{name.replace('_', '-')} '{v}' (allowed: {', '.join(allowed)})")
        return self

    def given(self) -> dict[str, Any]:
        """The fields this layer sets, for the run's attributes (`option.<name>`)."""
        return {k: v for k, v in dataclasses.asdict(self).items()
                if v is not None and not (k in ("linear_solver", "kinematics") and v == "auto") and k != "store"}

    def over(self, below: RunOptions) -> RunOptions:
        """This layer on top of `below`: one layer that sets what either sets, this one winning."""
        return dataclasses.replace(below, **self._fields())

    def _fields(self) -> dict[str, Any]:
        """The fields this layer sets on the layers below: its own, and beta back to its default
        when it sets alpha alone."""
        own = self.given()
        if "alpha" in own and "beta" not in own:
            own["beta"] = None
        return own


@dataclass(frozen=True)
class Settings:
    """Every setting of one run, resolved, in SI. `t_end` None: one period of the first rotational
    driver, else 1 s (the run decides, knowing its drivers); `gravity` in m/s^2 (the compiled model's
    is always given: the file's, or (0, -STANDARD_GRAVITY))."""

    analysis: str = "kinematic"
    t_end: float | None = None
    dt: float = 1e-3
    integrator: str = "rk4"
    alpha: float = 15.0
    beta: float | None = None
    rtol: float = 1e-8
    atol: float = 1e-10
    linear_solver: str = "auto"
    kinematics: str = "auto"
    # (x, y); the compiled model's is a read-only numpy array, which the solvers compute with, so
    # comparing two Settings leaves it out
    gravity: Any = field(default=None, compare=False)

    @property
    def beta_value(self) -> float:
        return baumgarte_beta(self.alpha, self.beta)

    def merged(self, *layers: RunOptions) -> Settings:
        """These settings with `layers` on top, in order (the last wins)."""
        out = self
        for layer in layers:
            out = dataclasses.replace(out, **layer._fields())
        return out


DEFAULTS = Settings()
