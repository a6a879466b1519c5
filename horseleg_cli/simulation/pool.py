"""Local worker processes under the leader's control: every process horseleg starts on this machine
(`sweep`, `check` and `fit` with `--jobs N`) is one of these.

A pool of N processes, each fed one request at a time over its own pipe, so the leader always
knows which request each worker is on. That is what a clean stop needs (concurrent.futures cannot
interrupt a running task, and cannot take back the tasks it has queued):

- On Ctrl-C or SIGTERM the leader stops handing out work (the queued requests are dropped) and asks
  every busy worker to stop (SIGUSR1). A worker answers at once that it is stopping, then hands back
  what its request has done so far like any result: a sweep's run ends as "interrupted" with its
  samples so far, however long packing them takes; a fit's batch of candidates just ends. A worker
  that has not answered within `GRACE_SECONDS` (inside one long numerical call) is killed, and its
  run recorded as interrupted without samples; a second stop signal kills every worker still
  handing back.
- Workers never act on Ctrl-C themselves: the terminal's SIGINT (and a SIGTERM sent to the whole
  process group) reach the leader, which decides. So each request is interrupted once, by the leader.
- Workers die with their leader, even a SIGKILLed one: on Linux the kernel sends them SIGKILL when
  the leader ends (prctl PR_SET_PDEATHSIG); everywhere a watchdog thread in each worker exits the
  process when its parent changes. The resource tracker a spawned worker needs ends when the last
  process holding its pipe (the leader, its workers) has gone.
- A worker that dies (killed, out of memory) costs only the results of its request that had not
  come back (`lost` says what to record for them); a new worker takes its place.

A request may produce several results (a sweep's group of runs that share one model, a fit's chunk
of candidates): the worker sends each as soon as it is done and then an end marker, so the leader
always knows how many of a request's results it holds, which is what `lost` is told when a request
does not finish. A `Pool` keeps its workers between batches (`fit` runs one batch per generation);
`run_pool` is one batch in a pool of its own.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable
from multiprocessing.connection import wait
from typing import Any

from horseleg_cli.simulation import budget
from horseleg_cli.simulation.interrupts import STOP_SIGNALS, deferred

GRACE_SECONDS = 1.5  # how long a stopped worker has to say it is stopping (then it is killed)
WATCH_SECONDS = 0.5  # how often a worker checks that its leader is alive (where prctl is missing)
INTERRUPT_SIGNAL = getattr(signal, "SIGUSR1", None)

Job = Callable[[Any], Iterable[Any]]  # request -> its results, in order
Lost = Callable[[Any, int, str, str], list]  # (request, results received, status, message) -> the results to record
_END = "horseleg-pool-end-of-job"  # what a worker sends after a request's last result ...
_CUT = "horseleg-pool-job-cut"  # ... or when a stop came between two of its results
_STOPPING = "horseleg-pool-stopping"  # a worker's answer to the leader's stop: its partial result follows
_MARKERS = (_END, _CUT, _STOPPING)


def _die_with_parent(parent_pid: int) -> None:
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            PR_SET_PDEATHSIG = 1
            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:  # it died before we could ask to follow it
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(WATCH_SECONDS)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=watch, name="horseleg-watchdog", daemon=True).start()


def _worker_main(conn, parent_pid: int, job: Job, limits: budget.Budget) -> None:
    for sig in STOP_SIGNALS:
        signal.signal(sig, signal.SIG_IGN)  # the leader decides
    _die_with_parent(parent_pid)
    budget.use(limits)
    running = [False]  # inside the job (not sending, not waiting for a request)
    stop = [False]  # the leader asked this request to stop

    def interrupt(signum, frame) -> None:
        stop[0] = True
        if running[0]:  # the job, not this handler's caller, is using the pipe: none of it is
            running[0] = False
            conn.send(_STOPPING)
            raise KeyboardInterrupt

    if INTERRUPT_SIGNAL is not None:
        signal.signal(INTERRUPT_SIGNAL, interrupt)
    while True:
        try:
            request = conn.recv()
        except (EOFError, OSError, KeyboardInterrupt):
            return
        if request is None:
            return
        stop[0] = False
        end = _END
        try:
            try:
                running[0] = True
                for result in job(request):  # a stop inside a run ends that run, which the job yields
                    running[0] = False
                    conn.send(result)
                    if stop[0]:  # the stop came while the result was on its way
                        raise KeyboardInterrupt
                    running[0] = True
            except KeyboardInterrupt:  # between two results: the leader records what did not come
                end = _CUT
            running[0] = False
            conn.send(end)
        except (OSError, EOFError):
            return


def _context():
    """fork where it is safe (Linux, no other thread in the leader): workers start at once;
    spawn elsewhere (a fresh interpreter, whatever threads the leader runs, a progress bar's)."""
    if "fork" in multiprocessing.get_all_start_methods() and threading.active_count() == 1:
        return multiprocessing.get_context("fork")
    return multiprocessing.get_context("spawn")


class _Worker:
    def __init__(self, job: Job, limits: budget.Budget):
        ctx = _context()
        self.conn, child = ctx.Pipe(duplex=True)
        self.process = ctx.Process(
            target=_worker_main, args=(child, os.getpid(), job, limits), name="horseleg-worker", daemon=True
        )
        self.process.start()
        child.close()
        self.request: Any = None
        self.received = 0  # results of the current request received so far
        self.stopping = False  # it answered the leader's stop

    def stop(self, kill: bool = False) -> None:
        if self.process.is_alive():
            if kill:
                self.process.kill()
            else:
                try:
                    self.conn.send(None)
                except (OSError, EOFError):
                    self.process.kill()
        self.conn.close()


class Pool:
    """Up to `jobs` worker processes running `job(request)`, started when first needed and kept for
    every `run` until the pool is closed (`with Pool(...) as pool:`). Workers run under the budget
    in force when the pool was made."""

    def __init__(self, jobs: int, job: Job, lost: Lost):
        self.jobs, self.job, self.lost = jobs, job, lost
        self.limits = budget.current()
        self.workers: list[_Worker] = []

    def __enter__(self) -> Pool:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        with deferred():
            for w in self.workers:
                w.stop(kill=w.request is not None)
            for w in self.workers:
                w.process.join(1)
                if w.process.is_alive():
                    w.process.kill()
                    w.process.join(1)
            self.workers = []

    def run(self, requests: Iterable, take: Callable[[Any], None]) -> bool:
        """Run `job(request)` for each request; `take(result)` runs in the leader as each result
        arrives (any order between requests, in order within one). Returns True when a stop signal
        ended the batch early: then the requests not started are dropped and the ones in progress
        hand back what they did (`lost(request, received, "interrupted", ...)` names the rest)."""
        todo = iter(requests)
        busy: dict[Any, _Worker] = {}  # connection -> worker on a request

        def finish(w: _Worker) -> Any:
            del busy[w.conn]
            request, w.request, w.received, w.stopping = w.request, None, 0, False
            return request

        def give_up(w: _Worker, status: str, message: str) -> None:
            """The worker is killed (or dead): what its request did not send is lost."""
            received = w.received
            request = finish(w)
            w.stop(kill=True)
            w.process.join(1)
            self.workers.remove(w)
            for result in self.lost(request, received, status, message.format(code=w.process.exitcode)):
                take(result)

        def receive(ready) -> None:
            for w in [w for w in list(busy.values()) if w.conn in ready or w.process.sentinel in ready]:
                while w.conn in busy:
                    try:
                        if not w.conn.poll():
                            if w.process.is_alive():
                                break  # nothing more yet
                            raise EOFError
                        message = w.conn.recv()
                    except (EOFError, OSError):  # the process died under its request
                        give_up(w, "error", "the worker process died (exit code {code})")
                        break
                    if isinstance(message, str) and message in _MARKERS:
                        if message == _STOPPING:
                            w.stopping = True
                            continue
                        received = w.received
                        request = finish(w)
                        if message == _CUT:
                            for result in self.lost(request, received, "interrupted",
                                                    "interrupted before its first sample"):
                                take(result)
                        break
                    w.received += 1
                    take(message)

        def waitables() -> list:
            return [*busy, *(w.process.sentinel for w in busy.values())]

        try:
            exhausted = False
            while True:
                while not exhausted and len(busy) < self.jobs:
                    request = next(todo, None)
                    if request is None:
                        exhausted = True
                        break
                    idle = [w for w in self.workers if w.request is None]
                    with deferred():
                        w = idle[0] if idle else _Worker(self.job, self.limits)
                        if not idle:
                            self.workers.append(w)
                        w.request = request
                        busy[w.conn] = w
                        w.conn.send(request)
                if not busy:
                    return False
                ready = wait(waitables())
                with deferred():
                    receive(ready)
        except KeyboardInterrupt:
            with deferred():
                for w in busy.values():
                    if INTERRUPT_SIGNAL is not None and w.process.pid:
                        try:
                            os.kill(w.process.pid, INTERRUPT_SIGNAL)
                        except ProcessLookupError:
                            pass
            deadline = time.monotonic() + GRACE_SECONDS
            try:
                while busy:
                    silent = [w for w in busy.values() if not w.stopping]
                    left = deadline - time.monotonic()
                    if silent and left <= 0:
                        with deferred():
                            for w in silent:  # inside one long numerical call: it cannot answer
                                give_up(w, "interrupted", "stopped before it could send its samples")
                        continue
                    ready = wait(waitables(), timeout=left if silent else None)
                    with deferred():
                        receive(ready)
            except KeyboardInterrupt:  # a second stop: no more waiting for partial results
                pass
            with deferred():
                for w in list(busy.values()):
                    give_up(w, "interrupted", "stopped before it could send its samples")
            return True


def run_pool(requests: Iterable, *, jobs: int, job: Job, lost: Lost, take: Callable[[Any], None]) -> bool:
    """`Pool(jobs, job, lost).run(requests, take)` in a pool of its own, closed when it returns."""
    with Pool(jobs, job, lost) as pool:
        return pool.run(requests, take)
