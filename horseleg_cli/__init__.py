"""horseleg: planar closed-loop leg linkages, as a Python library and the `horseleg` command.

    import horseleg_cli as hl
    mech = hl.load("mechanisms/theo_jansen.yaml")
    res = hl.simulate(mech, analysis="inverse")
    res.point("foot").position, res.metrics()["duty_factor"]

The names below are loaded when first used (`import horseleg_cli` loads neither numpy nor pydantic);
docs/api.md documents them. Errors are `horseleg_cli.errors` types, each with its `exit_code`.
"""

import os as _os
import sys as _sys
import types as _types

# The linear systems here are small (tens to a few hundred unknowns). With other work on the
# machine, OpenBLAS's threads stall such solves for 100-300 ms each (benchmarks/README.md), so one
# thread is the default; set OPENBLAS_NUM_THREADS yourself to override. Takes effect only if numpy
# is not imported yet.
_os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

__version__ = "0.1.0"

_HOMES = {
    "horseleg_cli.api.mechanism": ("Mechanism", "load", "loads", "schema", "validate"),
    "horseleg_cli.api.results": ("Result", "ResultsFile", "ground_rule", "info", "open", "summary"),
    "horseleg_cli.api.runs": ("Sweep", "simulate", "sweep"),
    "horseleg_cli.api.targets": ("Targets", "load_targets", "loads_targets"),
    "horseleg_cli.api.workflows": ("CheckReport", "FitResult", "check", "classify", "classify_fourbar", "fit",
                                   "run_check"),
    "horseleg_cli.api.figures": ("animate", "export", "figure_data", "plot", "view"),
    "horseleg_cli.errors": ("ExitCode", "HorselegError", "InputFileError", "SpecError", "ModelError",
                            "NumericalError", "LockupError", "BranchJumpError", "UsageError", "BudgetError",
                            "OutputPathError", "OutputExistsError", "ResultsFileError", "FitInfeasibleError",
                            "FitInterrupted", "RunInterrupted"),
}
_HOME = {name: module for module, names in _HOMES.items() for name in names}
__all__ = ["__version__", *_HOME]


def __getattr__(name: str):
    module = _HOME.get(name)
    if module is None:
        raise AttributeError(f"module 'horseleg_cli' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # found once; later lookups do not come here
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})


class _Package(_types.ModuleType):
    """`check` and `fit` name both an API function and a subpackage (horseleg_cli/check/,
    horseleg_cli/fit/). The package's attribute is the function (`hl.check`, `hl.fit`); importing
    the subpackage does not replace it, and the subpackage is reached by its dotted name
    (`from horseleg_cli.fit import search`), through sys.modules."""

    def __setattr__(self, name: str, value) -> None:
        if name in _HOME and isinstance(value, _types.ModuleType):
            return
        super().__setattr__(name, value)


_sys.modules[__name__].__class__ = _Package
