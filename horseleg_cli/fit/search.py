"""`horseleg fit`: choose the free fields of a mechanism file (the targets file's `parameters`) so that
it meets the targets `check` evaluates, under hard constraints. Nothing here prints or writes files;
the CLI reports and writes the fitted file.

The problem. Minimise cost(x) = sum of weight * r^2 over the targets (`check.evaluate`, the same numbers
`check` reports) over the box of the parameter bounds, subject to the constraints: at every
constraint level a candidate assembles and turns its crank through a whole period (status ok), its
conditioning (the smallest sigma_min / sigma_max of the scaled constraint Jacobian over the run)
stays above a floor, and named points stay above the end effector's lowest point.

Constraints are not weights. Differential evolution sees g = cost / (1 + cost), below 1, for a
feasible candidate and 2 + violation for an infeasible one: g is an increasing function of the
cost, so DE's comparisons among feasible candidates are those of the cost itself, and every
infeasible candidate ranks below every feasible one (among themselves, by how far they miss). The
least-squares polish keeps only feasible points, and the better of DE's best and the polished point
is kept.

Stages run in order; each varies some parameters against some targets and starts from the design
the stages before it left (`stages` in the targets file; without it, one stage does everything).

Determinism. A candidate's evaluation is a pure function of its parameter vector (its runs are
simulated in memory from the parsed file, nothing is shared between candidates), DE draws from a
generator seeded by (seed, stage), and a generation is evaluated as one batch whose results come back
in candidate order. So the same seed gives the same fit, serially, over `--jobs` processes or on a
Dask cluster.
"""

from __future__ import annotations

import copy
import dataclasses
import inspect
import itertools
import math
import time as _time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from horseleg_cli.check.evaluate import (
    CheckPlan,
    Evaluation,
    FilePlan,
    RunData,
    plan_check,
    residual_count,
    run_plans,
)
from horseleg_cli.check.evaluate import cost as targets_cost
from horseleg_cli.core.workspace import Workspace
from horseleg_cli.errors import FitInterrupted, HorselegError, ModelError, SpecError
from horseleg_cli.model.compile import compile_model
from horseleg_cli.simulation import budget
from horseleg_cli.simulation.run import RunOptions, RunRequest, execute, solve_alike
from horseleg_cli.simulation.sweep import without_samples
from horseleg_cli.spec import targets as T
from horseleg_cli.spec.load import Override, parse_spec, suggest, validate_data
from horseleg_cli.spec.rewrite import RewriteError, normalise, number_span, rewrite_numbers, value_at, with_header
from horseleg_cli.spec.source import Path, SourceMap, load_yaml

VIOLATIONS = ("assembly", "cycle", "conditioning", "clearance")
INFEASIBLE = 2.0  # DE's value of an infeasible candidate is INFEASIBLE + violation; a feasible one's is < 1
FD_STEP = 1e-6  # the polish's finite-difference step, as a fraction of each parameter's range


# ---------------------------------------------------------------------------------- the plan
@dataclass(frozen=True)
class Parameter:
    """A field the fit writes: free (with bounds) or tied to a free one (value = scale * it + offset)."""

    path: str  # as the targets file writes it (a --set path)
    key: Path  # its normalised path in the mechanism file's data
    start: float  # the value the file writes
    where: str  # the targets file's line of it
    low: float = -math.inf
    high: float = math.inf
    source: int = -1  # a tied field: the index of the free parameter it follows
    scale: float = 1.0
    offset: float = 0.0


@dataclass(frozen=True)
class StagePlan:
    name: str
    settings: T.SearchSettings
    free: tuple[int, ...]  # indices into FitPlan.free
    targets: tuple[int, ...]  # indices into FitPlan.check.targets


@dataclass
class FitPlan:
    """Everything resolved once: the parsed file, the targets' plan, the parameters, the stages and
    the constraint levels."""

    file: str
    text: str
    data: Any
    smap: SourceMap
    check: CheckPlan
    source: T.LoadedTargets
    free: list[Parameter]
    tied: list[Parameter]
    stages: list[StagePlan]
    constraint_drivers: list[tuple[tuple[str, str], ...]]
    constraint_analysis: str | None
    length_unit: float  # m per unit of the file
    size: float  # the mechanism's characteristic size, m
    end_effector: str | None
    warnings: list[str] = field(default_factory=list)

    @property
    def constraints(self) -> T.Constraints:
        return self.source.spec.constraints

    def values(self, free_values: Sequence[float]) -> dict[str, float]:
        """Every written field (free, then tied) for a vector of free values."""
        out = {p.path: float(v) for p, v in zip(self.free, free_values, strict=True)}
        for t in self.tied:
            out[t.path] = t.scale * float(free_values[t.source]) + t.offset
        return out


def plan_fit(text: str, file: str, source: T.LoadedTargets) -> FitPlan:
    """Check the targets against the mechanism (as `check` does: names, metrics, parameters,
    references, assembly of the start) and resolve what fit adds: each parameter's value in the
    file, the bounds around it, the stages and the constraint levels. SpecError (exit 4) with the
    targets file's lines; ModelError (exit 5) when the start does not assemble."""
    check = plan_check(text, file, [source])
    spec = source.spec
    if not spec.free_parameters():
        where = source.where(("parameters",) if spec.parameters else ())
        raise SpecError(source.file, [(where, "fit needs free parameters: add `parameters:` with --set paths and "
                                       "[low, high] bounds, e.g. `bodies.crank.length: [0.08, 0.12]`")])
    data, smap = load_yaml(text, file)
    problems: list[tuple[str, str]] = []
    free: list[Parameter] = []
    tied_forms: list[tuple[str, Path, float, str, T.TiedParameter]] = []
    seen: dict[Path, str] = {}
    for path, form in spec.parameters.items():
        where = source.where(("parameters", path))
        try:
            key = normalise(data, Override(path, 0).parts)
            number_span(text, smap.marks, key)
        except RewriteError as exc:
            problems.append((where, f"parameter {path}: {exc}; fit writes each fitted number where the file "
                             f"writes it, so the file must give a number there"))
            continue
        if key in seen:
            problems.append((where, f"parameter {path} is the same field as {seen[key]}"))
            continue
        seen[key] = path
        start = float(value_at(data, key))
        if isinstance(form, T.TiedParameter):
            tied_forms.append((path, key, start, where, form))
            continue
        low, high = form
        if not low <= start <= high:
            problems.append((where, f"parameter {path}: the file's value {start:g} ({smap.where(key)}) is outside "
                             f"the bounds [{low:g}, {high:g}]; the fit starts from the file"))
        free.append(Parameter(path, key, start, where, float(low), float(high)))
    if problems:
        raise SpecError(source.file, problems)
    index = {p.path: i for i, p in enumerate(free)}
    tied = [Parameter(path, key, start, where, source=index[form.same_as], scale=form.scale, offset=form.offset)
            for path, key, start, where, form in tied_forms]
    warnings = []
    for t in tied:
        follows = t.scale * free[t.source].start + t.offset
        if not math.isclose(follows, t.start, rel_tol=1e-12, abs_tol=1e-15):
            warnings.append(f"{t.where}: {t.path} is {t.start:g} in the file but its tie gives {follows:g}; "
                            "the fit starts from the tied value")
    stages = _plan_stages(spec, source, check, free)
    model = compile_model(parse_spec(text, file))
    drivers = _constraint_drivers(spec.constraints, model)
    analysis = "kinematic" if model.mobility_after_drivers == 0 else None
    return FitPlan(file, text, data, smap, check, source, free, tied, stages, drivers, analysis,
                   model.units.length, model.length_scale, model.end_effector, warnings)


