"""A results file is untrusted input. HDF5 lets a dataset take its bytes from another file (external
raw storage, a virtual dataset) and an object live in another file (an external link); a reader that
followed them would read any local file, and `export` would write its bytes out. A file can also
declare more data than it stores. Every such file is refused with exit 8, by every command that reads
results, and damage anywhere in a valid file never ends in an internal error (exit 1)."""

from __future__ import annotations

import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from results_fixtures import invoke, runner, single_run

from horseleg_cli.cli.app import app
from horseleg_cli.errors import ExitCode

READERS = [
    ("summary",),
    ("info",),
    ("export", "--csv", "{out}"),
    ("plot", "--kind", "mechanism", "-o", "{out}.png"),
    ("animate", "-o", "{out}.gif", "--frames", "2"),
]


@pytest.fixture(scope="module")
def valid(tmp_path_factory) -> Path:
    return single_run(tmp_path_factory.mktemp("valid"), "fourbar_crank_rocker", "kinematic")


def _hostile(valid: Path, folder: Path, make) -> Path:
    h5 = folder / "hostile.h5"
    shutil.copy(valid, h5)
    with h5py.File(h5, "a") as f:
        run = f["runs"][list(f["runs"])[0]]
        make(f, run, folder)
    return h5


def _secret(folder: Path) -> Path:
    secret = folder / "secret.txt"
    secret.write_bytes(b"password=hunter2".ljust(16 * 321, b"#"))
    return secret


def _external_storage(f, run, folder):
    secret = _secret(folder)
    n = run["time"].shape[0]
    del run["points/B/position"]
    run.create_dataset("points/B/position", shape=(n, 2), dtype="f8", external=[(str(secret), 0, 16 * n)])


def _external_link(f, run, folder):
    with h5py.File(folder / "other.h5", "w") as other:
        other["data"] = np.zeros((run["time"].shape[0], 2))
    del run["points/B/position"]
    run["points/B/position"] = h5py.ExternalLink(str(folder / "other.h5"), "/data")


def _virtual(f, run, folder):
    n = run["time"].shape[0]
    with h5py.File(folder / "source.h5", "w") as src:
        src["data"] = np.zeros((n, 2))
    layout = h5py.VirtualLayout(shape=(n, 2), dtype="f8")
    layout[:] = h5py.VirtualSource(str(folder / "source.h5"), "data", shape=(n, 2))
    del run["points/B/position"]
    run.create_virtual_dataset("points/B/position", layout)


def _huge(f, run, folder):
    del run["time"]
    run.create_dataset("time", shape=(2**40,), dtype="f8", chunks=(4096,))  # declared, never stored


def _soft_link(f, run, folder):
    del run["points/B/position"]
    run["points/B/position"] = h5py.SoftLink("/input/mechanism")


def _reference_attribute(f, run, folder):
    run.attrs["status"] = f["input/mechanism"].ref


def _parameters_text(f, run, folder):
    run.attrs["parameters"] = '"L3"'  # still JSON (the attribute is listed as JSON), a text, not a table


def _period_text(f, run, folder):
    run.attrs["period"] = "3.14"


HOSTILE = {
    "external storage": _external_storage,
    "external link": _external_link,
    "virtual dataset": _virtual,
    "declared 2^40 rows": _huge,
    "soft link": _soft_link,
    "reference attribute": _reference_attribute,
    "parameters a text": _parameters_text,
    "period a text": _period_text,
}


@pytest.mark.parametrize("reader", READERS, ids=lambda r: r[0])
@pytest.mark.parametrize("kind", list(HOSTILE))
def test_hostile_files_are_refused_with_exit_8_by_every_reader(valid, tmp_path, kind, reader):
    h5 = _hostile(valid, tmp_path, HOSTILE[kind])
    out = tmp_path / "out"
    args = [a.format(out=out) for a in reader]
    res = invoke(args[0], h5, *args[1:], code=ExitCode.RESULTS)
    assert str(h5) in res.stderr
    assert "hunter2" not in res.stdout + res.stderr
    assert not [p for p in tmp_path.iterdir() if p.name.startswith("out")]  # nothing written


def test_the_secret_never_reaches_an_export(valid, tmp_path):
    h5 = _hostile(valid, tmp_path, _external_storage)
    invoke("export", h5, "--csv", tmp_path / "csv", code=ExitCode.RESULTS)
    assert not (tmp_path / "csv").exists()


# ----------------------------------------------------------------------------------- damage
# The file is read in the test, not handed to it as bytes: a failing example is reported with its
# arguments, and a path prints on one line where the file's bytes would fill screens.
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_random_damage_never_gives_an_internal_error(valid, tmp_path, data):
    blob = bytearray(valid.read_bytes())
    how = data.draw(st.sampled_from(["flip", "truncate", "zero"]))
    if how == "truncate":
        blob = blob[: data.draw(st.integers(0, len(blob) - 1))]
    else:
        for _ in range(data.draw(st.integers(1, 8))):
            at = data.draw(st.integers(0, len(blob) - 1))
            blob[at] = 0 if how == "zero" else blob[at] ^ (1 << data.draw(st.integers(0, 7)))
    h5 = tmp_path / "damaged.h5"
    h5.write_bytes(bytes(blob))
    reader = data.draw(st.sampled_from(READERS[:3]))
    out = tmp_path / "out"
    shutil.rmtree(out, ignore_errors=True)
    args = [a.format(out=out) for a in reader]
    res = runner.invoke(app, [args[0], str(h5), *args[1:]])
    assert res.exit_code in (0, ExitCode.INPUT_FILE, ExitCode.RESULTS), (how, reader, res.stderr)
    assert "Traceback" not in res.stdout + res.stderr and "internal error" not in res.stderr


def _nan_positions(f, run, folder):
    run["points/B/position"][...] = np.nan


def _one_column(f, run, folder):
    n = run["time"].shape[0]
    del run["points/B/position"]
    run["points/B/position"] = np.zeros(n)


@pytest.mark.parametrize("make", [_nan_positions, _one_column], ids=["all NaN", "1-D"])
@pytest.mark.parametrize("reader", READERS[3:], ids=lambda r: r[0])
def test_damaged_positions_are_a_damaged_file_for_the_figures(valid, tmp_path, make, reader):
    h5 = _hostile(valid, tmp_path, make)
    out = tmp_path / "out"
    args = [a.format(out=out) for a in reader]
    res = invoke(args[0], h5, *args[1:], code=ExitCode.RESULTS)
    assert "points/B/position" in res.stderr
