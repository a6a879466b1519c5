"""Stop signals and killed processes, end to end, on the checkout's own horseleg
(`sys.executable -m horseleg_cli`, never whatever `horseleg` is on PATH).

- SIGTERM or Ctrl-C during a run: the samples so far are kept with status "interrupted", no
  temporary file is left, exit code 130.
- The same during a sweep (serial, `--jobs 2`, Dask): it stops at once, the queued runs are
  dropped, the running ones are kept as "interrupted", every finished run is in a valid file at the
  requested path, and no worker process is left.
- A SIGKILLed leader takes its workers with it, and the next run removes the temporary file it left.
- A fit stops on SIGTERM or Ctrl-C (serially or over processes): nothing written, exit 130, no worker
  left; a SIGKILLed fit takes its workers too.
- A check stops with the targets of its finished runs evaluated and the others skipped, in its JUnit
  report too, exit 130.
- A signal the command was started with ignored (`trap '' INT`, `nohup`) stays ignored.

Every wait is for a condition (a line on stderr, a process appearing or disappearing), bounded by a
deadline that only a hang would reach; nothing sleeps a fixed time.
"""

from __future__ import annotations

import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time
import uuid
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from horseleg_cli.cli.app import app

ROOT = Path(__file__).resolve().parents[1]
JANSEN = ROOT / "mechanisms" / "theo_jansen.yaml"
DEADLINE = 60.0  # s; reached only if something hangs
# One short run among long ones (which would take far longer than the tests wait): with one job the
# short run comes first, with two it runs beside the first long one, which is under way when it ends.
SERIAL_SWEEP = ["--set", "analysis.t_end=0.2,30,30,30", "--analysis", "dynamic", "--integrator", "rk4"]
PARALLEL_SWEEP = ["--set", "analysis.t_end=30,0.2,30,30", "--analysis", "dynamic", "--integrator", "rk4"]


def _default_sigint() -> None:
    # A shell starts background jobs with SIGINT ignored, and Python keeps it ignored; the test
    # wants what a user's Ctrl-C does in a foreground terminal, wherever pytest itself runs.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


class Horseleg:
    """`python -m horseleg_cli ARGS` in a process of its own, with its stderr read line by line."""

    def __init__(self, *args, cwd: Path, preexec=_default_sigint):
        self.tag = uuid.uuid4().hex
        env = {k: v for k, v in os.environ.items() if k != "HORSELEG_DEBUG"}
        env["HORSELEG_TEST_TAG"] = self.tag  # marks the process and its workers (they inherit it)
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "horseleg_cli", *map(str, args)],
            cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            preexec_fn=preexec,
        )
        self.lines: queue.Queue[str] = queue.Queue()
        self.stderr: list[str] = []
        self.stdout: list[str] = []
        self._readers = [threading.Thread(target=self._read, args=(s,), daemon=True) for s in ("stdout", "stderr")]
        for t in self._readers:
            t.start()

    def _read(self, which: str) -> None:
        for line in getattr(self.proc, which):
            getattr(self, which).append(line)
            if which == "stderr":
                self.lines.put(line)
        if which == "stderr":
            self.lines.put("")  # end of stream

    def wait_for_line(self, text: str) -> str:
        end = time.monotonic() + DEADLINE
        while True:
            line = self.lines.get(timeout=max(0.0, end - time.monotonic()))
            if text in line:
                return line
            if not line:
                raise AssertionError(f"{text!r} never appeared on stderr: {''.join(self.stderr)}")

    def finish(self) -> int:
        self.proc.wait(timeout=DEADLINE)
        for t in self._readers:
            t.join(DEADLINE)
        return self.proc.returncode

    def processes(self) -> list[int]:
        """Live processes carrying this run's tag: the command and its workers."""
        return tagged_processes(self.tag)

    def workers(self) -> list[int]:
        return [p for p in self.processes() if p != self.proc.pid]

    def stop(self, sig) -> tuple[int, float]:
        """Send `sig`; the exit code and the seconds from the signal to the exit."""
        t0 = time.monotonic()
        self.proc.send_signal(sig)
        code = self.finish()
        return code, time.monotonic() - t0