def _plan_stages(spec: T.Expectations, source: T.LoadedTargets, check: CheckPlan,
                 free: list[Parameter]) -> list[StagePlan]:
    names = [pt.name for pt in check.targets]
    paths = [p.path for p in free]
    out, problems = [], []
    for i, st in enumerate(spec.stages or [None]):
        if st is None:
            out.append(StagePlan("fit", spec.search, tuple(range(len(free))), tuple(range(len(names)))))
            continue
        chosen = tuple(paths.index(p) for p in st.parameters) if st.parameters else tuple(range(len(free)))
        targets = []
        for j, name in enumerate(st.targets or names):
            if name in names:
                targets.append(names.index(name))
            else:
                problems.append((source.where(("stages", i, "targets", j)),
                                 f"no target named '{name}'{suggest(name, names)}; targets: {', '.join(names)}"))
        out.append(StagePlan(st.name or f"stage {i + 1}", st.settings(spec.search), chosen, tuple(targets)))
    if problems:
        raise SpecError(source.file, problems)
    return out


def _constraint_drivers(constraints: T.Constraints, model) -> list[tuple[tuple[str, str], ...]]:
    """The driver settings the constraints hold at: every combination of the given values, or of
    every declared level of every driver with levels; one run at the file's settings without any."""
    if constraints.drivers is not None:
        axes = [(name, [str(v) for v in values]) for name, values in constraints.drivers.items()]
    else:
        axes = [(d.name, list(d.levels)) for d in model.drivers if d.levels]
    axes = [(n, v) for n, v in axes if v]
    combos = itertools.product(*[[(n, v) for v in values] for n, values in axes])
    return [tuple(sorted(c)) for c in combos]


# ------------------------------------------------------------------------------ the objective
@dataclass
class Candidate:
    """One evaluated parameter vector: the targets' cost and residuals, and how far it misses the
    constraints (0 when it meets them all)."""

    cost: float
    residuals: np.ndarray
    violation: float
    reasons: tuple[tuple[str, str], ...] = ()  # (kind, text); kinds: VIOLATIONS
    conditioning: float = math.nan  # the smallest over the constraint runs that finished (during a search,
    # exact only below the floor: above it, a value at or above the floor; `Objective.exact`)
    typical: float = math.nan  # the median over every sample the constraint runs computed (the start's)

    def missed(self, *kinds: str) -> list[str]:
        return [text for kind, text in self.reasons if kind in kinds]

    @property
    def feasible(self) -> bool:
        return self.violation == 0.0

    @property
    def objective(self) -> float:
        """What DE minimises: below 1 and increasing with the cost when feasible, else above 2."""
        if self.feasible:
            return self.cost / (1.0 + self.cost) if math.isfinite(self.cost) else 1.0
        return INFEASIBLE + self.violation


