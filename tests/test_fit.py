"""`horseleg fit`: path synthesis recovers known linkages from perturbed starts (judged against the true
design simulated independently, at a finer step than the fit used), infeasible candidates never win,
the result is the same serially, over processes and on Dask, the same command writes the same
bytes, and the fitted file round-trips through `check` with the fit's own numbers.

Fits here are small on purpose (coarse steps, small populations), so each takes seconds."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import assert_points_agree_with_lengths
from typer.testing import CliRunner

from horseleg_cli.cli.app import app
from horseleg_cli.errors import ExitCode
from horseleg_cli.fit import search as F
from horseleg_cli.simulation.run import RunOptions, RunRequest, execute
from horseleg_cli.spec.load import Override, read_text
from horseleg_cli.spec.rewrite import HEADER_MARK, rewrite_numbers
from horseleg_cli.spec.targets import load_targets

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "docs" / "examples" / "fitting"
FOURBAR = ROOT / "tests" / "data" / "fourbar_foot.yaml"  # the shipped four-bar, B read as a foot (gait: {})
JANSEN = ROOT / "mechanisms" / "theo_jansen.yaml"
runner = CliRunner()


def invoke(*args, code: int | tuple[int, ...] = 0):
    res = runner.invoke(app, [*map(str, args)])
    both = res.stdout + res.stderr
    codes = code if isinstance(code, tuple) else (code,)
    assert res.exit_code in codes, f"exit {res.exit_code}, wanted {code}: {both}"
    assert "Traceback" not in both and "internal error" not in both, both
    return res


def fit_json(*args, code: int | tuple[int, ...] = 0) -> dict:
    return json.loads(invoke("fit", *args, "--json", code=code).stdout)


def foot_path(mechanism: Path | str, point: str, dt: float, overrides=()) -> np.ndarray:
    """A point's path over one crank period, simulated on its own (not by fit), in m."""
    text = read_text(mechanism)
    out = execute(RunRequest(text, str(mechanism), 0, "x", RunOptions(analysis="kinematic", dt=dt),
                             tuple(Override(p, v) for p, v in overrides)))
    assert out.status == "ok", out.message
    return out.record.datasets[f"points/{point}/position"][0]


def comment_lines(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.lstrip().startswith("#")]


# ------------------------------------------------------------------------------- recovery
TRUE_COUPLER = {"bodies.crank.length": 0.10, "bodies.coupler.lengths.0": 0.35, "bodies.coupler.lengths.1": 0.20,
                "bodies.coupler.lengths.2": 0.25, "bodies.rocker.length": 0.30}


def test_the_readme_example_recovers_a_four_bar_coupler_curve_and_round_trips(tmp_path, monkeypatch):
    """The README's worked example: a start 5-10 % off in all five lengths, DE then the polish."""
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    start, targets = EXAMPLE / "fourbar_coupler.yaml", EXAMPLE / "coupler_targets.yaml"
    out = tmp_path / "fitted.yaml"
    rep = fit_json(start, "--targets", targets, "-o", out, "--seed", "1")
    assert rep["passed"] and rep["evaluations"] > 0 and rep["evaluations_per_second"] > 0
    for path, true in TRUE_COUPLER.items():
        assert rep["start"][path] != pytest.approx(true, rel=0.04)  # the start really is off
        assert rep["parameters"][path] == pytest.approx(true, rel=1e-6), path
    # judged independently: the fitted file against the true design, both at a 4x finer step
    fitted = foot_path(out, "P", 0.0125)
    true = foot_path(start, "P", 0.0125, TRUE_COUPLER.items())
    stride = np.ptp(true[:, 0])
    assert np.max(np.hypot(*(fitted - true).T)) < 1e-5 * stride
    # the fitted file: valid, every comment kept, numbers in place, a header saying how it was made
    invoke("validate", out)
    assert_points_agree_with_lengths(yaml.safe_load(out.read_text()))  # fit moves them with the lengths
    text, original = out.read_text(), start.read_text()
    assert set(comment_lines(original)) <= set(comment_lines(text))
    assert "density: 1.0}  # AB, BP, PA" in text or "# AB, BP, PA" in text.splitlines()[
        next(i for i, line in enumerate(text.splitlines()) if line.strip().startswith("coupler:"))]
    lines = text.splitlines()
    assert lines[0] == original.splitlines()[0] and lines[1].startswith(HEADER_MARK)
    assert "(horseleg 0.1.0, 2023-11-14)" in lines[1] and "--seed 1" in text and "seed 1; cost" in text
    k = 1 + next(i for i, line in enumerate(lines[2:]) if not line.startswith("#   "))  # the header's lines
    assert len(lines) - k == len(original.splitlines()) and lines[1 + k:] != original.splitlines()[1:]
    # check on the fitted file with the same targets: the fit's report, number for number
    checked = json.loads(invoke("check", out, "--targets", targets, "--json").stdout)
    assert checked["targets"] == rep["targets"]
    assert checked["passed"]


