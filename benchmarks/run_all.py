"""Run every benchmark and print everything (`make bench`).

Run:  .venv/bin/python benchmarks/run_all.py [--quick] [--out FILE] [--only NAME ...]

Each script runs in its own interpreter, so the BLAS thread setting of the linear-solver tables
(OPENBLAS_NUM_THREADS=1, set before numpy loads; part 4 of that script compares it with OpenBLAS's
default) does not leak into the others. The full set takes about 20 minutes on 2 cores (headline.py's
100-member sweep and 10^6-step run, and fit.py's three default-settings fits, are most of it); --quick
about 6 minutes. Progress lines go to
stderr, the report (markdown) to stdout and, with --out, to a file.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
SCRIPTS = {
    "headline": ["headline.py"],
    "linear_solvers": ["linear_solvers.py", "--threads", "1"],
    "runs": ["runs.py"],
    "fit": ["fit.py"],
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer sizes, repeats and shorter runs")
    ap.add_argument("--out", type=Path, help="also write the report to this file")
    ap.add_argument("--only", nargs="+", choices=list(SCRIPTS), help="run only these scripts")
    args = ap.parse_args(argv)
    report: list[str] = []
    t_all = time.perf_counter()
    status = 0
    for name in args.only or SCRIPTS:
        cmd = [sys.executable, str(HERE / SCRIPTS[name][0]), *SCRIPTS[name][1:]] + (["--quick"] if args.quick else [])
        print(f"[bench] {' '.join(Path(c).name if i < 2 else c for i, c in enumerate(cmd))}", file=sys.stderr,
              flush=True)
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True, cwd=HERE.parent)
        assert proc.stdout is not None
        for line in proc.stdout:
            sys.stdout.write(line)
            sys.stdout.flush()
            report.append(line)
        rc = proc.wait()
        took = time.perf_counter() - t0
        note = f"_({name}: {took:.0f} s{'' if rc == 0 else f', exit code {rc}'})_\n\n"
        sys.stdout.write(note)
        report.append(note)
        status = status or rc
    total = f"_(all benchmarks: {time.perf_counter() - t_all:.0f} s)_\n"
    sys.stdout.write(total)
    report.append(total)
    if args.out:
        args.out.write_text("".join(report))
        print(f"[bench] report written to {args.out}", file=sys.stderr)
    return status


if __name__ == "__main__":
    sys.exit(main())