@dataclass
class Objective:
    """The work of evaluating one candidate of one stage, picklable (a worker process or a Dask
    worker gets it once per stage). Parameters not varied in the stage stay at `base`."""

    file: str
    text: str
    data: Any
    smap: SourceMap
    free: list[Parameter]
    tied: list[Parameter]
    base: np.ndarray  # every free parameter's current value
    vary: tuple[int, ...]  # the ones this stage varies, in the order of its vector
    plan: CheckPlan  # the stage's targets; its requests come first in `requests`
    requests: list[RunRequest]
    constraint_runs: tuple[int, ...]
    floor: float | None  # conditioning floor (None: not a constraint)
    measure: bool  # compute the conditioning of the constraint runs
    above: tuple[tuple[str, ...], str | None, float] | None  # points, reference point, margin in m
    size: float
    exact: bool = False  # the least conditioning itself, not only whether it clears the floor (a report)

    def full(self, z: Sequence[float]) -> np.ndarray:
        x = self.base.copy()
        x[list(self.vary)] = np.asarray(z, dtype=float)
        return x

    def overrides(self, z: Sequence[float]) -> tuple[Override, ...]:
        x = self.full(z)
        out = [Override(p.path, float(v)) for p, v in zip(self.free, x, strict=True)]
        out += [Override(t.path, t.scale * float(x[t.source]) + t.offset) for t in self.tied]
        return tuple(out)

    def evaluate(self, z: Sequence[float]) -> Candidate:
        return self.evaluate_many([z])[0]

    def evaluate_many(self, zs: Sequence[Sequence[float]]) -> list[Candidate]:
        """The candidates `zs`, their runs' kinematic solves in one closed-form call where their
        models decompose alike (`simulation.run.solve_alike`: one topology, other lengths): a
        generation of differential evolution, or the probes of a finite-difference Jacobian, is
        one vectorised solve over (candidates x samples). Each candidate's numbers are those it
        gets evaluated alone."""
        runs = [self._runs(z) for z in zs]
        pairs = [(request, ws) for rs in runs for request, ws in rs if isinstance(ws, Workspace)]
        solved = iter(solve_alike(pairs))
        return [self._candidate([(request, ws, next(solved) if isinstance(ws, Workspace) else None)
                                 for request, ws in rs]) for rs in runs]

    def _runs(self, z: Sequence[float]) -> list[tuple[RunRequest, Workspace | HorselegError]]:
        """The candidate's run requests, each with its model's workspace (or the error compiling it
        gave): the parsed file, copied, compiled and given a workspace per distinct set of
        overrides, so the runs at the driver levels share one (as a sweep group's do)."""
        overrides = self.overrides(z)
        workspaces: dict[str, Workspace | HorselegError] = {}
        out = []
        for template in self.requests:
            request = dataclasses.replace(template, overrides=(*overrides, *template.overrides))
            key = repr(template.overrides)
            if key not in workspaces:
                try:
                    model = compile_model(validate_data(copy.deepcopy(self.data), self.smap, self.text, self.file,
                                                        request.overrides))
                    workspaces[key] = Workspace(model)
                except HorselegError as exc:
                    workspaces[key] = exc
            out.append((request, workspaces[key]))
        return out

    def _candidate(self, runs_of: Sequence[tuple[RunRequest, Workspace | HorselegError, Any]]) -> Candidate:
        """One candidate from its runs: each run executed (from its solve, when it has one), then
        the targets and the constraints evaluated."""
        runs: list[RunData] = []
        conditioning: dict[int, float] = {}
        samples: list[np.ndarray] = []
        for k, (request, workspace, solved) in enumerate(runs_of):
            if isinstance(workspace, HorselegError):
                runs.append(RunData.from_record(_error(request, workspace)))
                continue
            try:  # a stop signal stops the search (KeyboardInterrupt), never ends one run of it
                outcome = execute(request, workspace=workspace, keep_stopped=False, lazy=True, solved=solved)
            except HorselegError as exc:
                runs.append(RunData.from_record(_error(request, exc)))
                continue
            runs.append(RunData.from_record(outcome.record))
            if self.measure and k in self.constraint_runs and len(outcome.trajectory):
                if self.floor is None:  # the start's objective, whose median makes a relative floor
                    samples.append(conditioning_of(outcome.model, outcome.trajectory))
                    if outcome.status == "ok":
                        conditioning[k] = float(np.min(samples[-1]))
                elif outcome.status == "ok":  # (a run that stops misses the constraints already)
                    conditioning[k] = least_conditioning(outcome.model, outcome.trajectory,
                                                         None if self.exact else self.floor)
        evaluations = self.plan.evaluate(runs[: len(self.plan.requests)])
        violation, reasons = self._violation(runs, conditioning)
        cmin = min(conditioning.values()) if conditioning else math.nan
        typical = float(np.median(np.concatenate(samples))) if samples else math.nan
        return Candidate(targets_cost(evaluations), residuals_of(self.plan, evaluations), violation,
                         tuple(reasons), cmin, typical)

    def _violation(self, runs: Sequence[RunData], conditioning: dict[int, float]) -> tuple[float, list]:
        """How far the constraint runs miss the constraints, scaled so that not assembling (100+) is
        worse than stopping during the cycle (10 to 20, less the further it gets), which is worse
        than missing a floor (its ratio in decades, or the shortfall over the mechanism's size)."""
        v, reasons = 0.0, []
        for k in self.constraint_runs:
            run, label = runs[k], self.requests[k].label
            status = str(run.attrs.get("status", "ok"))
            time = run.fetch("time") if run.has("time") else np.zeros(0)
            if status == "error" or (status != "ok" and len(time) == 0):  # no pose at all at this level
                v += 100.0
                message = run.attrs.get("message") or "does not assemble"
                reasons.append(("assembly", f"{label}: {message}"))
                continue
            period = float(run.attrs.get("period", math.nan))
            span = float(time[-1] - time[0]) if len(time) > 1 else 0.0
            dt = float(np.median(np.diff(time))) if len(time) > 1 else 0.0
            covered = min(span / period, 1.0) if math.isfinite(period) and period > 0 else 1.0
            if status != "ok":
                v += 10.0 + 10.0 * (1.0 - covered)
                message = run.attrs.get("message") or status
                reasons.append(("cycle", f"{label}: {message}"))
                continue
            if math.isfinite(period) and span < period - 0.5 * dt:
                v += 10.0 * (1.0 - covered)
                reasons.append(("cycle", f"{label}: the run covers {span:.4g} s, less than one crank period "
                                         f"{period:.4g} s (set run.t_end)"))
            if self.floor is not None and k in conditioning and conditioning[k] < self.floor:
                c = conditioning[k]
                v += math.log10(self.floor / max(c, 1e-300))
                reasons.append(("conditioning", f"{label}: conditioning {c:.3g} is below the floor {self.floor:.3g} "
                                                "(near a toggle)"))
            if self.above is not None:
                points, of, margin = self.above
                of = of or str(run.attrs.get("end_effector") or "")
                lowest = float(np.min(run.fetch(f"points/{of}/position")[:, 1]))
                for p in points:
                    clearance = float(np.min(run.fetch(f"points/{p}/position")[:, 1])) - lowest
                    if clearance < margin:
                        v += (margin - clearance) / self.size
                        reasons.append(("clearance", f"{label}: {p} comes {(margin - clearance) * 1e3:.3g} mm too "
                                                     f"close to (or below) the lowest point of {of}"))
        return v, reasons


def residuals_of(plan: CheckPlan, evaluations: Sequence[Evaluation]) -> np.ndarray:
    """sqrt(weight) times each target's residual components, one fixed length whatever the runs give
    (a target its run cannot answer fills its components so that their squares sum to r^2)."""
    out: list[np.ndarray] = []
    for pt, e in zip(plan.targets, evaluations, strict=True):
        n, w = residual_count(pt), math.sqrt(e.weight)
        comps = np.asarray(e.residuals, dtype=float) if len(e.residuals) == n else np.full(n, e.r / math.sqrt(n))
        out.append(w * comps)
    return np.concatenate(out) if out else np.zeros(0)


def conditioning_of(model, traj) -> np.ndarray:
    """The reciprocal condition number sigma_min / sigma_max of the scaled constraint Jacobian (rows
    and columns in metres, as the lock-up test scales them) at each sample of a run. It falls to 0
    at a toggle (a dead point of the driven mechanism); for a crank-rocker it is roughly
    proportional to the sine of the transmission angle."""
    if len(traj) == 0 or model.n_rows == 0:
        return np.full(len(traj), np.nan)
    s = np.linalg.svd(_scaled_jacobian(model, traj), compute_uv=False)
    return s[:, -1] / s[:, 0]


ANCHOR_SPACINGS = (64, 16, 4, 1)  # the poses `least_conditioning` looks at, coarse to fine