JANSEN_LENGTHS = ["bodies.crank.length", "bodies.bar_j.length", "bodies.bar_k.length", "bodies.bar_c.length",
                  "bodies.bar_f.length", "bodies.upper.lengths.0", "bodies.upper.lengths.1", "bodies.upper.lengths.2",
                  "bodies.lower.lengths.0", "bodies.lower.lengths.1", "bodies.lower.lengths.2"]
JANSEN_TRUE = [15.0, 50.0, 61.9, 39.3, 39.4, 41.5, 55.8, 40.1, 36.7, 65.7, 49.0]
JANSEN_SIGNS = [1, 1, -1, 1, -1, 1, 1, -1, 1, -1, -1]  # every length 10 % off, one way or the other


def test_jansen_is_recovered_from_his_foot_path_with_every_length_ten_percent_off(tmp_path):
    """Eleven lengths, each 10 % too long or too short (a pattern that still turns fully), against
    the foot path `horseleg export` writes for the true linkage."""
    invoke("simulate", JANSEN, "--dt", "0.025", "-o", tmp_path / "true.h5")
    invoke("export", tmp_path / "true.h5", "--csv", tmp_path / "true")
    start_values = {p: v * (1 + 0.1 * s) for p, v, s in zip(JANSEN_LENGTHS, JANSEN_TRUE, JANSEN_SIGNS, strict=True)}
    start = tmp_path / "start.yaml"
    keys = {p: tuple(int(x) if x.isdigit() else x for x in p.split(".")) for p in start_values}
    start.write_text(rewrite_numbers(read_text(JANSEN), {keys[p]: v for p, v in start_values.items()}))
    bounds = "\n".join(f"  {p}: [{0.8 * v:.6g}, {1.25 * v:.6g}]" for p, v in start_values.items())
    (tmp_path / "t.yaml").write_text(f"""schema_version: 1
run: {{dt: 0.025}}
parameters:
{bounds}
search: {{method: local, polish_iterations: 15}}
targets:
  - name: foot path
    path: {{point: foot, reference: true/0000_theo_jansen/points/foot.csv}}
    tolerance: 0.5                # mm
""")
    out = tmp_path / "fitted.yaml"
    rep = fit_json(start, "--targets", tmp_path / "t.yaml", "-o", out)
    assert rep["passed"]
    true = foot_path(JANSEN, "foot", 0.0125)
    stride = np.ptp(true[:, 0])
    assert stride == pytest.approx(0.06791, abs=2e-5)
    before = foot_path(start, "foot", 0.0125)
    after = foot_path(out, "foot", 0.0125)
    assert np.max(np.hypot(*(before - true).T)) > 0.1 * stride  # the start's foot is far off
    assert np.max(np.hypot(*(after - true).T)) < 0.002 * stride
    assert_points_agree_with_lengths(yaml.safe_load(out.read_text()), tol=1e-6)  # mm, the file's unit


