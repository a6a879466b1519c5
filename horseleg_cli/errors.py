"""Error types shared by every layer, each with the process exit code the CLI maps it to.

The core raises these; only the CLI turns them into messages and exit codes. The table of codes is
documented in README.md ("Exit codes") and must stay in step with `ExitCode`.

One rule decides the code of a problem with a command-line option, wherever it is raised (the CLI,
the run layer, a worker): a nonsensical option value is a usage error, exit 2. The exception are the
options whose values are the mechanism file's own names and fields (`--set`, `--driver`, `--l3`):
they are checked like the file, and a bad one is a spec error, exit 4. `SpecError` applies the rule
when the "file" it names is an option (`SpecError("--fourbar", ...)`), so no caller has to.
"""

from __future__ import annotations

from enum import IntEnum


def printable(text: str) -> str:
    """`text` as valid UTF-8 for a terminal, a JSON document or an HDF5 string: the undecodable bytes
    of a file name (which Python carries as lone surrogates) are shown as \\xNN escapes."""
    try:
        return text.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")
    except UnicodeEncodeError:  # a surrogate that is no escaped byte
        return text.encode("utf-8", "backslashreplace").decode("utf-8")


def visible(text: str) -> str:
    """`printable(text)` with every character that would act on a terminal or a parser instead of
    showing (control and format characters: escape and OSC sequences, carriage returns, newlines,
    bidirectional overrides, zero-width marks) written as its Python escape (\\x1b, \\n, \\u202e). The one
    rule for a string that came from a file (a name, a message, a YAML key) and is shown to a person:
    it can neither forge lines nor drive the terminal."""
    s = printable(text)
    if s.isprintable():
        return s
    return "".join(ch if ch.isprintable() else ch.encode("unicode_escape").decode("ascii") for ch in s)


class ExitCode(IntEnum):
    OK = 0
    INTERNAL = 1  # a bug: an unexpected exception
    USAGE = 2  # bad command-line usage (typer/click's own code)
    INPUT_FILE = 3  # a file is missing, unreadable, or not text
    SPEC = 4  # the mechanism file is invalid (YAML syntax, schema, names, units)
    MODEL = 5  # the mechanism compiles but cannot be assembled / is ill-posed
    NUMERICAL = 6  # a run stopped: lock-up, branch jump, Newton failure, blow-up
    OUTPUT_EXISTS = 7  # refusing to overwrite an output without --force
    RESULTS = 8  # a results file is not a horseleg results file / lacks data
    TARGET_FAILED = 9  # `horseleg check`: a target (expectation) does not hold
    FIT_INFEASIBLE = 10  # `horseleg fit`: no candidate within the bounds meets the constraints
    INTERRUPTED = 130  # Ctrl-C, SIGTERM or SIGHUP


# Options whose values name or set something in the mechanism file: checked like the file (exit 4).
MECHANISM_OPTIONS = ("--set", "--driver", "--l3")


def option_exit_code(source: str) -> ExitCode | None:
    """The exit code of a problem whose source is `source`: None when it is not a command-line
    option (then the error's own code holds)."""
    if not source.startswith("--"):
        return None
    name = source.split()[0].split("=")[0]
    return ExitCode.SPEC if name in MECHANISM_OPTIONS else ExitCode.USAGE


class HorselegError(Exception):
    """Base class: a message meant for the user, and the exit code."""

    exit_code: ExitCode = ExitCode.INTERNAL

    def __init__(self, message: str, *, details: list[str] | None = None):
        super().__init__(message)
        self.message = message
        self.details = list(details or [])

    def __str__(self) -> str:
        return "\n".join([self.message, *self.details])


class InputFileError(HorselegError):
    exit_code = ExitCode.INPUT_FILE


class SpecError(HorselegError):
    """One or more problems in a mechanism file. `problems` holds (location, message) pairs.
    `file` may name a command-line option instead (`SpecError("--fourbar", ...)`); the exit code then
    follows `option_exit_code`."""

    def __init__(self, file: str, problems: list[tuple[str, str]]):
        self.file = file
        self.problems = problems
        self.exit_code = option_exit_code(str(file)) or ExitCode.SPEC
        if len(problems) == 1 and not problems[0][0] and self.exit_code == ExitCode.USAGE:
            super().__init__(f"{file}: {problems[0][1]}")  # an option's one problem reads as one line
            return
        head = f"{file}: {len(problems)} problem{'s' if len(problems) != 1 else ''}"
        super().__init__(head, details=[f"{loc}: {msg}" if loc else msg for loc, msg in problems])


class ModelError(HorselegError):
    exit_code = ExitCode.MODEL


class NumericalError(HorselegError):
    """A run could not go on. `partial` holds the samples computed before the failure, if any."""

    exit_code = ExitCode.NUMERICAL

    def __init__(self, message: str, *, status: str = "failed", details: list[str] | None = None,
                 partial=None):
        super().__init__(message, details=details)
        self.status = status
        self.partial = partial


class LockupError(NumericalError):
    def __init__(self, message: str, *, details: list[str] | None = None, partial=None):
        super().__init__(message, status="lockup", details=details, partial=partial)


class BranchJumpError(NumericalError):
    def __init__(self, message: str, *, details: list[str] | None = None, partial=None):
        super().__init__(message, status="branch_jump", details=details, partial=partial)


class UsageError(HorselegError):
    """A command-line value that makes no sense (negative time step, unknown integrator, ...)."""

    exit_code = ExitCode.USAGE


class BudgetError(UsageError):
    """The work asked for exceeds a stated budget (samples, memory, runs, bodies); an option raises it."""


class OutputPathError(HorselegError):
    """The output cannot be written: its directory is missing or not writable, it is not a regular
    file, it is the input, or the disk filled up while writing."""

    exit_code = ExitCode.INPUT_FILE


class OutputExistsError(HorselegError):
    exit_code = ExitCode.OUTPUT_EXISTS


class ResultsFileError(HorselegError):
    exit_code = ExitCode.RESULTS


class FitInfeasibleError(HorselegError):
    """`fit` found no candidate that meets the hard constraints; nothing is written."""

    exit_code = ExitCode.FIT_INFEASIBLE


class FitInterrupted(HorselegError):
    """A stop signal ended `fit`'s search: it has no result, and nothing is written."""

    exit_code = ExitCode.INTERRUPTED


class RunInterrupted(HorselegError):
    """Ctrl-C or SIGTERM during a run; `partial` holds what was computed."""

    exit_code = ExitCode.INTERRUPTED

    def __init__(self, message: str, *, partial=None):
        super().__init__(message)
        self.status = "interrupted"
        self.partial = partial