def least_conditioning(model, traj, floor: float | None = None) -> float:
    """min(conditioning_of(model, traj)), the same number, from the singular values of far fewer
    poses, by branch and bound; with a `floor`, that number where it is below the floor, and
    otherwise some sample's value at or above it (all a search needs to know). Weyl's inequality
    bounds how far a singular value moves with the matrix, |sigma_i(J) - sigma_i(J_a)| <=
    ||J - J_a||_F, so a sample's conditioning is at least
    (sigma_min(J_a) - d) / (sigma_max(J_a) + d), d the distance of its Jacobian from that of a pose
    J_a whose singular values are known. The singular values are taken at every 64th sample, then
    at every 16th, 4th and each sample only near the samples whose bound does not clear the least
    value found so far. Over a fit's run of 1 ms steps the Jacobian moves little from sample to
    sample (Jansen's leg: 1e-5 against a sigma_min of 2e-4), and most samples are cleared at once;
    the Jacobians are evaluated a chunk of samples at a time and kept only for the samples left open
    (a run's Jacobians are megabytes, and on first touch fresh pages cost more than the arithmetic)."""
    n = len(traj)
    if n == 0 or model.n_rows == 0:
        return math.nan
    least = math.inf
    smin, smax = np.full(n, np.nan), np.full(n, np.nan)  # of the samples whose singular values are known
    anchor_J = np.empty((n, model.n_rows, model.n_coords))  # their Jacobians (only their pages are touched)

    def anchors(idx: np.ndarray) -> None:
        nonlocal least
        new = np.unique(idx[np.isnan(smin[idx])])
        if len(new):
            J = anchor_J[new] = _scaled_jacobian(model, traj, new)
            sv = np.linalg.svd(J, compute_uv=False)
            smin[new], smax[new] = sv[:, -1], sv[:, 0]
            least = min(least, float(np.min(sv[:, -1] / sv[:, 0])))

    def open_after(idx: np.ndarray, J: np.ndarray, spacing: int) -> np.ndarray:
        """Which of the samples `idx` (Jacobians J) the bound from their nearest anchor at
        `spacing` does not clear (the anchors' own values taken first)."""
        a = np.minimum(np.rint(idx / spacing).astype(int) * spacing, n - 1)
        anchors(a)
        D = J - anchor_J[a]
        d = np.sqrt(np.einsum("bij,bij->b", D, D))
        bound = (smin[a] - d) / (smax[a] + d) * (1.0 - 1e-12)  # (a margin for the bound's own round-off)
        return (bound < (least if floor is None else min(least, floor))) & np.isnan(smin[idx])

    first, *finer = ANCHOR_SPACINGS
    anchors(np.minimum(np.arange(0, n + first, first), n - 1))
    kept_idx, kept_J = [], []
    for k in range(0, n, 512):
        idx = np.arange(k, min(k + 512, n))
        J = _scaled_jacobian(model, traj, idx)
        keep = open_after(idx, J, first)
        kept_idx.append(idx[keep])
        kept_J.append(J[keep])
    idx, J = np.concatenate(kept_idx), np.concatenate(kept_J)
    for spacing in finer:
        if not len(idx):
            break
        keep = open_after(idx, J, spacing)
        idx, J = idx[keep], J[keep]
    return least


def _scaled_jacobian(model, traj, samples: np.ndarray | None = None) -> np.ndarray:
    """The constraint Jacobian of the samples (all of them, or those indexed), rows and columns
    scaled as the lock-up test scales them."""
    from horseleg_cli.core import constraints as C
    from horseleg_cli.core.jacobian import column_scale, row_scales

    q, f = (traj.q, traj.f) if samples is None else (traj.q[samples], traj.f[samples])
    J = C.jacobian(model, q)
    J *= row_scales(model, f)[:, :, None]  # distance rows are scaled by the driver's length, sample by sample
    J *= column_scale(model)[None, None, :]
    return J


def subplan(plan: CheckPlan, targets: Sequence[int], dt: float | None) -> CheckPlan:
    """The plan of some of the targets, with only the runs they read (at time step `dt`, if given)."""
    used = sorted({k for i in targets for k in plan.targets[i].run_indices})
    renumber = {old: new for new, old in enumerate(used)}
    requests = []
    for new, old in enumerate(used):
        r = plan.requests[old]
        options = RunOptions(dt=dt).over(r.options)
        requests.append(dataclasses.replace(r, index=new, options=options))
    chosen = [dataclasses.replace(pt, run=renumber[pt.run], runs=tuple(renumber[k] for k in pt.runs))
              for pt in (plan.targets[i] for i in targets)]
    return dataclasses.replace(plan, requests=requests, targets=chosen)


def make_objective(plan: FitPlan, base: np.ndarray, vary: Sequence[int], targets: Sequence[int],
                   dt: float | None, floor: float | None, measure: bool) -> Objective:
    """A stage's objective: its targets' runs, then the constraint runs they do not already cover."""
    sub = subplan(plan.check, targets, dt)
    requests = list(sub.requests)
    # the constraint runs: the search's time step over the targets file's run: block, at the analysis
    # the constraints need (kinematic when fully driven, else the file's)
    layer = RunOptions(dt=dt).over(plan.source.spec.run.options())
    constraint_runs = []
    for drivers in plan.constraint_drivers:
        options = dataclasses.replace(layer, analysis=plan.constraint_analysis)
        same = [k for k, r in enumerate(requests) if r.drivers == drivers and not r.overrides
                and r.options.analysis in ("kinematic", "inverse") and r.options.t_end == options.t_end
                and r.options.dt == options.dt]
        if same:
            constraint_runs.append(same[0])
            continue
        label = ",".join(f"{k}={v}" for k, v in drivers) or "base"
        requests.append(RunRequest(plan.text, plan.file, len(requests), label, options, (), drivers))
        constraint_runs.append(len(requests) - 1)
    above = plan.constraints.above_lowest
    above_rule = None
    if above is not None:
        above_rule = (tuple(above.points), above.of, float(above.margin) * plan.length_unit)
    return Objective(plan.file, plan.text, plan.data, plan.smap, plan.free, plan.tied, np.asarray(base, float),
                     tuple(vary), sub, requests, tuple(dict.fromkeys(constraint_runs)), floor, measure, above_rule,
                     plan.size)


# ------------------------------------------------------------------------------ evaluation
class BudgetSpent(Exception):
    """The next batch of candidates would take the search past its evaluation budget."""


class _PolishDone(Exception):
    """The polish has used its Jacobians."""


def _evaluate_chunk(objective: Objective, zs: Sequence[np.ndarray]) -> list[Candidate]:
    return objective.evaluate_many(zs)


def _evaluate_on_dask(objective: Objective, zs: Sequence[np.ndarray], limits: budget.Budget) -> list[Candidate]:
    budget.use(limits)  # the leader's budget for the candidates' runs, as a local worker has it
    return _evaluate_chunk(objective, zs)