# ------------------------------------------------------------------------------ constraints
CRANK_PULL = """schema_version: 1
run: {dt: 0.05}
parameters:
  bodies.crank.length: [0.05, 0.42]
search: {popsize: 6, maxiter: 6, polish_iterations: 4}
targets:
  - {name: stride, metric: stride_length, value: 0.6, tolerance: 0.01}   # more stride than any crank-rocker gives
"""


def test_a_candidate_that_does_not_assemble_or_turn_ranks_below_every_feasible_one(tmp_path):
    """Crank a on the four-bar (ground 0.4, coupler 0.35, rocker 0.3): a < 0.25 turns fully (Grashof);
    a = 0.25 is the change point (ground + input = coupler + rocker) and locks up where the bars fall
    in line; up to 0.35 it assembles at crank angle 0 but cannot turn; in (0.35, 0.45) it does not
    assemble there."""
    t = tmp_path / "t.yaml"
    t.write_text(CRANK_PULL)
    plan = F.plan_fit(read_text(FOURBAR), str(FOURBAR), load_targets(t))
    objective = F.make_objective(plan, np.array([0.1]), (0,), (0,), None, None, True)
    grid = np.linspace(0.05, 0.42, 38)
    cands = [objective.evaluate([a]) for a in grid]
    feasible = [c for c in cands if c.feasible]
    infeasible = [c for c in cands if not c.feasible]
    assert np.array_equal([a for a, c in zip(grid, cands, strict=True) if c.feasible], grid[grid < 0.245])
    assert all(c.missed("assembly") for a, c in zip(grid, cands, strict=True) if a > 0.355)
    assert all(c.missed("cycle") and not c.missed("assembly") for a, c in zip(grid, cands, strict=True)
               if 0.26 < a < 0.345)
    # the unreachable stride pulls towards long cranks: the infeasible ones score better on the target
    assert min(c.cost for c in infeasible if not c.missed("assembly")) < min(c.cost for c in feasible)
    # ... yet every one of them ranks below every feasible one
    assert min(c.objective for c in infeasible) > max(c.objective for c in feasible)
    # and the fit (DE, then a polish against the boundary) ends on a design that turns fully
    out = tmp_path / "fitted.yaml"
    rep = fit_json(FOURBAR, "--targets", t, "-o", out, code=ExitCode.TARGET_FAILED)
    a = rep["parameters"]["bodies.crank.length"]
    assert 0.2 < a <= 0.25 and all(c["pass"] for c in rep["constraints"])
    status = json.loads(invoke("check", out, "--targets", t, "--json", code=ExitCode.TARGET_FAILED).stdout)
    assert status["targets"] == rep["targets"] and not rep["passed"] and out.exists()
    ok = out.parent / "ok.yaml"
    ok.write_text("schema_version: 1\nrun: {dt: 0.05}\ntargets: [{status: ok}]\n")
    invoke("check", out, "--targets", ok)  # it really turns fully


def test_the_best_kept_is_never_infeasible():
    feasible = F.Candidate(1e300, np.zeros(1), 0.0)
    infeasible = F.Candidate(0.0, np.zeros(1), 1e-9)
    assert feasible.objective <= 1.0 < F.INFEASIBLE <= infeasible.objective
    polish = F.Best(feasible_only=True)
    polish.offer(np.zeros(1), infeasible)
    assert polish.candidate is None
    best = F.Best()
    best.offer(np.zeros(1), feasible)
    best.offer(np.ones(1), infeasible)
    assert best.candidate is feasible
    assert not F.converged(np.array([0.5, 0.5, F.INFEASIBLE]), 0.01)  # an infeasible member: not converged
    assert F.converged(np.array([0.5, 0.5, 0.5]), 0.01)


# ------------------------------------------------------------------------- determinism, jobs
TINY = """schema_version: 1
run: {dt: 0.05}
parameters:
  bodies.crank.length: [0.08, 0.12]
  bodies.rocker.length: [0.27, 0.33]
search: {popsize: 3, maxiter: 3, polish_iterations: 3}
targets:
  - {metric: stride_length, value: 0.18, tolerance: 0.0001}
  - {metric: step_height, value: 0.11, tolerance: 0.0001}
"""