def cpu_seconds(pids: list[int]) -> float:
    """User and system CPU time the processes have used so far."""
    total = 0.0
    for pid in pids:
        try:
            with open(f"/proc/{pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            total += (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
        except (OSError, IndexError, ValueError):
            pass
    return total


def tagged_processes(tag: str) -> list[int]:
    found = []
    needle = f"HORSELEG_TEST_TAG={tag}".encode()
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/environ", "rb") as f:  # empty for a zombie
                    if needle in f.read().split(b"\0"):
                        found.append(int(entry))
            except OSError:
                pass
    return found


def wait_until(condition, what: str) -> None:
    end = time.monotonic() + DEADLINE
    while not condition():
        if time.monotonic() > end:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)


def runs_of(path: Path) -> dict[str, tuple[str, int, float]]:
    """run -> (status, samples, last time) of a results file, checking it is whole."""
    out = {}
    with h5py.File(path, "r") as f:
        assert f.attrs["format"] == "horseleg-results"
        table = [s.decode() if isinstance(s, bytes) else s for s in f["sweep/run"][()]] if "sweep" in f else None
        for name, run in f["runs"].items():
            t = run["time"][()] if "time" in run else np.zeros(0)
            out[name] = (run.attrs["status"], int(run.attrs["samples"]), float(t[-1]) if len(t) else -1.0)
            assert len(t) == run.attrs["samples"]
        if table is not None:
            assert sorted(table) == sorted(out)
    return out


needs_proc = pytest.mark.skipif(not Path("/proc/self/environ").exists(), reason="finding processes needs /proc")


# ------------------------------------------------------------------------------------- simulate
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_signal_keeps_the_samples_so_far(tmp_path, sig):
    run = Horseleg("simulate", JANSEN, "--analysis", "dynamic", "--integrator", "rk4", "--t-end", "60",
                   "-o", "run.h5", cwd=tmp_path)
    run.wait_for_line("samples")  # stepping has begun
    run.proc.send_signal(sig)
    assert run.finish() == 130, "".join(run.stderr)
    stderr = "".join(run.stderr)
    assert "Traceback" not in stderr and "interrupted" in stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.h5"]  # no temporary file left
    with h5py.File(tmp_path / "run.h5", "r") as f:
        run_group = f["runs"][list(f["runs"])[0]]
        assert run_group.attrs["status"] == "interrupted"
        n = run_group["time"].shape[0]
        assert 0 < n < 60001 and run_group["constraint_violation"][()].max() < 1e-9


# ---------------------------------------------------------------------------------------- sweeps
@needs_proc
@pytest.mark.parametrize(
    "jobs, sig", [(1, signal.SIGINT), (2, signal.SIGINT), (2, signal.SIGTERM)], ids=["serial-INT", "jobs2-INT",
                                                                                     "jobs2-TERM"]
)
def test_sweep_stops_keeps_finished_runs_and_leaves_no_worker(tmp_path, jobs, sig):
    run = Horseleg("sweep", JANSEN, *(SERIAL_SWEEP if jobs == 1 else PARALLEL_SWEEP), "--jobs", jobs, "-o", "s.h5",
                   cwd=tmp_path)
    short = "0000_analysis.t_end=0.2" if jobs == 1 else "0001_analysis.t_end=0.2"
    run.wait_for_line(f"[1/4] {short}")  # the short run is written; the next run(s) are under way
    if jobs > 1:
        wait_until(lambda: len(run.processes()) >= 1 + jobs, "the workers")
    run.proc.send_signal(sig)
    assert run.finish() == 130, "".join(run.stderr)
    stderr = "".join(run.stderr)
    assert "Traceback" not in stderr and "interrupted:" in stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.h5"]  # the file, no temporary
    runs = runs_of(tmp_path / "s.h5")
    assert runs.pop(short)[0] == "ok"
    # The runs in progress are kept as interrupted, the queued ones never start. Which of the next
    # runs had begun when the signal came is a race (the signal may come while the short run is
    # being written): each may be there, interrupted, or absent.
    may_have_started = ["0001_analysis.t_end=30"] if jobs == 1 else ["0000_analysis.t_end=30", "0002_analysis.t_end=30"]
    assert set(runs) <= set(may_have_started), runs
    for status, _, last in runs.values():
        assert status == "interrupted" and last < 30.0
    if jobs > 1:  # run 0 surely was under way (it began beside the short run): its worker sends its samples
        status, samples, last = runs["0000_analysis.t_end=30"]
        assert samples > 0 and 0 < last < 30.0
    wait_until(lambda: not run.processes(), "the worker processes to end")