def _evaluate_job(request: tuple[int, Objective, Sequence[np.ndarray]]) -> Iterator[tuple[int, Candidate]]:
    """A chunk of candidates in a worker process (`simulation.pool`), solved together: (their index
    in the batch, candidate)."""
    first, objective, zs = request
    for k, c in enumerate(objective.evaluate_many(zs)):
        yield first + k, c


def _lost_candidates(request, received: int, status: str, message: str) -> list:
    return [(None, message)] if status == "error" else []  # a stopped batch is dropped whole


class Evaluator:
    """Evaluates batches of candidates of the current objective, serially, over `jobs` local
    processes (`simulation.pool`, the worker processes every command uses) or on a Dask scheduler;
    the results come back in the candidates' order. Counts the evaluations against an optional
    budget: a batch that would take the count past it is not started (`BudgetSpent`), so the
    budget is never exceeded. A stop signal during a batch raises KeyboardInterrupt once the
    workers have stopped.

    A vector seen in this batch or the one before is not evaluated again (DE's start, the polish's
    centre point), so the candidates held stay two batches' worth, however long the search."""

    def __init__(self, jobs: int = 1, scheduler: str | None = None, budget: int | None = None):
        self.jobs, self.scheduler, self.budget = jobs, scheduler, budget
        self.count = 0
        self.refused = False  # a batch did not fit in what is left of the budget
        self.pending = 0  # candidates of the batch under way (not counted until it is done)
        self.objective: Objective | None = None
        self._seen: dict[bytes, Candidate] = {}  # the last batch's candidates, by parameter vector
        self._before: dict[bytes, Candidate] = {}  # and the batch's before it
        self._pool = None
        self._client = None
        self._remote = None

    def __enter__(self) -> Evaluator:
        if self.scheduler:
            from horseleg_cli.simulation.cluster import connect

            self._client = connect(self.scheduler)
        elif self.jobs > 1:
            from horseleg_cli.simulation.pool import Pool

            self._pool = Pool(self.jobs, _evaluate_job, _lost_candidates)
        return self

    def __exit__(self, *exc) -> None:
        if self._pool is not None:
            self._pool.close()
        if self._client is not None:
            self._client.close()

    @property
    def spent(self) -> bool:
        return self.refused or (self.budget is not None and self.count >= self.budget)

    def use(self, objective: Objective) -> None:
        self.objective = objective
        self._seen, self._before = {}, {}
        if self._client is not None:
            self._remote = self._client.scatter(objective, broadcast=True)

    def remember(self, z: np.ndarray, c: Candidate) -> None:
        """Keep a candidate evaluated earlier with the last batch's, so the next batch finds it."""
        self._seen[np.asarray(z, dtype=float).tobytes()] = c

    def map(self, zs: Sequence[np.ndarray]) -> list[Candidate]:
        """Candidates in the order of `zs`; a vector of this batch or the one before that was
        evaluated already is not evaluated again, and does not count."""
        zs = [np.asarray(z, dtype=float) for z in zs]
        known = {**self._before, **self._seen}
        todo = list({z.tobytes(): z for z in zs if z.tobytes() not in known}.values())
        if todo:
            if self.budget is not None and self.count + len(todo) > self.budget:
                self.refused = True
                raise BudgetSpent
            self.pending = len(todo)
            for z, c in zip(todo, self._evaluate(todo), strict=True):
                known[z.tobytes()] = c
            self.count += len(todo)
            self.pending = 0
        batch = {z.tobytes(): known[z.tobytes()] for z in zs}
        if todo:
            self._before, self._seen = self._seen, batch
        return list(batch[z.tobytes()] for z in zs)

    def _evaluate(self, zs: list[np.ndarray]) -> list[Candidate]:
        if self._client is not None and len(zs) > 1:
            workers = max(1, len(self._client.scheduler_info().get("workers", {})))
            chunks = _chunks(zs, 2 * workers)
            futures = self._client.map(_evaluate_on_dask, [self._remote] * len(chunks), chunks,
                                       [budget.current()] * len(chunks), pure=False)
            try:
                return [c for part in self._client.gather(futures) for c in part]
            except KeyboardInterrupt:
                self._client.cancel(futures, force=True)
                raise
        if self._pool is not None and len(zs) > 1:
            got: dict[int, Candidate] = {}
            died: list[str] = []

            def take(item: tuple[int | None, Any]) -> None:
                index, c = item
                if index is None:
                    died.append(c)
                else:
                    got[index] = c

            chunks = _chunks(zs, 2 * self.jobs)
            starts = itertools.accumulate((len(c) for c in chunks[:-1]), initial=0)
            requests = [(first, self.objective, chunk) for first, chunk in zip(starts, chunks, strict=True)]
            if self._pool.run(requests, take):
                raise KeyboardInterrupt
            if died:
                raise HorselegError(f"a worker process evaluating candidates died: {died[0]}",
                                    details=["the machine may be out of memory; fewer --jobs hold fewer candidates "
                                             "in memory at once"])
            return [got[k] for k in range(len(zs))]
        return _evaluate_chunk(self.objective, zs)