def body_of(text: str) -> str:
    """The fitted file without its header (which names the command, and so --jobs)."""
    return "\n".join(line for line in text.splitlines() if not line.startswith(("#   ", HEADER_MARK)))


def test_the_same_seed_gives_the_same_file_serially_over_processes_and_on_dask(tmp_path, monkeypatch):
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    t = tmp_path / "t.yaml"
    t.write_text(TINY)
    out = tmp_path / "fitted.yaml"
    args = (FOURBAR, "--targets", t, "-o", out, "--seed", "7", "--force")
    first = fit_json(*args, code=(0, ExitCode.TARGET_FAILED))
    first_bytes = out.read_bytes()
    again = fit_json(*args, code=(0, ExitCode.TARGET_FAILED))
    assert out.read_bytes() == first_bytes  # the same command: the same bytes
    parallel = fit_json(*args, "--jobs", "2", code=(0, ExitCode.TARGET_FAILED))
    assert body_of(out.read_text()) == body_of(first_bytes.decode())
    other = fit_json(FOURBAR, "--targets", t, "-o", tmp_path / "other.yaml", "--seed", "8",
                     code=(0, ExitCode.TARGET_FAILED))
    assert other["parameters"] != first["parameters"]  # the seed matters
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        remote = fit_json(*args, "--scheduler", cluster.scheduler_address, code=(0, ExitCode.TARGET_FAILED))
    for rep in (again, parallel, remote):
        assert rep["parameters"] == first["parameters"] and rep["cost"] == first["cost"]
        assert rep["evaluations"] == first["evaluations"] and rep["targets"] == first["targets"]


def test_max_evaluations_caps_the_search(tmp_path):
    t = tmp_path / "t.yaml"
    t.write_text(TINY.replace("maxiter: 3", "maxiter: 50"))
    rep = fit_json(FOURBAR, "--targets", t, "-o", tmp_path / "f.yaml", "--max-evaluations", "15",
                   code=(0, ExitCode.TARGET_FAILED))
    population = 3 * 2
    assert 15 - population < rep["evaluations"] <= 15  # a batch that would pass the budget is not started
    assert rep["stages"][0]["evaluations"] == rep["evaluations"]  # one count, the start's evaluation in it
    assert "budget" in rep["stages"][0]["note"]


def test_stages_run_in_order_and_a_tied_field_follows_its_parameter(tmp_path):
    t = tmp_path / "t.yaml"
    t.write_text("""schema_version: 1
run: {dt: 0.05}
parameters:
  bodies.crank.length: [0.08, 0.12]
  bodies.coupler.length: [0.3, 0.4]
  bodies.rocker.length: {same_as: bodies.crank.length, scale: 3.0}   # 0.3 = 3 x 0.1 in the file
stages:
  - {name: crank, parameters: [bodies.crank.length], targets: [stride], popsize: 4, maxiter: 2, polish: false}
  - {name: both, method: local, polish_iterations: 3}
targets:
  - {name: stride, metric: stride_length, value: 0.18, tolerance: 0.001}
  - {name: height, metric: step_height, value: 0.11, tolerance: 0.001}
""")
    out = tmp_path / "fitted.yaml"
    rep = fit_json(FOURBAR, "--targets", t, "-o", out, code=(0, ExitCode.TARGET_FAILED))
    crank, both = rep["stages"]
    assert crank["parameters"] == ["bodies.crank.length"] and crank["targets"] == ["stride"]
    assert both["method"] == "local" and both["generations"] == 0 and both["targets"] == ["stride", "height"]
    after_crank = crank["values"]
    assert after_crank["bodies.coupler.length"] == 0.35  # not free in stage 1: the file's
    assert after_crank["bodies.rocker.length"] == 3.0 * after_crank["bodies.crank.length"]
    # stage 2 starts from stage 1's design: its start cost is that design's, as check scores it
    keys = {p: tuple(int(x) if x.isdigit() else x for x in p.split(".")) for p in after_crank}
    middle = tmp_path / "middle.yaml"
    middle.write_text(rewrite_numbers(read_text(FOURBAR), {keys[p]: v for p, v in after_crank.items()}))
    checked = json.loads(invoke("check", middle, "--targets", t, "--json", code=(0, ExitCode.TARGET_FAILED)).stdout)
    assert both["cost_start"] == pytest.approx(sum(e["weight"] * e["r"] ** 2 for e in checked["targets"]), rel=1e-12)
    assert both["cost"] <= both["cost_start"] and both["values"] == rep["parameters"]
    # the tie holds in the fitted file, exactly
    from horseleg_cli.spec.load import load_spec

    p = rep["parameters"]
    spec = load_spec(out).spec
    assert spec.bodies["rocker"].length == 3.0 * spec.bodies["crank"].length == p["bodies.rocker.length"]
    assert spec.bodies["coupler"].length == p["bodies.coupler.length"]


