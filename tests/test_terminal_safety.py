"""Text from a file is shown, never obeyed: escape and OSC sequences, carriage returns, newlines and
bidirectional marks in a run name, an attribute, a YAML key or a target name print as their escapes
in every message and table (`errors.visible`), rich's markup and emoji codes are not interpreted in
them, and the JUnit report stays valid XML."""

from __future__ import annotations

import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import pytest
from results_fixtures import MECH, invoke, runner, single_run

from horseleg_cli.cli.app import app

ATTACK = "\x1b]0;owned\x07\x1b[2J\rforged line\n\u202eevil"
CONTROL = ("\x1b", "\x07", "\r", "\u202e")


def _clean(text: str) -> None:
    for ch in CONTROL:
        assert ch not in text, repr(text[:400])
    assert "\nforged line" not in text


@pytest.fixture(scope="module")
def hostile_results(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("hostile")
    src = single_run(d, "fourbar_crank_rocker", "kinematic")
    h5 = d / "hostile.h5"
    shutil.copy(src, h5)
    with h5py.File(h5, "a") as f:
        (old,) = list(f["runs"])
        f["runs"].move(old, "0000_" + ATTACK)
        run = f["runs"]["0000_" + ATTACK]
        run.attrs["message"] = ATTACK
        run.attrs["mechanism"] = ATTACK
        f.attrs["command"] = ATTACK
    return h5


@pytest.mark.parametrize("command", [["info"], ["info", "--datasets"], ["summary"]])
def test_names_and_attributes_of_a_results_file_print_as_text(hostile_results, command):
    res = runner.invoke(app, [command[0], str(hostile_results), *command[1:]])
    assert res.exit_code in (0, 8), res.stderr
    _clean(res.stdout)
    _clean(res.stderr)
    assert "\\x1b" in res.stdout + res.stderr  # shown, as its escape


def test_an_unknown_yaml_key_in_an_error_prints_as_text(tmp_path):
    text = (MECH / "fourbar_crank_rocker.yaml").read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text(text + '"\\e]0;owned\\a\\e[2Jbogus": 1\n', encoding="utf-8")
    res = runner.invoke(app, ["validate", str(bad)])
    assert res.exit_code == 4
    _clean(res.stderr)
    assert "bogus" in res.stderr


def test_a_target_name_prints_as_text_and_keeps_the_junit_report_valid(tmp_path):
    targets = tmp_path / "t.yaml"
    targets.write_text('schema_version: 1\ntargets:\n  - name: "\\e]0;owned\\a\\x01[bold]red[/bold] :x:"\n'
                       "    status: ok\n", encoding="utf-8")
    report = tmp_path / "r.xml"
    res = invoke("check", MECH / "fourbar_crank_rocker.yaml", "--targets", targets, "--junit", report)
    _clean(res.stdout)
    assert "[bold]red[/bold]" in res.stdout and ":x:" in res.stdout  # markup and emoji codes stay text
    case = ET.parse(report).getroot().find(".//testcase")  # parses: no control character in the XML
    assert case is not None and "\\x01" in case.get("name")


def test_emoji_codes_in_a_file_name_are_not_replaced(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    shutil.copy(MECH / "fourbar_crank_rocker.yaml", tmp_path / "design:x:v2.yaml")
    res = invoke("simulate", "design:x:v2.yaml", "--t-end", "0.05", "-o", "d.h5")
    assert "design:x:v2.yaml" in res.stdout and "❌" not in res.stdout