@needs_proc
def test_killed_leader_takes_its_workers_and_its_temporary_file_is_cleaned(tmp_path):
    run = Horseleg("sweep", JANSEN, "--set", "analysis.t_end=30,30,30", "--analysis", "dynamic",
                   "--jobs", "2", "-o", "k.h5", cwd=tmp_path)
    wait_until(lambda: len(run.processes()) >= 3, "the leader and its two workers")
    run.proc.kill()
    run.finish()
    wait_until(lambda: not run.processes(), "the orphaned workers to die")
    left = [p.name for p in tmp_path.iterdir()]
    assert left == [f".k.h5.tmp-{run.proc.pid}"], left  # a SIGKILL cannot clean up ...
    res = CliRunner().invoke(app, ["sweep", str(JANSEN), "--set", "bodies.crank.length=15", "--t-end", "0.05",
                                   "-o", str(tmp_path / "k.h5")])
    assert res.exit_code == 0, res.stderr
    assert [p.name for p in tmp_path.iterdir()] == ["k.h5"]  # ... the next writer removes it (its process is gone)


def test_dask_sweep_stops_and_keeps_finished_runs(tmp_path):
    import distributed  # a test dependency (pyproject [test]): missing, it must fail, not skip
    # tcp, not the in-process transport: the sweep is another process
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        run = Horseleg("sweep", JANSEN, *SERIAL_SWEEP, "--scheduler", cluster.scheduler_address, "-o", "d.h5",
                       cwd=tmp_path)
        run.wait_for_line("[1/4]")
        run.proc.send_signal(signal.SIGINT)
        assert run.finish() == 130, "".join(run.stderr)
    assert "Traceback" not in "".join(run.stderr)
    runs = runs_of(tmp_path / "d.h5")
    assert runs.pop("0000_analysis.t_end=0.2")[0] == "ok"
    assert runs and all(status == "interrupted" and last < 30.0 for status, _, last in runs.values()), runs
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.h5"]


@needs_proc
def test_a_stopped_sweep_worker_hands_back_its_samples_however_long_packing_them_takes(tmp_path):
    """A worker's partial run after 0.9 s of CPU (about 300,000 samples of the closed-form solve,
    however busy the machine is: CPU time, not wall time) takes it seconds to pack, longer than the
    grace a worker gets to answer the stop: it answers at once, and the leader waits for its samples
    (it used to kill it, and record the run without samples)."""
    from horseleg_cli.simulation.pool import GRACE_SECONDS

    run = Horseleg("sweep", JANSEN, "--set", "analysis.t_end=999,999", "--analysis", "kinematic", "--dt", "0.0005",
                   "--jobs", "2", "-o", "s.h5", cwd=tmp_path)
    wait_until(lambda: len(run.workers()) == 2 and min(cpu_seconds([p]) for p in run.workers()) > 0.9,
               "both workers well into their runs")
    code, seconds = run.stop(signal.SIGTERM)
    assert code == 130, "".join(run.stderr)
    assert seconds > GRACE_SECONDS, seconds  # else the runs were packed within the grace: nothing was shown
    runs = runs_of(tmp_path / "s.h5")
    assert sorted(runs) == ["0000_analysis.t_end=999", "0001_analysis.t_end=999"], runs
    for status, samples, last in runs.values():
        assert status == "interrupted" and samples > 20_000 and 10.0 < last < 999.0, runs
    wait_until(lambda: not run.processes(), "the worker processes to end")


# -------------------------------------------------------------------------------------- fit
def fit_files(tmp_path: Path) -> list[str]:
    """The README's coupler fit, with a search that would take many minutes."""
    import shutil

    example = ROOT / "docs" / "examples" / "fitting"
    shutil.copy(example / "coupler_path.csv", tmp_path)
    search = "{popsize: 40, maxiter: 500}"
    text = (example / "coupler_targets.yaml").read_text().replace("{popsize: 4, maxiter: 8}", search)
    (tmp_path / "t.yaml").write_text(text)
    return ["fit", str(example / "fourbar_coupler.yaml"), "--targets", "t.yaml", "-o", "fitted.yaml"]


@needs_proc
@pytest.mark.parametrize("jobs, sig", [(1, signal.SIGTERM), (1, signal.SIGINT), (2, signal.SIGTERM)],
                         ids=["serial-TERM", "serial-INT", "jobs2-TERM"])