# ------------------------------------------------------------------------------ output
ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")


def test_off_a_terminal_progress_is_plain_lines_on_stderr_and_the_report_on_stdout(tmp_path):
    """Also: a fitted design that still misses a target is written, and the exit code is 9; an empty
    SOURCE_DATE_EPOCH is ignored rather than crashing the import of scipy."""
    t = tmp_path / "t.yaml"
    t.write_text(TINY + "  - {name: too long, metric: stride_length, min: 1.0}\n")
    exe = Path(sys.executable).with_name("horseleg")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "horseleg_cli"]
    env = {k: v for k, v in os.environ.items() if k not in ("FORCE_COLOR", "HORSELEG_DEBUG")}
    env["SOURCE_DATE_EPOCH"] = ""  # as some CI images set it: scipy's import (numpy's f2py) must not see it
    res = subprocess.run([*cmd, "fit", str(FOURBAR), "--targets", str(t), "-o", str(tmp_path / "f.yaml")],
                         capture_output=True, text=True, env=env, timeout=300)
    assert res.returncode == ExitCode.TARGET_FAILED, res.stderr
    assert not ANSI.search(res.stdout + res.stderr)
    assert "fitted parameters" in res.stdout and "constraints" in res.stdout and "FAIL" in res.stdout
    progress = res.stderr.splitlines()
    assert progress[0].startswith("fit 1/1 fit: start: best cost") and "done" in progress[-1]
    assert all(line.startswith("fit 1/1") for line in progress) and len(progress) <= 12
    assert (tmp_path / "f.yaml").exists() and re.search(r"too long .* FAIL", res.stdout)


KLANN_CRANK = """schema_version: 1
run: {dt: 0.02}
parameters:
  bodies.crank.length: [2.5, 3.5]
search: {method: local, polish_iterations: 2, compass_steps: 1}
targets:
  - {name: stride, metric: stride_length, value: 15.0, tolerance: 0.1}
"""


def test_the_fitted_file_is_drawn_at_its_reference_pose_not_at_t0(tmp_path):
    """Klann's file draws the patent's pose, the crank at 180 deg, though the crank starts at 0 deg:
    the fitted file's coordinates are the fitted linkage at 180 deg (they agree with the fitted
    lengths and the crank pin stays level with its axle, on the -x side)."""
    (tmp_path / "t.yaml").write_text(KLANN_CRANK)
    out = tmp_path / "fitted.yaml"
    rep = fit_json(ROOT / "mechanisms" / "klann.yaml", "--targets", tmp_path / "t.yaml", "-o", out, code=(0, 9))
    crank = rep["parameters"]["bodies.crank.length"]
    assert crank != pytest.approx(2.976, abs=1e-3)  # the fit moved it
    points = yaml.safe_load(out.read_text())["points"]
    (ax, ay), (px, py) = points["crank_axle"], points["crank_pin"]
    assert py == pytest.approx(ay, abs=1e-9) and ax - px == pytest.approx(crank, abs=1e-9)
    assert_points_agree_with_lengths(yaml.safe_load(out.read_text()), tol=1e-9)


