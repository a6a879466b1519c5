"""horseleg: planar closed-loop leg linkages."""

import os as _os

# The linear systems here are small (tens to a few hundred unknowns). With other work on the
# machine, OpenBLAS's threads stall such solves for 100-300 ms each (benchmarks/README.md), so one
# thread is the default; set OPENBLAS_NUM_THREADS yourself to override. Takes effect only if numpy
# is not imported yet.
_os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

__version__ = "0.1.0"
