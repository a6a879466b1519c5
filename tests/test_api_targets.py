"""`hl.load_targets` and `hl.Targets`: a targets file in memory is checked and fitted exactly as the
file is, and its variants (`replace`, `map_targets`, `targets_only`) are what they say."""

from __future__ import annotations

from pathlib import Path

import pytest

import horseleg_cli as hl
from horseleg_cli.errors import InputFileError, OutputExistsError, SpecError

ROOT = Path(__file__).resolve().parents[1]
FOURBAR = ROOT / "mechanisms" / "fourbar_crank_rocker.yaml"
JANSEN = ROOT / "mechanisms" / "theo_jansen.yaml"

FIT_FILE = """\
schema_version: 1
run: {dt: 0.02}
parameters: {bodies.crank.length: [0.09, 0.11], bodies.rocker.length: [0.29, 0.31]}
search: {method: local, polish_iterations: 3, compass_steps: 0}
targets:
  - {name: stroke, metric: stroke, value: 0.2, tolerance: 0.001}
  - {name: length, metric: path_length, min: 0.0}
"""


def _file(tmp_path: Path, text: str = FIT_FILE) -> Path:
    path = tmp_path / "t.targets.yaml"
    path.write_text(text)
    return path


def _rows(report: dict) -> list[tuple]:
    return [(t["name"], t["got"], t["pass"], t["r"]) for t in report["targets"]]


def test_a_loaded_file_checks_as_its_path(tmp_path):
    path = _file(tmp_path)
    t = hl.load_targets(path)
    assert t.path == path and t.file == str(path) and t.text == FIT_FILE and len(t) == 2
    assert [g["name"] for g in t.targets] == ["stroke", "length"]
    assert _rows(hl.check(FOURBAR, t)) == _rows(hl.check([FOURBAR], [path]))


def test_targets_only_checks_a_mechanism_the_parameters_do_not_name(tmp_path):
    t = hl.load_targets(_file(tmp_path))
    jansen = hl.load(JANSEN)
    # Jansen has no body `rocker`: check refuses the whole file for the fit's parameter ...
    assert hl.check(jansen, t)["files"][0]["exit_code"] == 4
    only = t.targets_only()
    assert "parameters" not in only.data and "search" not in only.data and only.path is None
    # ... and the targets alone check it; every other block is kept
    report = hl.check(jansen, only)
    assert report["files"][0]["error"] is None and [r["name"] for r in report["targets"]] == ["stroke", "length"]
    assert only.data["run"] == {"dt": 0.02}


def test_variants_change_what_they_say_and_leave_the_original_alone(tmp_path):
    t = hl.load_targets(_file(tmp_path))
    heavier = t.map_targets(lambda g: {**g, "weight": 3.0} if g["name"] == "stroke" else g)
    assert [g.get("weight") for g in heavier.targets] == [3.0, None]
    assert [g.get("weight") for g in t.targets] == [None, None]
    dropped = t.map_targets(lambda g: None if g["name"] == "length" else g)
    assert [g["name"] for g in dropped.targets] == ["stroke"]
    fine = t.replace(run={"dt": 0.005})
    assert fine.loaded.spec.run.dt == 0.005 and t.loaded.spec.run.dt == 0.02
    assert "run" not in t.replace(run=None).data
    # the checked value follows the variant: the same stroke, a tolerance ten times wider
    wide = t.map_targets(lambda g: {**g, "tolerance": 0.01} if g["name"] == "stroke" else g)
    narrow_r, wide_r = (next(r["r"] for r in hl.check(FOURBAR, x)["targets"] if r["name"] == "stroke")
                        for x in (t, wide))
    assert wide_r == pytest.approx(narrow_r / 10, rel=1e-12)


def test_an_invalid_variant_is_a_spec_error_naming_the_field(tmp_path):
    t = hl.load_targets(_file(tmp_path))
    with pytest.raises(SpecError) as err:
        t.map_targets(lambda g: {**g, "tolerance": -1.0} if g["name"] == "stroke" else g)
    assert "tolerance" in str(err.value) and "(changed)" in str(err.value)
    with pytest.raises(SpecError):
        t.replace(targets=[])
    with pytest.raises(InputFileError):
        hl.load_targets(tmp_path / "missing.yaml")


def test_fit_takes_a_targets_and_gives_the_files_fit(tmp_path, monkeypatch):
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    path = _file(tmp_path)
    by_path = hl.fit(FOURBAR, path, seed=1)
    by_object = hl.fit(FOURBAR, hl.load_targets(path), seed=1)
    assert by_object.parameters == by_path.parameters and by_object.cost == by_path.cost
    assert by_object.text == by_path.text  # the header names the file either way


def test_text_loads_as_the_file_does(tmp_path):
    from_text = hl.loads_targets(FIT_FILE, file="inline.yaml")
    assert from_text.file == "inline.yaml" and from_text.path is None and from_text.data == hl.load_targets(
        _file(tmp_path)).data
    with pytest.raises(SpecError) as err:
        hl.loads_targets("schema_version: 1\ntargets: []\n", file="empty.yaml")
    assert "empty.yaml" in str(err.value)


def test_save_writes_the_text_and_never_over_the_file_it_read(tmp_path):
    path = _file(tmp_path)
    t = hl.load_targets(path)
    with pytest.raises(OutputExistsError):
        t.targets_only().save(path)
    out = t.targets_only().save(tmp_path / "only.yaml")
    assert hl.load_targets(out).data == t.targets_only().data