# ------------------------------------------------------------------------------ the conditioning's least value
@pytest.mark.parametrize("file, sets", [
    ("theo_jansen.yaml", ()),
    ("horse_leg.yaml", ()),
    ("klann.yaml", ()),
    ("fourbar_crank_rocker.yaml", ()),
    ("fourbar_crank_rocker.yaml", (("bodies.crank.length", 0.2499),)),  # within 0.1 mm of the change point
    ("fourbar_crank_rocker.yaml", (("bodies.crank.length", 0.24),)),
    ("slider_crank.yaml", ()),
])
def test_the_least_conditioning_is_the_minimum_over_every_sample_to_the_bit(file, sets):
    """`least_conditioning` computes the singular values of a few poses and bounds the others
    (Weyl): its answer must be exactly min(conditioning_of), also near a toggle, where the bound
    clears few samples, and on a run that stops there."""
    path = ROOT / "mechanisms" / file
    request = RunRequest(read_text(path), str(path), 0, "x", RunOptions(dt=0.001),
                         tuple(Override(p, v) for p, v in sets))
    outcome = execute(request)
    assert len(outcome.trajectory) > 100
    every = F.conditioning_of(outcome.model, outcome.trajectory)
    least = float(np.min(every))
    assert F.least_conditioning(outcome.model, outcome.trajectory) == least
    # with a floor: the same number below it; above it, a sample's value that clears it
    for floor in (0.5 * least, least, 2.0 * least, float(np.median(every))):
        got = F.least_conditioning(outcome.model, outcome.trajectory, floor)
        assert got == least if least < floor else (got >= floor and got in every)


# ------------------------------------------------------------------------------ a generation batched
JANSEN_FIVE = """schema_version: 1
run: {dt: 0.02}
parameters:
  bodies.crank.length: [12.0, 18.75]
  bodies.bar_j.length: [40.0, 62.5]
  bodies.bar_k.length: [49.5, 77.4]
  bodies.bar_c.length: [31.4, 49.1]
  bodies.bar_f.length: [31.5, 49.25]
constraints: {conditioning: 1.0e-4}
targets:
  - {name: stride, metric: stride_length, value: 0.068, tolerance: 0.001}
  - {name: lift, metric: step_height, min: 0.02}
"""


def test_a_generation_evaluated_batched_equals_its_candidates_one_by_one(tmp_path, monkeypatch):
    """One DE generation's worth of candidates over the bounds (some lock up, some do not assemble,
    some turn): `evaluate_many` solves their runs in one closed-form call, and every candidate is
    the one `evaluate` gives alone, to the bit: cost, residuals, violation and its reasons, and the
    conditioning."""
    from horseleg_cli.core import constructive

    t = tmp_path / "t.yaml"
    t.write_text(JANSEN_FIVE)
    plan = F.plan_fit(read_text(JANSEN), str(JANSEN), load_targets(t))
    x = np.array([p.start for p in plan.free])
    lo, hi = np.array([p.low for p in plan.free]), np.array([p.high for p in plan.free])
    objective = F.make_objective(plan, x, (0, 1, 2, 3, 4), (0, 1), 0.02, 1.0e-4, True)
    zs = [x] + [lo + u * (hi - lo) for u in np.random.default_rng(5).uniform(size=(44, 5))]
    one = [objective.evaluate(z) for z in zs]
    sets = []
    real = constructive.solve_runs
    monkeypatch.setattr(constructive, "solve_runs", lambda d, models, *a, **k: sets.append(len(models))
                        or real(d, models, *a, **k))
    many = objective.evaluate_many(zs)
    assert max(sets) >= 10  # the candidates that assemble were solved together
    kinds = {r[0] for c in one for r in c.reasons}
    assert {"assembly", "cycle"} <= kinds and sum(c.feasible for c in one) >= 5
    for a, b in zip(one, many, strict=True):
        assert (a.cost, a.violation, a.reasons) == (b.cost, b.violation, b.reasons)
        assert np.array_equal(a.residuals, b.residuals)
        assert a.conditioning == b.conditioning or (np.isnan(a.conditioning) and np.isnan(b.conditioning))