def _chunks(items: list, n: int) -> list[list]:
    n = max(1, min(n, len(items)))
    size = -(-len(items) // n)
    return [items[i:i + size] for i in range(0, len(items), size)]


class Best:
    """The best candidate offered so far: by DE's objective (feasible first), or by cost among
    feasible ones only (`feasible_only`). The first of equals wins, so the order of offers decides
    ties, and that order is the candidates' order."""

    def __init__(self, feasible_only: bool = False):
        self.feasible_only = feasible_only
        self.x: np.ndarray | None = None
        self.candidate: Candidate | None = None

    def offer(self, x: np.ndarray, c: Candidate) -> None:
        if self.feasible_only and not c.feasible:
            return
        if self.candidate is None or c.objective < self.candidate.objective:
            self.x, self.candidate = np.array(x, dtype=float), c


# ------------------------------------------------------------------------------------ stages
@dataclass(frozen=True)
class Progress:
    """What the progress display shows: the stage, its phase, the generation, the evaluations so
    far and the best candidate's cost (None while no candidate is feasible)."""

    stage: int
    stages: int
    name: str
    phase: str  # "start", "search", "polish"
    step: int
    steps: int
    evaluations: int
    best_cost: float | None
    best_violation: float


@dataclass
class StageResult:
    name: str
    method: str
    parameters: list[str]
    targets: list[str]
    cost_start: float | None
    cost: float | None
    feasible: bool
    evaluations: int
    generations: int
    polished: bool  # the polish improved on the search's best
    seconds: float
    note: str = ""
    values: dict[str, float] = field(default_factory=dict)  # the design this stage leaves (every written field)

    def to_json(self) -> dict:
        return dataclasses.asdict(self)


@dataclass
class FitOutcome:
    """The fitted values (every written field, free and tied, in the file's units) and how the
    search went. `feasible`: the best candidate meets the constraints at the search's settings."""

    values: dict[str, float]
    start: dict[str, float]
    feasible: bool
    reasons: tuple[str, ...]
    stages: list[StageResult]
    evaluations: int
    seconds: float
    floor: float | None
    warnings: list[str]

    @property
    def evaluations_per_second(self) -> float:
        return self.evaluations / self.seconds if self.seconds > 0 else math.nan


def _floor_value(constraints: T.Constraints, start: Candidate | None) -> float | None:
    floor = constraints.conditioning
    if floor is None:
        return None
    pct = T.percent(floor)
    if pct is None:
        return float(floor)
    if start is None or not math.isfinite(start.typical):
        return None
    return pct / 100.0 * start.typical


def population_size(settings: T.SearchSettings, n_free: int) -> int:
    """Candidates in one generation of differential evolution over `n_free` parameters (scipy's
    rule, which an `around` population follows too)."""
    return max(5, settings.popsize * max(1, n_free))


def check_budget(plan: FitPlan, max_evaluations: int) -> None:
    """Refuse, before any evaluation, a search whose first batch of some stage could never be
    evaluated: differential evolution's first population with the start (the search cannot stop
    inside a generation) more than `max_evaluations`, or more candidates than `--max-memory` holds."""
    for i, stage in enumerate(plan.stages):
        s, n = stage.settings, len(stage.free)
        if s.method != "global" or not n:
            continue
        size = population_size(s, n)
        src = plan.source
        written = [p for p in (("stages", i, "popsize"), ("search", "popsize"))
                   if (*src.prefix, *p) in src.source.marks]
        where = src.where(written[0]) if written else f"{src.file}: search.popsize (default {s.popsize})"
        what = (f"{where}: stage '{stage.name}' evaluates its start and a first population of {size:,} candidates "
                f"(popsize {s.popsize} x {n} free parameter{'s' if n != 1 else ''})")
        budget.check_evaluations(1 + size, max_evaluations, what)
        values = sum(residual_count(plan.check.targets[k]) for k in stage.targets) + n
        budget.check_candidates(size, values, what)


def fit(plan: FitPlan, *, seed: int = 0, jobs: int = 1, scheduler: str | None = None,
        max_evaluations: int | None = None, on_progress: Callable[[Progress], None] | None = None) -> FitOutcome:
    """Run the stages in order from the file's design. The start must assemble at every constraint
    level (ModelError otherwise); a start that misses another constraint is only a warning, since
    the search may find feasible designs around it. `max_evaluations` (default: the budget's,
    `simulation.budget`) bounds the candidates evaluated over every stage; a stage whose first
    population alone exceeds it is refused before anything runs (BudgetError). A stop signal
    stops the search: FitInterrupted (exit 130), and no result."""
    limit = budget.current().max_evaluations if max_evaluations is None else max_evaluations
    budget.positive_count(limit, "--max-evaluations")
    check_budget(plan, limit)
    t0 = _time.perf_counter()
    last: list[Progress] = []

    def notify(p: Progress) -> None:
        last[:] = [p]
        if on_progress is not None:
            on_progress(p)

    x = np.array([p.start for p in plan.free])
    warnings = list(plan.warnings)
    results: list[StageResult] = []
    measure = plan.constraints.conditioning is not None
    with Evaluator(jobs, scheduler, limit) as ev:
        try:
            first = plan.stages[0]
            ev.use(make_objective(plan, x, first.free, first.targets, first.settings.dt, None, measure))
            start = ev.map([x[list(first.free)]])[0]
            notify(Progress(0, len(plan.stages), first.name, "start", 0, 0, ev.count, start.cost, start.violation))
            if start.missed("assembly"):
                raise ModelError(f"{plan.file}: the start design does not assemble",
                                 details=start.missed("assembly")[:6])
            floor = _floor_value(plan.constraints, start)
            if measure and floor is None:
                raise ModelError(f"{plan.file}: the conditioning floor {plan.constraints.conditioning} is relative "
                                 "to the start design, which computes no sample at any constraint level",
                                 details=["give an absolute floor, e.g. `constraints: {conditioning: 1.0e-4}`"])
            best = start
            for i, stage in enumerate(plan.stages):
                objective = make_objective(plan, x, stage.free, stage.targets, stage.settings.dt, floor, measure)
                counted = 0 if i == 0 else ev.count  # the first stage's count has the start's evaluation in it
                result, z, searched, stage_start = _run_stage(i, stage, plan, objective, ev, x[list(stage.free)],
                                                              seed, notify, counted)
                if stage_start is not None:  # a stage skipped for the budget leaves the design as it was
                    best = searched
                if i == 0 and stage_start is not None and not stage_start.feasible:
                    warnings.append("the start design misses the constraints: "
                                    + "; ".join(t for _, t in stage_start.reasons[:3]))
                x[list(stage.free)] = z
                result.values = plan.values(x)
                results.append(result)
        except KeyboardInterrupt:
            raise FitInterrupted(_stopped_message(plan, ev.count, ev.pending, last[0] if last else None)) from None
    return FitOutcome(plan.values(x), {p.path: p.start for p in [*plan.free, *plan.tied]}, best.feasible,
                      tuple(t for _, t in best.reasons), results, ev.count, _time.perf_counter() - t0, floor,
                      warnings)


def _stopped_message(plan: FitPlan, evaluations: int, pending: int, p: Progress | None) -> str:
    where = f" and part of a batch of {pending:,}" if pending else ""
    if p is not None:
        step = f" {p.step} of {p.steps}" if p.phase in ("search", "polish") and p.steps else ""
        best = f"best cost so far {p.best_cost:.6g}" if p.best_cost is not None else "no feasible candidate yet"
        where += f" (stage '{p.name}', {p.phase}{step}; {best})"
    return (f"{plan.file}: the fit was stopped after {evaluations:,} evaluations{where}; nothing written: "
            "a search cut short has no result")


def _run_stage(i: int, stage: StagePlan, plan: FitPlan, objective: Objective, ev: Evaluator, z0: np.ndarray,
               seed: int, notify, counted: int) -> tuple[StageResult, np.ndarray, Candidate, Candidate | None]:
    """One stage: DE over its parameters (or none, for a local stage), then the polish. Its
    evaluations are those the evaluator counted since `counted`."""
    t0 = _time.perf_counter()
    s = stage.settings
    lo = np.array([plan.free[k].low for k in stage.free])
    hi = np.array([plan.free[k].high for k in stage.free])
    ev.use(objective)
    ev.refused = False
    names = [plan.free[k].path for k in stage.free]
    targets = [pt.name for pt in objective.plan.targets]
    result = StageResult(stage.name, s.method, names, targets, None, None, False, 0, 0, False, 0.0)
    best = Best()

    def report(phase: str, step: int, steps: int) -> None:
        c = best.candidate
        notify(Progress(i, len(plan.stages), stage.name, phase, step, steps, ev.count,
                        c.cost if c is not None and c.feasible else None, c.violation if c is not None else math.inf))

    try:
        start = ev.map([z0])[0]
    except BudgetSpent:
        result.note = "skipped: the evaluation budget is spent"
        result.evaluations = ev.count - counted
        return result, z0, Candidate(math.inf, np.zeros(0), math.inf), None
    best.offer(z0, start)
    result.cost_start = start.cost if start.feasible else None
    if s.method == "global" and len(stage.free):
        result.generations = _differential_evolution(objective, ev, s, z0, lo, hi, np.random.default_rng([seed, i]),
                                                     best, report)
    if (s.method == "local" or s.polish) and best.candidate.feasible and len(best.candidate.residuals):
        searched = best.candidate
        _polish(ev, s, best, lo, hi, report)
        _compass(ev, s, best, lo, hi, report)
        result.polished = best.candidate is not searched
    elif s.method == "local" and not best.candidate.feasible:
        result.note = "the stage's start misses the constraints, and a local stage cannot leave it"
    c = best.candidate
    result.cost = c.cost if c.feasible else None
    result.feasible = c.feasible
    result.evaluations = ev.count - counted
    result.seconds = _time.perf_counter() - t0
    if ev.spent:
        result.note = "stopped: the evaluation budget is spent"
    report("done", 1, 1)
    return result, best.x, c, start


def _differential_evolution(objective: Objective, ev: Evaluator, s: T.SearchSettings, z0: np.ndarray,
                            lo: np.ndarray, hi: np.ndarray, rng: np.random.Generator, best: Best, report) -> int:
    from scipy.optimize import differential_evolution

    generation = 0

    def func(X: np.ndarray) -> np.ndarray:
        zs = [X[:, j] for j in range(X.shape[1])]
        cands = ev.map(zs)
        for z, c in zip(zs, cands, strict=True):
            best.offer(z, c)
        return np.array([c.objective for c in cands])

    def callback(intermediate_result) -> bool:
        nonlocal generation
        generation += 1
        report("search", generation, s.maxiter)
        return ev.spent or converged(np.asarray(intermediate_result.population_energies, dtype=float), s.tol)

    n = len(z0)
    # DE's own convergence test would read the mapped values (all near 1 for large costs): it is
    # off (tol 0), and `converged` applies the same test to the costs themselves
    kwargs: dict[str, Any] = dict(strategy=s.strategy, maxiter=s.maxiter, popsize=s.popsize, tol=0.0, atol=0.0,
                                  mutation=s.mutation, recombination=s.recombination, polish=False,
                                  updating="deferred", vectorized=True, callback=callback)
    if s.around is not None:
        size = max(s.popsize * n, 5)
        init = np.clip(z0 + rng.normal(0.0, s.around, (size, n)) * (hi - lo), lo, hi)
        init[0] = z0
        kwargs["init"] = init
    else:
        kwargs.update(init=s.init, x0=z0)
    random = "rng" if "rng" in inspect.signature(differential_evolution).parameters else "seed"
    kwargs[random] = rng
    if ev.spent:
        return 0
    try:
        differential_evolution(func, list(zip(lo, hi, strict=True)), **kwargs)
    except BudgetSpent:
        pass
    return generation


def converged(energies: np.ndarray, tol: float) -> bool:
    """scipy's test, std <= tol * |mean|, on the population's costs: only once every member is
    feasible (an infeasible one's value is not a cost)."""
    if tol <= 0 or np.any(energies >= 1.0):
        return False
    costs = energies / (1.0 - energies)
    return bool(np.std(costs) <= tol * abs(np.mean(costs)))


def _polish(ev: Evaluator, s: T.SearchSettings, best: Best, lo: np.ndarray, hi: np.ndarray, report) -> None:
    """scipy's least_squares (trust region reflective, within the bounds) on the residual vector from
    the best feasible candidate, with a forward-difference Jacobian evaluated as one batch. An
    infeasible point gets a residual vector far above every feasible one (so the trust region
    shrinks away from it) and is never kept: `best` only takes feasible improvements."""
    from scipy.optimize import least_squares

    span = hi - lo
    m = len(best.candidate.residuals)
    wall = math.sqrt(1e6 * (1.0 + best.candidate.cost) / m)
    iterations = 0

    def vector(c: Candidate) -> np.ndarray:
        return c.residuals if c.feasible else np.full(m, wall * (1.0 + c.violation))

    def fun(z: np.ndarray) -> np.ndarray:
        z = np.clip(np.asarray(z, float), lo, hi)
        c = ev.map([z])[0]
        best.offer(z, c)  # a feasible best only ever gives way to a feasible candidate of lower cost
        return vector(c)

    def jac(z: np.ndarray) -> np.ndarray:
        nonlocal iterations
        if iterations >= s.polish_iterations:
            raise _PolishDone
        iterations += 1
        report("polish", iterations, s.polish_iterations)
        z = np.clip(np.asarray(z, float), lo, hi)
        h = FD_STEP * span
        step = np.where(z + h <= hi, h, -h)
        points = [z.copy() for _ in z]
        for k in range(len(z)):
            points[k][k] += step[k]
        c0, *cs = ev.map([z, *points])
        f0 = vector(c0)
        J = np.zeros((m, len(z)))
        for k, c in enumerate(cs):
            if c.feasible and c0.feasible:
                J[:, k] = (c.residuals - f0) / step[k]
        return J

    ev.remember(best.x, best.candidate)  # least squares starts there: found perhaps many batches ago
    try:
        least_squares(fun, np.clip(best.x, lo, hi), jac=jac, bounds=(lo, hi), x_scale=span, method="trf",
                      max_nfev=10 * s.polish_iterations, ftol=1e-12, xtol=1e-12, gtol=1e-12)
    except (BudgetSpent, _PolishDone):
        pass


COMPASS_START, COMPASS_END, COMPASS_MAX = 1e-3, 1e-6, 0.1  # compass steps, as fractions of each range


def _compass(ev: Evaluator, s: T.SearchSettings, best: Best, lo: np.ndarray, hi: np.ndarray, report) -> None:
    """A compass search from the best feasible candidate: each batch tries every free parameter one
    step up and one step down (2 n candidates, evaluated together, so across processes with
    --jobs); the best feasible improvement is taken and the step doubled, or, with none, the step
    quartered, until it falls below COMPASS_END of the range or `compass_steps` batches are spent.
    It needs no gradient, so it gets on where least squares stalls on residuals that jump (a
    stance set or an argmax that changes at a sample) or next to the edge of the feasible region,
    and on a smooth problem least squares has solved it costs a few batches and moves nothing."""
    span = hi - lo
    step = COMPASS_START
    n = len(lo)
    try:
        for k in range(s.compass_steps):
            if step < COMPASS_END or not n:
                return
            report("polish", k + 1, s.compass_steps)
            x, before = best.x.copy(), best.candidate
            trials = []
            for j in range(n):
                for sign in (1.0, -1.0):
                    z = x.copy()
                    z[j] = min(max(z[j] + sign * step * span[j], lo[j]), hi[j])
                    if z[j] != x[j]:
                        trials.append(z)
            for z, c in zip(trials, ev.map(trials), strict=True):
                if c.feasible:
                    best.offer(z, c)
            step = min(2.0 * step, COMPASS_MAX) if best.candidate is not before else step / 4.0
    except BudgetSpent:
        pass


# ------------------------------------------------------------------------------- the result
def fitted_body(plan: FitPlan, values: dict[str, float]) -> str:
    """The mechanism text with every fitted number written in place, and the points' coordinates
    moved to the fitted linkage's reference pose, so the file draws the linkage it simulates:
    coordinates left at the start design's pose would disagree with the fitted lengths (they would
    still pick the assembly branch, but a reader could not tell)."""
    keys = {p.path: p.key for p in [*plan.free, *plan.tied]}
    body = rewrite_numbers(plan.text, {keys[path]: v for path, v in values.items()}, plan.file)
    return rewrite_numbers(body, reference_pose(plan.text, body, plan.file), plan.file)


def reference_pose(start: str, fitted: str, file: str) -> dict[Path, float]:
    """Every point coordinate the fitted text writes as a number, at the fitted linkage's reference
    pose, in the file's length unit (a coordinate written otherwise, say as an alias, is left).
    The pose keeps each driver where the start's coordinates put it, except a driver whose
    coordinates sat at its value at t = 0 (a crank drawn at 0 deg, L3 drawn at its level): that one
    moves to its fitted value at t = 0, so a fitted level stays the level the file is drawn at."""
    from horseleg_cli.core import constraints as C
    from horseleg_cli.core import kinematics as K

    before, model = (compile_model(parse_spec(text, file)) for text in (start, fitted))
    ws = Workspace(model)
    q, drawn = K.assemble_reference(model, ws)  # the fitted text still has the start's coordinates
    at_start = np.isclose(drawn, before.functions.evaluate(0.0)[0][0], rtol=1e-9, atol=1e-12)
    q = K.continue_drivers(model, ws, q, drawn, np.where(at_start, model.functions.evaluate(0.0)[0][0], drawn))
    xy = C.point_kinematics(model, q[None], np.zeros((1, len(q))), np.zeros((1, len(q))), model.point_body,
                            model.point_local)[0][0]
    data, smap = load_yaml(fitted, file)
    out = {}
    for i, name in enumerate(model.point_names):
        for k in range(2):
            path = ("points", name, k)
            old = value_at(data, path) if path in smap.marks else None
            new = float(xy[i, k]) / model.units.length
            if isinstance(old, int | float) and abs(new - old) > 1e-12 * max(1.0, abs(old)):  # not a ground
                out[path] = new  # point, nor a coordinate the fit left (a 0 stays "0", not 1e-17)
    return out


def report_fitted(plan: FitPlan, outcome: FitOutcome, body: str, name: str) -> tuple[list[Evaluation], list[dict]]:
    """Evaluate the fitted text exactly as `horseleg check NAME --targets ...` does (so its report is
    the same), and the constraints at the run settings."""
    checked = plan_check(body, name, [plan.source])
    report = run_plans([FilePlan(name, checked)])[0]
    if report.stopped:  # a fit stopped now writes nothing either
        raise KeyboardInterrupt
    evaluations = report.evaluations
    x = np.array([outcome.values[p.path] for p in plan.free])
    objective = dataclasses.replace(make_objective(plan, x, (), (), None, outcome.floor,
                                                   plan.constraints.conditioning is not None), exact=True)
    final = objective.evaluate(np.zeros(0))
    return evaluations, constraint_rows(plan, objective, final)


def constraint_rows(plan: FitPlan, objective: Objective, c: Candidate) -> list[dict]:
    """The constraints as rows of a report: name, wanted, got, pass."""
    levels = ", ".join(objective.requests[k].label for k in objective.constraint_runs)
    missed = c.missed("assembly", "cycle")
    rows = [{"name": f"assembles and turns fully ({levels})", "wanted": "status ok at every level",
             "got": "; ".join(missed[:2]) or "ok", "pass": not missed}]
    if objective.floor is not None:
        rows.append({"name": "conditioning (off toggles)", "wanted": f">= {objective.floor:.4g}",
                     "got": c.conditioning, "pass": not c.missed("conditioning") and not missed})
    if objective.above is not None:
        points, of, margin = objective.above
        near = c.missed("clearance")
        rows.append({"name": f"{', '.join(points)} above the lowest point of {of or plan.end_effector}",
                     "wanted": f"by >= {margin / plan.length_unit:g}", "got": "; ".join(near[:2]) or "yes",
                     "pass": not near and not missed})
    return rows


def header_lines(command: str, version: str, date: str, seed: int, cost: float, evaluations: list[Evaluation],
                 outcome: FitOutcome) -> list[str]:
    passed = sum(e.passed for e in evaluations)
    import textwrap

    lines = [f"(horseleg {version}, {date}): the fitted numbers below were written by it.",
             f"command: {command}",
             f"seed {seed}; cost {cost:.6g} (sum of weight * r^2); {passed} of {len(evaluations)} targets hold; "
             f"{outcome.evaluations} evaluations"]
    return lines + textwrap.wrap("fitted: " + ", ".join(outcome.values), 96, break_on_hyphens=False)


def fitted_text(body: str, header: Sequence[str]) -> str:
    return with_header(body, header)


def _error(request, exc: HorselegError):
    """The record of a candidate's run that could not start (invalid or unassemblable): status "error"."""
    return without_samples(request, "error", str(exc).replace("\n", "; ")).record
