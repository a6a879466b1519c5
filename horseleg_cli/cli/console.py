"""Terminal output: what the user asked for on stdout (`out`: tables and reports, or plain JSON
with `--json`), progress, warnings and errors on stderr (`err`), and the one place that turns
errors into messages and exit codes.

Off a terminal (a pipe, a file, CI) neither console writes colour or cursor codes, and both use 120
columns unless COLUMNS says otherwise; NO_COLOR (any value) turns colour off on a terminal too
(rich reads it). Text is made printable first, so a file name that is not UTF-8 shows as \\xNN
escapes instead of stopping the program.
"""

from __future__ import annotations

import functools
import io
import json
import math
import os
import sys
from collections.abc import Callable
from typing import Any

import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from horseleg_cli.errors import ExitCode, HorselegError, visible
from horseleg_cli.io.text import number_text


class _TrimmedStdout(io.TextIOBase):
    """sys.stdout, looked up at every write (as rich does when it is given no file, so a test's
    captured stdout is found), with the blanks rich pads a table's lines to its width taken off each
    line's end: a table read off a pipe or a file has no trailing spaces."""

    def __init__(self) -> None:
        self._line = ""  # the end of the text written so far, after its last newline

    def write(self, text: str) -> int:
        *lines, self._line = (self._line + text).split("\n")
        if lines:
            sys.stdout.write("".join(line.rstrip(" ") + "\n" for line in lines))
        return len(text)

    def flush(self) -> None:
        if self._line:
            sys.stdout.write(self._line)
            self._line = ""
        sys.stdout.flush()

    def isatty(self) -> bool:
        return sys.stdout.isatty()

    @property
    def encoding(self) -> str:
        return getattr(sys.stdout, "encoding", None) or "utf-8"


def _console(stderr: bool) -> Console:
    stream = sys.stderr if stderr else sys.stdout
    width = None if stream.isatty() or os.environ.get("COLUMNS") else 120
    if stderr:
        # messages are not folded: a line such as "file.yaml:4:5: ..." must stay one line for grep
        return Console(stderr=True, highlight=False, soft_wrap=True, width=width, emoji=False)
    # no emoji codes: a file named design:x:v2.yaml prints as it is, not as design❌v2.yaml
    # tables are laid out to the width; a line of text is never folded (a note, a path, a message)
    return Console(file=_TrimmedStdout(), highlight=False, soft_wrap=True, width=width, emoji=False)


err = _console(stderr=True)
out = _console(stderr=False)
MAX_DETAIL_LINES = 18  # one screen
MAX_LINE_CHARS = 400  # a message line longer than this (a pasted value) loses its middle


def emit_json(obj: Any) -> None:
    sys.stdout.write(json.dumps(obj, indent=2, default=_json_default, allow_nan=False) + "\n")
    sys.stdout.flush()


def shown(text: Any) -> str:
    """Text for a rich console: visible (`errors.visible`: no control or format characters) and
    with rich's markup escaped, so a name read from a file prints as it is written."""
    return escape(visible(str(text)))


def _numpy():
    """numpy when something has imported it: only then can a value be a numpy object, and `--help`
    does not have to load it (50-100 ms)."""
    return sys.modules.get("numpy")


