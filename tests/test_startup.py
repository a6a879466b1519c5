"""Start-up: the commands that do not need scipy, h5py or Dask do not import them (each costs
0.1-0.3 s before the first line of output), and the LAPACK routines loaded without scipy.linalg are
scipy's own."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
HEAVY = ("scipy", "scipy.linalg", "scipy.sparse", "scipy.interpolate", "h5py", "dask", "distributed", "matplotlib")


def imported_by(args: list[str]) -> list[str]:
    """The heavy modules in sys.modules after `horseleg ARGS` ran in a fresh interpreter."""
    code = (
        "import sys\n"
        f"sys.argv = ['horseleg', *{args!r}]\n"
        "from horseleg_cli.cli.app import main\n"
        "try:\n    main()\nexcept SystemExit:\n    pass\n"
        f"print([m for m in {HEAVY!r} if m in sys.modules], file=sys.stderr)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    return ast.literal_eval(proc.stderr.strip().splitlines()[-1])  # the list printed last


@pytest.mark.parametrize("args", [["--help"], ["validate", "mechanisms/theo_jansen.yaml"],
                                  ["validate", "mechanisms/horse_leg.yaml", "--json"]])
def test_help_and_validate_import_no_scipy_h5py_or_dask(args):
    assert imported_by(args) == []


def test_help_does_not_import_numpy():
    code = ("import sys\nsys.argv = ['horseleg', '--help']\nfrom horseleg_cli.cli.app import main\n"
            "try:\n    main()\nexcept SystemExit:\n    pass\nprint('numpy' in sys.modules, file=sys.stderr)\n")
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.stderr.strip().splitlines()[-1] == "False"


def test_lapack_routines_are_scipys():
    import scipy.linalg

    from horseleg_cli.core import lapack

    rng = np.random.default_rng(3)
    A = rng.standard_normal((7, 7)) + 7 * np.eye(7)
    b = rng.standard_normal(7)
    for name in ("dgetrf", "dgetrs", "dgecon", "dgesv", "dposv", "dpotrf", "dpotrs"):
        assert getattr(lapack, name).__doc__ == getattr(scipy.linalg.lapack, name).__doc__
    lu, piv, x, info = lapack.dgesv(A, b)
    assert info == 0 and np.allclose(A @ x, b, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(lapack.dgetrf(A)[0], scipy.linalg.lapack.dgetrf(A)[0])


def test_importing_the_package_loads_none_of_its_libraries():
    """`import horseleg_cli` and listing its API cost next to nothing: the functions load numpy,
    pydantic, h5py, scipy and rich when first called."""
    libraries = ("numpy", "pydantic", "yaml", "rich", "typer", *HEAVY)
    code = ("import sys\nimport horseleg_cli as hl\nnames = dir(hl), hl.__all__, hl.__version__\n"
            "assert 'simulate' in names[0] and 'fit' in names[1]\n"
            f"print([m for m in {libraries!r} if m in sys.modules], file=sys.stderr)\n")
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert ast.literal_eval(proc.stderr.strip().splitlines()[-1]) == []


def test_the_api_names_are_the_functions_even_after_their_subpackages_load():
    """`check` and `fit` are subpackages too; importing them leaves hl.check and hl.fit the API's."""
    import horseleg_cli as hl
    from horseleg_cli.api import workflows
    from horseleg_cli.check import evaluate  # noqa: F401
    from horseleg_cli.fit import search  # noqa: F401

    assert hl.check is workflows.check and hl.fit is workflows.fit
    from horseleg_cli import fit

    assert fit is workflows.fit


def test_a_stop_signal_while_the_command_starts_ends_it_as_a_stop(tmp_path):
    """The stop signals get their meaning before the heavy imports: SIGTERM a few tenths of a second
    in (typer, rich and numpy still loading, or the run just begun) exits 130 with one line, where it
    once killed the process (143)."""
    import signal
    import time

    proc = subprocess.Popen([sys.executable, "-m", "horseleg_cli", "simulate", str(ROOT / "mechanisms" /
                             "theo_jansen.yaml"), "--t-end", "30", "-o", str(tmp_path / "s.h5")],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(0.3)
    proc.send_signal(signal.SIGTERM)
    out, errs = proc.communicate(timeout=60)
    assert proc.returncode == 130, (proc.returncode, errs)
    assert "Traceback" not in errs and "interrupted" in errs
