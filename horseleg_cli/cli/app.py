"""The `horseleg` command: the typer app, its root options, `main()`, and every command, registered
here from its group's module (`cli.commands`). Each command reads its options, calls the Python API
(`horseleg_cli.api`) and prints what it returned (`cli.render`).

What the user asked for (tables, reports, `--json`) goes to stdout; progress, warnings and errors go
to stderr (`cli.console`). Exit codes are the `ExitCode` table (README.md, "Exit codes"); the work a
command may start is bounded by `simulation.budget`, whose limits the `--max-*` options raise.
The command modules import only typer, rich and the option lists at the top, so `--help` stays fast.
"""

from __future__ import annotations

import os
import sys
from typing import Annotated

import typer

from horseleg_cli import __version__
from horseleg_cli.cli.commands import check, classify, fit, mechanism, plot, results, runs
from horseleg_cli.cli.console import err, shown

app = typer.Typer(
    name="horseleg",
    help="Kinematic, inverse-dynamic and forward-dynamic simulation of planar closed-loop leg linkages.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
    rich_markup_mode=None,
)


def version_callback(value: bool) -> None:
    if value:
        print(f"horseleg {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool, typer.Option("--version", callback=version_callback, is_eager=True, help="print the version and exit")
    ] = False,
) -> None:
    """horseleg: planar closed-loop leg linkages."""


# every command, in the order `--help` lists them
for command in (mechanism.schema, mechanism.validate, runs.simulate, results.info, results.summary, runs.sweep,
                classify.classify, check.check, fit.fit, plot.plot, plot.animate, plot.view,
                plot.export):
    app.command(name=command.__name__)(command)


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A library's warning (numpy overflow, scipy's singular-matrix note) as one line on stderr,
    without the source line Python would print under it."""
    err.print(f"[yellow]warning:[/] {shown(category.__name__)}: {shown(message)}")


def main() -> None:
    import warnings

    from horseleg_cli.simulation import interrupts

    warnings.showwarning = _show_warning
    interrupts.install()  # SIGTERM and SIGHUP stop the work like Ctrl-C
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    if epoch is not None and not epoch.strip().isdigit():
        # numpy's f2py, which scipy imports, calls int() on it: an empty one (some CI images set it
        # so) would crash every command that fits; fit's header ignores a non-integer one anyway
        del os.environ["SOURCE_DATE_EPOCH"]
    for stream in (sys.stdout, sys.stderr):
        if hasattr(stream, "reconfigure"):
            stream.reconfigure(errors="backslashreplace")  # a file name that is not UTF-8 still prints
    app()


if __name__ == "__main__":
    main()
