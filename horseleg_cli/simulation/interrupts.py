"""Ctrl-C, SIGTERM and SIGHUP mean one thing in every command: stop, and keep what is done.

`install()` (the command's entry point) makes SIGTERM and SIGHUP raise KeyboardInterrupt like
Ctrl-C. What "what is done" is, each command says: a run in progress ends with status "interrupted"
and its samples; a sweep keeps its finished runs; a check reports the targets it evaluated; a fit,
whose unfinished search has no result, stops and writes nothing. Every such stop exits 130.
`deferred()` guards the few steps that must not be cut in the middle (writing a run into the
results file, receiving a worker's result): a stop signal arriving inside is held and raised when
the block ends.

A stop signal the process was started with ignored (`nohup` ignores SIGHUP; `trap '' INT`, and a
non-interactive shell's background job, SIGINT) stays ignored, by `install()` and inside
`deferred()` alike: the user chose that the command runs on.

Worker processes (`simulation.pool`) ignore all three: the leader decides, and tells them.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

STOP_SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name))


def _raise_interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def install() -> None:
    """SIGTERM and SIGHUP end the process's work like Ctrl-C (exit 130, what is done kept), unless
    the process was started with them ignored."""
    for sig in STOP_SIGNALS:
        if sig != signal.SIGINT and signal.getsignal(sig) != signal.SIG_IGN:
            signal.signal(sig, _raise_interrupt)


@contextmanager
def deferred() -> Iterator[None]:
    """Hold stop signals for the duration of the block; raise KeyboardInterrupt at its end if one
    came (unless the block raised something else). An ignored signal stays ignored. Outside the
    main thread it does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = {sig: signal.getsignal(sig) for sig in STOP_SIGNALS}
    previous = {sig: handler for sig, handler in previous.items() if handler != signal.SIG_IGN}

    def hold(signum, frame) -> None:
        caught.append(signum)

    for sig in previous:
        signal.signal(sig, hold)
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, signal.SIG_DFL if handler is None else handler)
    if caught:
        raise KeyboardInterrupt
