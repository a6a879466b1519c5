"""`horseleg fit`'s bad input: each a one-screen error naming the file, line and field, with the
documented exit code, no traceback, and no output file."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

from horseleg_cli.cli.app import app
from horseleg_cli.errors import ExitCode

ROOT = Path(__file__).resolve().parents[1]
FOURBAR = ROOT / "mechanisms" / "fourbar_crank_rocker.yaml"
runner = CliRunner()

GOOD = """schema_version: 1
run: {dt: 0.05}
parameters:
  bodies.crank.length: [0.08, 0.12]
search: {popsize: 2, maxiter: 1, polish: false}
targets:
  - {metric: stride_length, value: 0.17, tolerance: 0.01}
"""


def fit(tmp_path: Path, targets: str, mechanism: Path = FOURBAR, code: int = 0, *extra: str):
    t = tmp_path / "t.yaml"
    t.write_text(targets)
    out = tmp_path / "fitted.yaml"
    res = runner.invoke(app, ["fit", str(mechanism), "--targets", str(t), "-o", str(out), *extra])
    text = res.stdout + res.stderr
    assert res.exit_code == code, f"exit {res.exit_code}, wanted {code}: {text}"
    assert "Traceback" not in text and "internal error" not in text, text
    if code not in (0, ExitCode.TARGET_FAILED, ExitCode.OUTPUT_EXISTS):
        assert not out.exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no temporary file left
    return " ".join(text.split())


def line_of(text: str, needle: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if needle in line)


def test_an_unknown_parameter_path_names_its_line_and_the_nearest_field(tmp_path):
    body = GOOD.replace("bodies.crank.length", "bodies.crank.lenght")
    msg = fit(tmp_path, body, code=ExitCode.SPEC)
    assert f"t.yaml:{line_of(body, 'lenght')}:" in msg and "did you mean 'length'" in msg


@pytest.mark.parametrize("bounds, words", [("[0.12, 0.08]", "must have low < high"),
                                           ("[0.1, 0.1]", "must have low < high"),
                                           ("[]", "bounds are [low, high], two numbers (got 0 values)"),
                                           ("[0.08]", "two numbers (got 1 value)"),
                                           ("0.1", "[low, high] bounds or {same_as: PATH}")])
def test_empty_or_inverted_bounds_are_errors_with_their_line(tmp_path, bounds, words):
    body = GOOD.replace("[0.08, 0.12]", bounds)
    msg = fit(tmp_path, body, code=ExitCode.SPEC)
    assert f"t.yaml:{line_of(body, 'bodies.crank')}:" in msg and words in msg


def test_a_start_outside_the_bounds_names_both_files(tmp_path):
    body = GOOD.replace("[0.08, 0.12]", "[0.11, 0.12]")
    msg = fit(tmp_path, body, code=ExitCode.SPEC)
    mech_line = line_of(FOURBAR.read_text(), "crank:   {type: bar")
    assert f"t.yaml:{line_of(body, 'bodies.crank')}:" in msg and "outside the bounds [0.11, 0.12]" in msg
    assert f"fourbar_crank_rocker.yaml:{mech_line}:" in msg and "0.1" in msg


def test_a_field_the_file_does_not_write_cannot_be_fitted_in_place(tmp_path):
    body = GOOD.replace("bodies.crank.length: [0.08, 0.12]", "analysis.rtol: [1, 20]")
    msg = fit(tmp_path, body, code=ExitCode.SPEC)
    assert "writes no value at analysis.rtol" in msg and f"t.yaml:{line_of(body, 'analysis.rtol')}:" in msg


def test_a_targets_file_without_parameters(tmp_path):
    body = GOOD.replace("parameters:\n  bodies.crank.length: [0.08, 0.12]\n", "")
    msg = fit(tmp_path, body, code=ExitCode.SPEC)
    assert "fit needs free parameters" in msg and "t.yaml" in msg


def test_a_start_that_does_not_assemble(tmp_path):
    broken = tmp_path / "broken.yaml"
    # coupler + rocker 0.2 m cannot reach across |AQ| = 0.3 m
    broken.write_text(FOURBAR.read_text().replace("length: 0.35,", "length: 0.10,").replace("length: 0.30,",
                                                                                            "length: 0.10,"))
    msg = fit(tmp_path, GOOD, broken, code=ExitCode.MODEL)
    assert "does not assemble" in msg and "broken.yaml" in msg


def test_a_start_that_does_not_assemble_at_a_constraint_level(tmp_path):
    slider = ROOT / "mechanisms" / "horse_leg.yaml"  # L3's levels: the start must assemble at each
    body = """schema_version: 1
run: {dt: 0.2, analysis: kinematic}
parameters:
  drivers.L3.levels.max: [0.1, 0.3]
constraints: {drivers: {L3: [min, 0.4]}}
targets:
  - {metric: duty_factor, min: 0.1}
"""
    msg = fit(tmp_path, body, slider, code=ExitCode.MODEL)
    assert "start design does not assemble" in msg and "L3=0.4" in msg


def test_stage_and_constraint_names_are_checked_with_their_lines(tmp_path):
    body = GOOD + """stages:
  - {parameters: [bodies.crank.lenght]}
  - {targets: [stride]}
