"""Streamed runs: a run is solved and turned into datasets `SEGMENT` samples at a time, and
`simulate` appends each piece to the results file as it comes, so a long run's memory stays flat.

- the pieces, concatenated, are the run solved in memory, bit for bit (kinematic, inverse, and
  fixed-step dynamic runs, which continue from a segment's last state exactly), and they are what
  the file holds;
- the metrics of a streamed run (read from the tail it keeps) are those of the whole run;
- a streamed run's peak memory grows far less with its length than its datasets do (measured in
  subprocesses, with a generous bound: no timing).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from stopping_mechanisms import LOCKING
from typer.testing import CliRunner

from horseleg_cli.analysis.gait import GroundRule
from horseleg_cli.analysis.metrics import run_entry
from horseleg_cli.cli.app import app
from horseleg_cli.io.results import ResultsFile
from horseleg_cli.simulation import run as X

ROOT = Path(__file__).resolve().parents[1]
FOURBAR = ROOT / "mechanisms" / "fourbar_crank_rocker.yaml"
JANSEN = ROOT / "mechanisms" / "theo_jansen.yaml"
runner = CliRunner()


def _request(path: Path, **options) -> X.RunRequest:
    return X.RunRequest(path.read_text(), str(path), 0, path.stem, X.RunOptions(**options))


def _streamed(request: X.RunRequest):
    pieces: list[dict] = []
    outcome = X.execute(request, sink=pieces.append)
    whole = {p: np.concatenate([piece[p][0] for piece in pieces]) for p in pieces[0]}
    return outcome, pieces, whole


@pytest.mark.parametrize("path, options", [
    (FOURBAR, dict(analysis="kinematic", t_end=20.0, dt=1e-3)),
    (JANSEN, dict(analysis="inverse", t_end=18.0, dt=1e-3)),
    (FOURBAR, dict(analysis="dynamic", integrator="rk4", t_end=17.0, dt=1e-3)),
    # two segments: the largest violation lies in the first piece, before the tail's first sample
    (FOURBAR, dict(analysis="dynamic", integrator="rk4", t_end=9.0, dt=1e-3)),
    (FOURBAR, dict(analysis="dynamic", integrator="semi-implicit-euler", t_end=9.0, dt=5e-4)),
])
def test_the_pieces_are_the_run_solved_in_memory(path, options):
    request = _request(path, **options)
    memory = X.execute(request)
    outcome, pieces, whole = _streamed(request)
    n = memory.record.attrs["samples"]
    assert len(pieces) == -(-(n - 1) // (X.SEGMENT - 1)) >= 2  # several segments
    assert outcome.status == memory.status == "ok" and outcome.record.attrs == memory.record.attrs
    assert whole.keys() == memory.record.datasets.keys()
    for p, (arr, unit) in memory.record.datasets.items():
        np.testing.assert_array_equal(whole[p], arr, err_msg=p)
        assert pieces[0][p][1] == unit
    # the streamed record keeps a tail: one crank period and a few samples, of every dataset
    tail = outcome.record.datasets
    rows = len(tail["time"][0])
    period = memory.record.attrs["period"]
    assert period / options["dt"] < rows < n
    for p, (arr, _) in tail.items():
        if p != "constraint_violation":
            np.testing.assert_array_equal(arr, memory.record.datasets[p][0][n - rows:], err_msg=p)
    # ... and its metrics are the whole run's, the largest constraint violation included
    rule = GroundRule()
    got = run_entry("r", outcome.record.attrs, lambda p: tail[p][0], lambda p: p in tail, rule)
    want = run_entry("r", memory.record.attrs, lambda p: memory.record.datasets[p][0],
                     lambda p: p in memory.record.datasets, rule)
    assert got == want


def test_simulate_streams_into_the_file(tmp_path):
    request = _request(JANSEN, analysis="inverse", t_end=18.0, dt=1e-3)
    memory = X.execute(request)
    out = tmp_path / "j.h5"
    res = runner.invoke(app, ["simulate", str(JANSEN), "--analysis", "inverse", "--t-end", "18", "--dt", "1e-3",
                              "-o", str(out), "--json"])
    assert res.exit_code == 0, res.stderr
    with ResultsFile(out) as rf:
        assert rf.run_names == [memory.record.name]
        attrs = rf.run_attrs(0)
        assert attrs["samples"] == memory.record.attrs["samples"] and attrs["status"] == "ok"
        listed = rf.list_datasets(0)
        assert [p for p, *_ in listed] == list(memory.record.datasets)
        for p, _shape, _dtype, unit in listed:
            arr, want_unit = memory.record.datasets[p]
            assert unit == want_unit
            np.testing.assert_array_equal(rf.dataset(0, p), arr, err_msg=p)




def test_a_stop_in_a_later_segment_keeps_every_sample_before_it():
    request = X.RunRequest(LOCKING, "locking.yaml", 0, "locking")
    memory = X.execute(request)
    assert memory.status != "ok" and memory.record.attrs["samples"] > X.SEGMENT, memory.message
    outcome, pieces, whole = _streamed(request)
    assert len(pieces) >= 2
    assert (outcome.status, outcome.message, outcome.details) == (memory.status, memory.message, memory.details)
    assert outcome.record.attrs == memory.record.attrs
    for p, (arr, _) in memory.record.datasets.items():
        np.testing.assert_array_equal(whole[p], arr, err_msg=p)


PEAK = """
import resource, sys
from pathlib import Path
from horseleg_cli.simulation import run as X
path = Path(sys.argv[1])
request = X.RunRequest(path.read_text(), str(path), 0, "m", X.RunOptions(analysis="kinematic", t_end=float(sys.argv[2]),
                       dt=1e-3))
outcome = X.execute(request, sink=lambda datasets: None)
assert outcome.status == "ok", outcome.message
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024)
"""


def _peak_bytes(t_end: float) -> int:
    proc = subprocess.run([sys.executable, "-c", PEAK, str(FOURBAR), str(t_end)], cwd=ROOT, capture_output=True,
                          text=True, timeout=600, check=True)
    return int(proc.stdout.split()[-1])


def test_a_streamed_run_keeps_its_memory_flat():
    short, long = 10.0, 100.0  # 10^4 and 10^5 samples
    per_sample = sum(arr.nbytes for arr, _ in X.execute(_request(FOURBAR, analysis="kinematic", t_end=short,
                                                                 dt=1e-3)).record.datasets.values()) / 10_001
    in_memory_growth = (long - short) * 1000 * per_sample  # what holding the datasets would add
    assert in_memory_growth > 30e6
    growth = _peak_bytes(long) - _peak_bytes(short)
    assert growth < 0.25 * in_memory_growth, (growth, in_memory_growth)