def test_a_stopped_fit_stops_writes_nothing_and_exits_130(tmp_path, jobs, sig):
    run = Horseleg(*fit_files(tmp_path), "--jobs", jobs, cwd=tmp_path)
    run.wait_for_line("fit 1/1 fit: start")  # the first population is being evaluated
    if jobs > 1:
        wait_until(lambda: len(run.workers()) >= jobs, "the workers")
    code, seconds = run.stop(sig)
    stderr = "".join(run.stderr)
    assert code == 130, stderr
    assert seconds < 10.0, seconds  # it stopped; the search would have gone on for many minutes
    assert "the fit was stopped after" in stderr and "nothing written" in stderr and "Traceback" not in stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["coupler_path.csv", "t.yaml"]
    wait_until(lambda: not run.processes(), "the worker processes to end")


@needs_proc
def test_a_killed_fit_takes_its_workers(tmp_path):
    run = Horseleg(*fit_files(tmp_path), "--jobs", "2", cwd=tmp_path)
    wait_until(lambda: len(run.workers()) >= 2, "the leader's two workers")
    run.proc.kill()
    run.finish()
    wait_until(lambda: not run.processes(), "the orphaned workers to die")


# ------------------------------------------------------------------------------------ check
@needs_proc
@pytest.mark.parametrize("jobs", [1, 2])
def test_a_stopped_check_reports_what_it_evaluated_and_exits_130(tmp_path, jobs):
    designs = tmp_path / "designs"
    designs.mkdir()
    (designs / "a_fourbar.yaml").write_text((ROOT / "mechanisms" / "fourbar_crank_rocker.yaml").read_text())
    long = JANSEN.read_text().split("\nexpect:")[0].replace("type: kinematic", "type: dynamic\n  integrator: rk4")
    long = long.replace("t_end: 3.141592653589793", "t_end: 60")
    (designs / "b_long.yaml").write_text(long + "\nexpect:\n  targets:\n    - {name: finishes, status: ok}\n")
    run = Horseleg("check", designs, "--jobs", jobs, "--junit", "report.xml", "--json", cwd=tmp_path)
    # the four-bar's whole check takes about 0.6 s of CPU, start-up included; 2.5 s leaves it done
    # and the long run going, with one job or two (each worker's start-up counts)
    wait_until(lambda: cpu_seconds(run.processes()) > 2.5, "the long run to be under way")
    code, seconds = run.stop(signal.SIGTERM)
    assert code == 130, "".join(run.stderr)
    assert seconds < 5.0, seconds
    report = json.loads("".join(run.stdout))
    by_file = {}
    for t in report["targets"]:
        by_file.setdefault(Path(t["file"]).name, []).append(t)
    assert by_file["a_fourbar.yaml"] and all(t["pass"] and "skipped" not in t for t in by_file["a_fourbar.yaml"])
    (finishes,) = by_file["b_long.yaml"]
    assert not finishes["pass"] and "stopped" in finishes["skipped"], finishes
    root = ET.parse(tmp_path / "report.xml").getroot()
    assert root.get("skipped") == "1" and root.get("failures") == "0" and root.get("errors") == "0"
    (case,) = [c for c in root.iter("testcase") if c.get("name") == "finishes"]
    assert case.find("skipped") is not None and "stopped" in case.find("skipped").get("message")


# ------------------------------------------------------------------ signals ignored at start
def _ignore_int_and_hup() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # as `trap '' INT` or a background job of a script
    signal.signal(signal.SIGHUP, signal.SIG_IGN)  # as nohup


@needs_proc
@pytest.mark.parametrize("command", [
    ["simulate", JANSEN, "--t-end", "60", "-o", "r.h5"],  # several segments, each written while signals are held
    ["sweep", JANSEN, "--set", "analysis.t_end=20,20,20", "--jobs", "2", "-o", "r.h5"],
], ids=["simulate", "sweep-jobs2"])
def test_a_signal_ignored_at_start_stays_ignored(tmp_path, command):
    run = Horseleg(*command, cwd=tmp_path, preexec=_ignore_int_and_hup)
    sent = 0
    while run.proc.poll() is None:
        for sig in (signal.SIGINT, signal.SIGHUP):
            try:
                run.proc.send_signal(sig)
                sent += 1
            except ProcessLookupError:
                break
        time.sleep(0.05)
    assert run.finish() == 0, "".join(run.stderr)
    assert sent > 10
    assert all(status == "ok" for status, _, _ in runs_of(tmp_path / "r.h5").values())
