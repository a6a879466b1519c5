"""The first lines the `horseleg` executable runs: the stop signals get their meaning ("stop, keep
what is done", `simulation.interrupts`) before anything heavy is imported. typer, rich and numpy take
a few tenths of a second to import, and a SIGTERM in that time killed the process (exit 143) instead
of ending it like every later one (exit 130)."""

from __future__ import annotations

import sys


def main() -> None:
    from horseleg_cli.simulation import interrupts

    interrupts.install()
    try:
        from horseleg_cli.cli.app import main as run
    except KeyboardInterrupt:  # stopped while starting: nothing was begun
        sys.stderr.write("interrupted\n")
        sys.exit(130)
    run()
