"""Kinematic runs of fully driven mechanisms: `solve_kinematics` gives positions, velocities,
accelerations (and with gravity the multipliers of inverse dynamics) at every sample, by the
closed-form solver where the mechanism decomposes into dyads (`core.constructive`) and by
Newton-Raphson otherwise (`core.newton`), or by either when asked (`METHODS`). Both give the same
samples to 1e-12 of their size and stop with the same status at the same sample.

The assembly, the continuation to t = 0 and the time grid are Newton's (`core.newton`), named here
too, as is what the callers of a kinematic run use of it (settings, driver descriptions), so that
a caller of the kinematic analysis has one module to import.
"""

from __future__ import annotations

import numpy as np

from horseleg_cli.core.constructive import ConstructiveSolver
from horseleg_cli.core.data import Trajectory
from horseleg_cli.core.newton import (
    BatchSolution,
    KinematicRun,
    KinematicSettings,
    Progress,
    assemble_reference,
    batch_rates,
    continue_drivers,
    describe_drivers,
    hermite,
    initial_position,
    newton,
    require_fully_driven,
    solve_batch,
    solve_rates,
    solve_run,
    time_grid,
)
from horseleg_cli.core.workspace import Workspace, workspace_for
from horseleg_cli.model.functions import DriverFunctions

__all__ = ["METHODS", "BatchSolution", "KinematicRun", "KinematicSettings", "Progress", "assemble_reference",
           "batch_rates", "continue_drivers", "describe_drivers", "hermite", "initial_position", "kinematic_method",
           "newton", "require_fully_driven", "solve_batch", "solve_kinematics", "solve_rates", "time_grid"]

METHODS = ("auto", "constructive", "batched", "sequential")  # batched and sequential are Newton's


def kinematic_method(model, ws: Workspace | None = None, requested: str = "auto"):
    """Which solver a kinematic run of `model` gets, and why: ("constructive" | "newton", the
    decomposition, or the `NotDecomposable` saying which joint stopped it). "auto" takes the
    closed-form solver whenever the model decomposes; "newton" (or "batched", "sequential") and
    "constructive" are the user's choice."""
    d = workspace_for(model, ws).decomposition
    if requested in ("newton", "batched", "sequential"):
        return "newton", d
    if requested == "constructive":
        return "constructive", d
    return ("constructive" if d.decomposable else "newton"), d


def solve_kinematics(
    model,
    ws: Workspace | None,
    times: np.ndarray,
    functions: DriverFunctions | None = None,
    settings: KinematicSettings | None = None,
    progress: Progress | None = None,
    q_start: np.ndarray | None = None,
    chunk: int = 1024,
    method: str = "auto",
    gravity: np.ndarray | None = None,
) -> Trajectory:
    """Positions, velocities and accelerations at every time in `times`; with `gravity`, also the
    multipliers of inverse dynamics (traj.lam: Phi_q^T lambda = Q - M qdd). `ws`: the model's
    workspace (None: one for this call).

    method "auto" (the default): "constructive" when the model has a closed-form decomposition (the
    workspace's `decomposition`), else "batched" (`kinematic_method`). "constructive": the
    closed-form solver, every sample at once, with Newton's stops and residual guard; the body
    angles continue from `q_start` (the pose at times[0]) when given, else from the reference pose;
    ModelError when the model does not decompose. "batched" and "sequential": Newton-Raphson
    (`newton.solve_run`, from `q_start` or the continued assembly; `chunk` samples per batch).
    `settings`: the solvers' tolerances and thresholds (default `KinematicSettings()`)."""
    if method not in METHODS:
        raise ValueError(f"unknown kinematic method '{method}' (allowed: {', '.join(METHODS)})")
    require_fully_driven(model)
    ws = workspace_for(model, ws)
    settings = settings or KinematicSettings()
    if method == "constructive" or (method == "auto" and kinematic_method(model, ws)[0] == "constructive"):
        return ConstructiveSolver(model, ws.decomposition, settings, ws).solve(
            times, functions, progress, q_start=q_start, gravity=gravity)
    return solve_run(model, ws, times, functions, settings, progress, q_start, chunk,
                     "batched" if method == "auto" else method, gravity)