constraints: {above_lowest: {points: [Z]}, drivers: {crank2: [1]}}
"""
    msg = fit(tmp_path, body, code=ExitCode.SPEC)
    assert f"t.yaml:{line_of(body, 'bodies.crank.lenght')}:" in msg and "not a free parameter" in msg
    assert "no point named 'Z'" in msg and "no driver named 'crank2'" in msg
    body = GOOD + "stages:\n  - {targets: [stride]}\n"
    msg = fit(tmp_path, body, code=ExitCode.SPEC)
    assert f"t.yaml:{line_of(body, 'stride]')}:" in msg and "no target named 'stride'" in msg
    assert "stride_length" in msg  # the names there are


def test_a_tie_must_follow_a_free_parameter(tmp_path):
    body = GOOD.replace("  bodies.crank.length: [0.08, 0.12]\n",
                        "  bodies.crank.length: [0.08, 0.12]\n  bodies.rocker.length: {same_as: bodies.crank.lenght}\n")
    msg = fit(tmp_path, body, code=ExitCode.SPEC)
    assert "same_as 'bodies.crank.lenght' must name a parameter with bounds" in msg
    assert "did you mean 'bodies.crank.length'" in msg


def test_an_existing_output_needs_force_and_is_refused_before_any_work(tmp_path):
    (tmp_path / "fitted.yaml").write_text("keep me\n")
    msg = fit(tmp_path, GOOD, code=ExitCode.OUTPUT_EXISTS)
    assert "already exists" in msg and "--force" in msg and "evaluations" not in msg
    assert (tmp_path / "fitted.yaml").read_text() == "keep me\n"


@pytest.mark.parametrize("option", [["--jobs", "0"], ["--max-evaluations", "0"], ["--seed", "-1"]])
def test_bad_options_are_usage_errors(tmp_path, option):
    fit(tmp_path, GOOD, FOURBAR, ExitCode.USAGE, *option)


def test_no_feasible_candidate_writes_nothing_and_exits_10(tmp_path):
    body = GOOD + "constraints: {conditioning: 0.9}\n"  # no four-bar is that well conditioned
    msg = fit(tmp_path, body, code=ExitCode.FIT_INFEASIBLE)
    assert "no candidate within the bounds meets the constraints" in msg and "nothing written" in msg
    assert re.search(r"conditioning [0-9.e-]+ is below the floor 0.9", msg)


def test_a_bound_of_1e308_is_a_targets_file_error(tmp_path):
    t = tmp_path / "t.yaml"
    t.write_text("schema_version: 1\nparameters:\n  bodies.crank.length: [0.05, 1e308]\ntargets:\n  - status: ok\n")
    res = runner.invoke(app, ["fit", str(ROOT / "mechanisms" / "fourbar_crank_rocker.yaml"), "--targets", str(t),
                              "-o", str(tmp_path / "f.yaml")])
    assert res.exit_code == 4 and f"{t}:3:" in " ".join(res.stderr.split()), res.stderr
    assert not (tmp_path / "f.yaml").exists()


# ------------------------------------------------------------------------------------ budget
@pytest.mark.parametrize("search, extra, words", [
    # 1,500 candidates (popsize 1500 x 1 parameter) and the start: more than 10
    ("{popsize: 1500, maxiter: 1}", ("--max-evaluations", "10"),
     ["stage 'fit'", "first population of 1,500 candidates", "1,501 evaluations", "budget of 10",
      "--max-evaluations raises it"]),
    # without the option, the default budget of 100,000 evaluations: 100,000 x 1 and the start
    ("{popsize: 100000, maxiter: 1}", (), ["100,001 evaluations", "budget of 100,000", "--max-evaluations"]),
    # 1,000 candidates of 2 numbers, three batches held: 3 x 1,000 x (512 + 16) bytes = 1.51 MiB > 1 MiB
    ("{popsize: 1000, maxiter: 1}", ("--max-memory", "1M"), ["about 1.51 MiB of memory", "1,000 candidates",
                                                             "budget of 1 MiB", "--max-memory raises it"]),
])
def test_a_first_population_over_the_evaluation_budget_is_refused_before_anything_runs(tmp_path, search, extra, words):
    import time

    t0 = time.perf_counter()
    msg = fit(tmp_path, GOOD.replace("{popsize: 2, maxiter: 1, polish: false}", search), FOURBAR,
              ExitCode.USAGE, *extra)
    assert time.perf_counter() - t0 < 5.0  # no candidate was evaluated (one takes 30 ms)
    for w in words:
        assert w in msg, (w, msg)


def test_the_evaluation_budget_covers_every_stage_and_is_never_exceeded(tmp_path):
    """A budget that lets the first stage's search start stops it and skips the second: the
    evaluations, counted once (the stages' counts add up to the total), are at most the budget."""
    import json

    body = GOOD.replace("search: {popsize: 2, maxiter: 1, polish: false}", """search: {popsize: 3, maxiter: 20}
stages:
  - {name: first}
  - {name: second, method: local}""")
    t = tmp_path / "t.yaml"
    t.write_text(body)
    res = runner.invoke(app, ["fit", str(FOURBAR), "--targets", str(t), "-o", str(tmp_path / "f.yaml"),
                              "--max-evaluations", "12", "--json"])
    assert res.exit_code in (0, ExitCode.TARGET_FAILED), res.stdout + res.stderr
    rep = json.loads(res.stdout)
    first, second = rep["stages"]
    assert rep["evaluations"] <= 12 and rep["evaluations"] >= 12 - 5  # a generation is 5 candidates
    assert first["evaluations"] + second["evaluations"] == rep["evaluations"]
    assert "budget" in first["note"] and "budget" in second["note"]
