"""What no output may do, whatever the user types or a results file holds: delete or overwrite a file
horseleg did not write, replace one of the command's inputs, or leave its directory.

Each test is an attack that once succeeded: `export --force` emptied the directory it wrote into
(the input results file included), a run named `..` wrote CSV files into the parent directory,
and `--force` let `check --junit`, `fit -o`, `plot -o` and `animate -o` replace their own input."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import h5py
import pytest
from results_fixtures import MECH, ONE_PERIOD, invoke, runner, single_run

from horseleg_cli.cli.app import app
from horseleg_cli.errors import ExitCode
from horseleg_cli.io.outputs import MANIFEST, safe_name

FOURBAR = MECH / "fourbar_crank_rocker.yaml"


@pytest.fixture(scope="module")
def run_file(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("fb")
    return single_run(d, "fourbar_crank_rocker", "kinematic")


def _copy(src: Path, folder: Path, name: str = "run.h5") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    dst = folder / name
    shutil.copy(src, dst)
    return dst


def _tree(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


# --------------------------------------------------------------------------- export --force
def test_export_force_into_the_results_folder_keeps_every_file_of_the_user(run_file, tmp_path):
    res = tmp_path / "res"
    h5 = _copy(run_file, res)
    (res / "notes.txt").write_text("notes")
    before = h5.read_bytes()
    invoke("export", h5, "--csv", res, code=ExitCode.OUTPUT_EXISTS)  # not empty: --force is needed
    invoke("export", h5, "--csv", res, "--force")
    assert (res / "notes.txt").read_text() == "notes" and h5.read_bytes() == before
    assert (res / "metrics.csv").is_file() and (res / "0000_fourbar_crank_rocker" / "drivers.csv").is_file()
    assert (res / MANIFEST).is_file()


def test_export_force_into_the_working_directory_wipes_nothing(run_file, tmp_path, monkeypatch):
    work = tmp_path / "work"
    h5 = _copy(run_file, work)
    (work / "sub").mkdir()
    (work / "sub" / "keep.yaml").write_text("x: 1")
    monkeypatch.chdir(work)
    invoke("export", h5.name, "--csv", str(work), "--force")
    invoke("export", h5.name, "--csv", ".", "--force")  # again, through '.'
    assert (work / "sub" / "keep.yaml").read_text() == "x: 1" and (work / "run.h5").is_file()
    assert not [p for p in work.rglob("*") if ".tmp-" in p.name]


def test_a_second_export_replaces_only_its_own_unchanged_files(run_file, tmp_path):
    sweep = tmp_path / "sweep.h5"
    invoke("sweep", FOURBAR, "--set", "bodies.crank.length=0.1,0.11", *ONE_PERIOD, "-o", sweep)
    out = tmp_path / "csv"
    invoke("export", sweep, "--csv", out)
    first = set(_tree(out))
    invoke("export", sweep, "--csv", out, "--run", "1", "--force")  # run 0's files are horseleg's: removed
    kept = _tree(out)
    assert not any(k.startswith("0000_") for k in kept) and any(k.startswith("0001_") for k in kept)
    assert set(kept) <= first | {MANIFEST}
    # a file the user changed since is theirs: refused, and nothing moves
    (out / "metrics.csv").write_text("my own notes\n")
    before = _tree(out)
    res = invoke("export", sweep, "--csv", out, "--force", code=ExitCode.OUTPUT_EXISTS)
    assert "metrics.csv" in res.stderr and _tree(out) == before


def test_a_link_inside_the_directory_is_not_written_through(run_file, tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    out = tmp_path / "csv"
    out.mkdir()
    (out / "0000_fourbar_crank_rocker").symlink_to(elsewhere, target_is_directory=True)
    invoke("export", run_file, "--csv", out, "--force", code=ExitCode.INPUT_FILE)
    assert list(elsewhere.iterdir()) == []


@pytest.mark.parametrize("how", ["symlink", "dot", "sub/.."])
def test_export_onto_a_link_or_a_relative_directory(run_file, tmp_path, monkeypatch, how):
    target = tmp_path / "real"
    target.mkdir()
    monkeypatch.chdir(tmp_path)
    if how == "symlink":
        (tmp_path / "link").symlink_to(target, target_is_directory=True)
        arg = "link"
    elif how == "dot":
        monkeypatch.chdir(target)
        arg = "."
    else:
        (target / "sub").mkdir()
        arg = "real/sub/.."
    invoke("export", run_file, "--csv", arg, "--force")
    assert (target / "metrics.csv").is_file()


def test_export_onto_a_file_is_an_output_problem_not_a_missing_force(run_file, tmp_path):
    f = tmp_path / "f.csv"
    f.write_text("mine")
    res = invoke("export", run_file, "--csv", f, "--force", code=ExitCode.INPUT_FILE)
    assert "not a directory" in res.stderr and f.read_text() == "mine"


# ------------------------------------------------------------------ names from the results file
def _renamed(src: Path, folder: Path, name: str) -> Path:
    h5 = _copy(src, folder, "hostile.h5")
    with h5py.File(h5, "a") as f:
        (old,) = list(f["runs"])
        f["runs"].move(old, name)
    return h5


@pytest.mark.parametrize("name", ["..", ".hidden", "a\nb", "x\x1b]0;owned\x07y", "\u202egnp.exe", "a/b", "c" * 10_000])
def test_a_run_name_cannot_lead_export_out_of_its_directory(run_file, tmp_path, name):
    if "/" in name:  # HDF5 cannot name a group with '/': a nested group stands for it
        h5 = _copy(run_file, tmp_path / "in", "hostile.h5")
        with h5py.File(h5, "a") as f:
            (old,) = list(f["runs"])
            f["runs"].create_group("a")
            f["runs"].move(old, "a/b")
    else:
        h5 = _renamed(run_file, tmp_path / "in", name)
    out = tmp_path / "box" / "csv"
    out.parent.mkdir()
    result = runner.invoke(app, ["export", str(h5), "--csv", str(out)])
    assert result.exit_code in (0, ExitCode.RESULTS), result.stderr
    assert "Traceback" not in result.stdout + result.stderr
    assert sorted(p.name for p in (tmp_path / "box").iterdir()) == (["csv"] if result.exit_code == 0 else [])
    if result.exit_code == 0:
        for p in out.rglob("*"):
            assert p.resolve().is_relative_to(out.resolve())
            assert len(os.fsencode(p.name)) <= 255 and all(ch.isprintable() for ch in p.name), p.name


def test_safe_names_are_one_printable_component_and_distinct():
    taken: set[str] = set()
    names = [safe_name(n, taken) for n in ["..", "..", ".", "", "a/b", "a\\b", "A\\B", "x\ny", "\u202e", "z" * 999]]
    assert len(set(n.casefold() for n in names)) == len(names)
    for n in names:
        assert n not in ("", ".", "..") and "/" not in n and "\\" not in n and not n.startswith(".")
        assert all(ch.isprintable() for ch in n) and len(n.encode()) <= 140
    assert safe_name("z" * 999) != safe_name("z" * 998)  # cut, but told apart by the hash


# -------------------------------------------------------------------- --force never replaces an input
def test_check_junit_never_replaces_the_mechanism_or_the_targets(tmp_path):
    mech = tmp_path / "in.yaml"
    shutil.copy(FOURBAR, mech)
    targets = tmp_path / "t.yaml"
    targets.write_text("schema_version: 1\ntargets:\n  - status: ok\n")
    for victim in (mech, targets):
        before = victim.read_bytes()
        res = invoke("check", mech, "--targets", targets, "--junit", victim, "--force", code=ExitCode.INPUT_FILE)
        assert "input" in res.stderr and victim.read_bytes() == before


def test_check_junit_does_not_overwrite_a_report_that_appears_meanwhile(tmp_path, monkeypatch):
    from horseleg_cli.check import evaluate

    report = tmp_path / "r.xml"
    original = evaluate.run_plans

    def run_and_race(*args, **kwargs):
        out = original(*args, **kwargs)
        report.write_text("someone else's")
        return out

    monkeypatch.setattr(evaluate, "run_plans", run_and_race)
    targets = tmp_path / "t.yaml"
    targets.write_text("schema_version: 1\ntargets:\n  - status: ok\n")
    invoke("check", FOURBAR, "--targets", targets, "--junit", report, code=ExitCode.OUTPUT_EXISTS)
    assert report.read_text() == "someone else's"


# the smallest budget the example's fit accepts: its start and a first population of 4 x 5 candidates
FIRST_GENERATION = "21"


def test_fit_never_replaces_its_start_file_targets_or_reference(tmp_path):
    src = Path(__file__).resolve().parents[1] / "docs" / "examples" / "fitting"
    for f in ("fourbar_coupler.yaml", "coupler_targets.yaml", "coupler_path.csv"):
        shutil.copy(src / f, tmp_path / f)
    start, targets, ref = (tmp_path / f for f in ("fourbar_coupler.yaml", "coupler_targets.yaml", "coupler_path.csv"))
    for victim in (start, targets, ref):
        before = victim.read_bytes()
        invoke("fit", start, "--targets", targets, "-o", victim, "--force", "--max-evaluations", FIRST_GENERATION,
               code=ExitCode.INPUT_FILE)
        assert victim.read_bytes() == before


def test_plot_and_animate_never_replace_their_results_file(run_file, tmp_path):
    for cmd, name, extra in (("plot", "res.png", ["--kind", "mechanism"]), ("animate", "res.gif", [])):
        h5 = _copy(run_file, tmp_path, name)
        before = h5.read_bytes()
        res = invoke(cmd, h5, *extra, "-o", h5, "--force", code=ExitCode.INPUT_FILE)
        assert "input" in res.stderr and h5.read_bytes() == before


# ------------------------------------------------------------------------- a full disk
def _no_space(*args, **kwargs):
    raise OSError(28, "No space left on device")


@pytest.mark.parametrize("command", ["export", "animate", "fit"])
def test_a_full_disk_is_one_clean_message_and_no_file(run_file, tmp_path, monkeypatch, command):
    import PIL.Image

    from horseleg_cli.io import export

    if command == "export":
        monkeypatch.setattr(export, "write_table", _no_space)
        args = ["export", run_file, "--csv", tmp_path / "out"]
    elif command == "animate":
        monkeypatch.setattr(PIL.Image.Image, "save", _no_space)
        args = ["animate", run_file, "-o", tmp_path / "out.gif", "--frames", "2"]
    else:
        src = Path(__file__).resolve().parents[1] / "docs" / "examples" / "fitting"
        for f in ("fourbar_coupler.yaml", "coupler_targets.yaml", "coupler_path.csv"):
            shutil.copy(src / f, tmp_path / f)
        monkeypatch.setattr(Path, "write_text", _no_space)
        args = ["fit", tmp_path / "fourbar_coupler.yaml", "--targets", tmp_path / "coupler_targets.yaml",
                "-o", tmp_path / "out.yaml", "--max-evaluations", FIRST_GENERATION]
    res = invoke(*args, code=ExitCode.INPUT_FILE)
    assert "No space left on device" in res.stderr and res.stderr.count("error:") == 1
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(("out", ".out"))]
