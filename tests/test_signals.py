"""SIGTERM and Ctrl-C during a run: the samples so far are kept with status "interrupted", no
temporary file is left, and the exit code is 130."""

import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import pytest

ROOT = Path(__file__).resolve().parents[1]
HORSELEG = Path(sys.executable).with_name("horseleg")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signal_keeps_the_samples_so_far(tmp_path, sig):
    out = tmp_path / "run.h5"
    proc = subprocess.Popen([str(HORSELEG), "simulate", str(ROOT / "mechanisms" / "theo_jansen.yaml"),
                             "--analysis", "dynamic", "--integrator", "rk4", "--t-end", "60", "-o", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(3.0)  # start-up, assembly, then some steps
    proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and "interrupted" in stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.h5"]  # no temporary file left
    with h5py.File(out, "r") as f:
        run = f["runs"][list(f["runs"])[0]]
        assert run.attrs["status"] == "interrupted"
        n = run["time"].shape[0]
        assert 0 < n < 60001 and run["constraint_violation"][()].max() < 1e-9
