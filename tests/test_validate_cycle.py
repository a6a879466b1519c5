"""`validate`: the whole-cycle check runs on the batched solver at every driver level and reports
what the sequential pass would; a mechanism whose reference pose is a toggle is named as such.

- a reference pose at a toggle (exactly assembled, or one Newton would have to start from) is "at a
  singular pose", with the joints of the near-dependency, exit 6, and no LAPACK warning, traceback
  or misleading "redundant constraints"/"does not assemble";
- a four-bar whose crank cannot turn fully stops the cycle with the status, time, driver values and
  joints the sequential kinematic pass gives on the same grid.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from stopping_mechanisms import LOCKING  # a four-bar whose crank cannot turn fully
from test_zero_samples import TOGGLE  # a four-bar whose reference pose is a toggle (its coupler COUPLER)
from typer.testing import CliRunner

from horseleg_cli.cli.app import app
from horseleg_cli.core import kinematics as K
from horseleg_cli.errors import ExitCode, NumericalError
from horseleg_cli.model.compile import compile_model
from horseleg_cli.simulation.cycle_check import STEPS_PER_CYCLE, check_full_cycle
from horseleg_cli.simulation.run import period_of, resolve_drivers
from horseleg_cli.spec.load import parse_spec

runner = CliRunner()
ROOT = Path(__file__).resolve().parents[1]

@pytest.mark.parametrize("coupler", ["0.35", "0.3501"])  # assembled exactly / Newton would start there
def test_validate_names_a_toggle_at_the_reference_pose(tmp_path, coupler):
    src = tmp_path / "toggle.yaml"
    src.write_text(TOGGLE.replace("COUPLER", coupler))
    res = runner.invoke(app, ["validate", str(src)])
    text = " ".join(res.stderr.split())
    assert res.exit_code == ExitCode.NUMERICAL, res.stderr
    assert f"{src}: the mechanism is at a singular pose at the reference pose" in text
    owners = next(line for line in res.stderr.splitlines() if "joints involved" in line)
    assert {"A", "B", "Q"} <= set(owners.split(": ")[1].split(", "))
    for wrong in ("LinAlgWarning", "Traceback", "redundant", "does not assemble", "inf m"):
        assert wrong not in text, wrong


def test_the_cycle_check_reports_what_the_sequential_pass_gives():
    model = compile_model(parse_spec(LOCKING, "locking.yaml"))
    cycles = check_full_cycle(model, LOCKING, "locking.yaml")
    assert [dict(c.levels)["L3"] for c in cycles] == ["min", "avg", "max"]  # every level
    assert any(c.status != "ok" for c in cycles)
    for cycle in cycles:
        functions, _ = resolve_drivers(model, cycle.levels)
        t_end = period_of(model, functions)
        times = K.time_grid(t_end, t_end / STEPS_PER_CYCLE)
        if cycle.status == "ok":  # this level turns fully: so does the sequential pass
            assert len(K.solve_kinematics(model, None, times, functions, method="sequential")) == cycle.samples
            continue
        with pytest.raises(NumericalError) as seq:
            K.solve_kinematics(model, None, times, functions, method="sequential")
        # the same stop: status, time, driver values, joints, samples kept (the residual a diverging
        # Newton ends with is not part of it: it starts from poses that agree to round-off)
        assert (cycle.status, cycle.details) == (seq.value.status, seq.value.details)
        assert _without_residual(cycle.message) == _without_residual(seq.value.message)
        assert cycle.samples == len(seq.value.partial) < len(times)


def _without_residual(message: str) -> str:
    return re.sub(r" \(residual [^)]*\)", "", message)


def test_validate_stops_at_the_lock_up_with_its_joints(tmp_path):
    src = tmp_path / "locking.yaml"
    src.write_text(LOCKING)
    res = runner.invoke(app, ["validate", str(src)])
    assert res.exit_code == ExitCode.NUMERICAL, res.stderr
    text = " ".join(res.stderr.split())
    assert "does not complete its cycle" in text and "joints involved" in text and "Traceback" not in text


def test_a_free_mechanism_drawn_with_rounded_coordinates_is_warned_with_the_shift(tmp_path):
    """An undriven four-bar starts a dynamic run where it assembles; drawn with B rounded to 4 digits
    that is up to tens of micrometres off the drawing, and validate says by how much. Drawn with B on
    the circle intersection to full precision, it says nothing."""
    import math

    text = (ROOT / "mechanisms" / "fourbar_crank_rocker.yaml").read_text()
    start = text.index("drivers:")
    text = text[:start] + "drivers: {}\n\n" + text[text.index("end_effector:"):]
    text = text[: text.index("expect:")] if "expect:" in text else text
    # B from A = (0.1, 0) and Q = (0.4, 0) with |AB| = 0.35, |QB| = 0.30, above the ground line
    d = 0.3
    a = (0.35**2 - 0.30**2 + d * d) / (2 * d)
    exact = (0.1 + a, math.sqrt(0.35**2 - a * a))
    results = {}
    for name, b in (("rounded", (round(exact[0], 4), round(exact[1], 4))), ("exact", exact)):
        f = tmp_path / f"{name}.yaml"
        f.write_text(text.replace("B: [0.30417, 0.28428]", f"B: [{b[0]!r}, {b[1]!r}]"))
        res = runner.invoke(app, ["validate", str(f), "--pose-only", "--json"])
        assert res.exit_code == 0, res.stderr
        results[name] = json.loads(res.stdout)
    rounded, exact_report = results["rounded"], results["exact"]
    assert 1e-6 < rounded["reference_shift"]["m"] < 1e-4
    assert any("do not quite close the loops" in w for w in rounded["warnings"])
    assert exact_report["reference_shift"]["m"] < 1e-12 and exact_report["reference_shift"]["rad"] < 1e-12
    assert not any("close the loops" in w for w in exact_report["warnings"])