def _json_default(o: Any) -> Any:
    np = _numpy()
    if np is not None and isinstance(o, np.generic):
        return o.item()
    if np is not None and isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def clean_json(obj: Any) -> Any:
    """NaN and infinities become null, so the JSON stays standard."""
    if isinstance(obj, dict):
        return {k: clean_json(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [clean_json(v) for v in obj]
    np = _numpy()
    if isinstance(obj, float | (np.floating if np is not None else float)) and not math.isfinite(float(obj)):
        return None
    if np is not None and isinstance(obj, np.generic):
        return obj.item()
    return obj


def _cut(line: str) -> str:
    """A line longer than MAX_LINE_CHARS loses its middle, not its end: a message often closes with
    what it is about (the bounds, the allowed values), while the middle holds paths and pasted values."""
    if len(line) <= MAX_LINE_CHARS:
        return line
    tail = MAX_LINE_CHARS // 3
    return f"{line[: MAX_LINE_CHARS - tail - 30]} … ({len(line):,} characters) … {line[-tail:]}"


def report_error(exc: HorselegError) -> None:
    lines = [exc.message, *exc.details]
    lines = [_cut(line) for line in lines]
    if len(lines) > MAX_DETAIL_LINES:
        more = len(lines) - MAX_DETAIL_LINES + 1
        lines = [*lines[: MAX_DETAIL_LINES - 1], f"... and {more} more"]
    err.print(f"[bold red]error:[/] {shown(lines[0])}")
    for line in lines[1:]:
        err.print(f"  {shown(line)}")


def handle_errors(fn: Callable) -> Callable:
    """Every command: HorselegError -> message + its exit code; anything else -> one line and
    exit 1 (set HORSELEG_DEBUG=1 for the traceback)."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except typer.Exit:
            raise
        except HorselegError as exc:
            report_error(exc)
            raise typer.Exit(int(exc.exit_code)) from None
        except KeyboardInterrupt:
            err.print("[bold red]interrupted[/]")
            raise typer.Exit(int(ExitCode.INTERRUPTED)) from None
        except Exception as exc:  # a bug: say so briefly
            if os.environ.get("HORSELEG_DEBUG"):
                raise
            err.print(f"[bold red]internal error:[/] {shown(type(exc).__name__)}: {shown(exc)}")
            err.print("  this is a bug in horseleg; rerun with HORSELEG_DEBUG=1 for the traceback")
            raise typer.Exit(int(ExitCode.INTERNAL)) from None

    return wrapper


class ProgressBar:
    """A rich progress bar on stderr, on a terminal only. Off a terminal (logs, CI) it writes plain
    lines instead: one once the work is under way (the first `update` past the first sample) and
    each `note`."""

    def __init__(self, description: str, total: int, enabled: bool | None = None):
        self.enabled = err.is_terminal if enabled is None else enabled
        self.description, self.total = description, total
        self._progress = None
        self._task = None
        self._started = False

    def __enter__(self) -> ProgressBar:
        if self.enabled:
            self._progress = Progress(
                TextColumn("{task.description}"),
                BarColumn(),
                TextColumn("{task.percentage:>5.1f}%"),
                TimeElapsedColumn(),
                TimeRemainingColumn(),
                console=err,
                transient=True,
            )
            self._progress.start()
            self._task = self._progress.add_task(self.description, total=self.total)
        return self

    def update(self, done: int, total: int | None = None) -> None:
        if self._progress is not None:
            self._progress.update(self._task, completed=done, total=total or self.total)
        elif not self._started and (done > 1 or done == (total or self.total)):
            self._started = True  # said once the first steps are done: the run is under way
            err.print(f"{shown(self.description)}: {total or self.total:,} samples")

    def advance(self, step: int = 1) -> None:
        if self._progress is not None:
            self._progress.advance(self._task, step)

    def note(self, text: str) -> None:
        """A line of progress (e.g. a finished run), above the bar or on its own off a terminal."""
        (self._progress.console if self._progress is not None else err).print(shown(text))

    def __exit__(self, *exc) -> None:
        if self._progress is not None:
            self._progress.stop()


fmt = number_text


class FitProgress:
    """Progress on stderr: on a terminal a bar per stage with the best cost; off a terminal a plain
    line at the start, at every tenth of a stage's generations and at its end (none of it on
    stdout, so `--json` stays clean)."""

    def __init__(self):
        self.err = err
        self.live = err.is_terminal
        self._progress = None
        self._task = None
        self._stage = -1
        self._printed = -1

    def __enter__(self) -> FitProgress:
        if self.live:
            self._progress = Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.fields[info]}"),
                                      TimeElapsedColumn(), console=self.err, transient=True)
            self._progress.start()
        return self

    def __exit__(self, *exc) -> None:
        if self._progress is not None:
            self._progress.stop()

    def update(self, p) -> None:
        best = f"best cost {p.best_cost:.4g}" if p.best_cost is not None else "no feasible candidate yet"
        info = f"{best}, {p.evaluations} evaluations"
        what = f"fit {p.stage + 1}/{p.stages} {p.name}: {p.phase}"
        if self._progress is not None:
            if p.stage != self._stage:
                self._stage = p.stage
                self._task = self._progress.add_task(shown(what), total=max(p.steps, 1), info=info)
            self._progress.update(self._task, description=shown(what), completed=p.step,
                                  total=max(p.steps, p.step, 1), info=info)
            return
        tenth = max(p.steps // 10, 1)
        if p.phase in ("start", "done") or (p.phase == "search" and p.step % tenth == 0):
            step = f" {p.step}/{p.steps}" if p.phase == "search" else ""
            self.err.print(f"{shown(what)}{step}: {info}")
