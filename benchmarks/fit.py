"""How long a design question takes: `horseleg fit` on two problems, whole processes, with the
evaluations per second; and one generation's candidates evaluated one by one against batched.

Run:  .venv/bin/python benchmarks/fit.py [--repeat N] [--jobs N] [--quick]

1. **Jansen's five bars from a 10 % error.** The foot path of `mechanisms/theo_jansen.yaml` (one
   crank period at its own dt of 1 ms: 3142 reference instants, exported by `horseleg export`) is
   the target; the start is the same file with its five two-pin bars (m, j, k, c, f) each 10 % too
   long or too short (a pattern that still turns fully); bounds 0.8-1.25 x the start; the search
   settings are the defaults (differential evolution, popsize 15, at most 100 generations, then
   the least-squares polish and the compass search). Printed: wall and CPU time of the whole
   `fit --jobs N` process (median of --repeat), its evaluations and evaluations per second, and how
   far the fitted file's foot path is from Jansen's (the largest distance over the period; the
   floor is 0.5 mm, the targets file's tolerance).
2. **The horse leg's targets file** (`mechanisms/targets/horse_leg.targets.yaml`, its stages and
   local search from the shipped design, a fixed point) and the same file searched globally for
   a few generations (`search: {method: global, maxiter: 5, polish: false}`): time, evaluations
   and evaluations per second.
3. **Batched against one by one** (in-process CPU, interleaved medians): 60 candidates around the
   Jansen start (±5 % on each bar), evaluated by `Objective.evaluate` in turn and by one
   `Objective.evaluate_many` call (their kinematic solves one closed-form call over candidates x
   samples), at the file's dt (1 ms) and at dt = 20 ms (the coarse step docs/fitting.md advises
   for a search); the two give the same candidates (cost, residuals, constraints: checked to the
   bit before timing).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import re  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from _common import MECH, interleaved, machine_info, run_once, table  # noqa: E402

HORSELEG = str(Path(sys.executable).with_name("horseleg"))
JANSEN = MECH / "theo_jansen.yaml"
BARS = ["crank", "bar_j", "bar_k", "bar_c", "bar_f"]
TRUE = [15.0, 50.0, 61.9, 39.3, 39.4]  # mm, Jansen's m, j, k, c, f
SIGNS = [1, 1, -1, -1, -1]  # +10 % or -10 %: one of the patterns that still turn fully


def log(*a) -> None:
    print(*a, file=sys.stderr, flush=True)


def jansen_problem(work: Path) -> tuple[Path, Path]:
    """The start file and the targets file of problem 1, in `work`."""
    import horseleg_cli as hl

    hl.simulate(JANSEN, output=work / "true.h5")
    hl.export(work / "true.h5", work / "true")
    text = JANSEN.read_text()
    start = [v * (1 + 0.1 * s) for v, s in zip(TRUE, SIGNS, strict=True)]
    for name, v, new in zip(BARS, TRUE, start, strict=True):
        text, n = re.subn(rf"(\n  {name}:.*length: ){v}", lambda m, new=new: m.group(1) + f"{new:.4f}", text, count=1)
        assert n == 1, name
    (work / "start.yaml").write_text(text)
    bounds = "\n".join(f"  bodies.{n}.length: [{0.8 * v:.5g}, {1.25 * v:.5g}]"
                       for n, v in zip(BARS, start, strict=True))
    (work / "t.yaml").write_text(f"""schema_version: 1
parameters:
{bounds}
targets:
  - name: foot path
    path: {{point: foot, reference: true/0000_theo_jansen/points/foot.csv}}
    tolerance: 0.5                # mm
""")
    return work / "start.yaml", work / "t.yaml"


def foot_path(file: Path) -> np.ndarray:
    """The foot's positions over the file's own run (m)."""
    import horseleg_cli as hl

    return hl.simulate(file).point("foot").position


def timed_fit(args: list[str], repeat: int) -> dict:
    """Median wall and CPU time of `horseleg fit ARGS --json` (its worker processes included), and
    its report."""
    walls, cpus, report = [], [], None
    for _ in range(repeat):
        wall, cpu, _, code, out = run_once([HORSELEG, "fit", *args, "--force", "--json"], stdout=True)
        if code not in (0, 9):
            raise SystemExit(f"horseleg fit {' '.join(args)} failed with exit {code}")
        walls.append(wall)
        cpus.append(cpu)
        report = json.loads(out)
    return {"wall": statistics.median(walls), "cpu": statistics.median(cpus), "walls": walls, "report": report}


def largest_distance(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.hypot(*(a - b).T)))


def batched_rows(start: Path, targets: Path, repeat: int) -> list[list]:
    from horseleg_cli.fit import search as F
    from horseleg_cli.spec.load import read_text
    from horseleg_cli.spec.targets import load_targets

    plan = F.plan_fit(read_text(start), str(start), load_targets(targets))
    x = np.array([p.start for p in plan.free])
    stage = plan.stages[0]
    rng = np.random.default_rng(7)
    zs = [x * (1 + 0.05 * rng.uniform(-1, 1, len(x))) for _ in range(60)]
    rows = []
    for dt in (None, 0.02):
        objective = F.make_objective(plan, x, stage.free, stage.targets, dt, None, False)
        one = [objective.evaluate(z) for z in zs]
        many = objective.evaluate_many(zs)
        same = all(a.cost == b.cost and np.array_equal(a.residuals, b.residuals) and a.violation == b.violation
                   and a.reasons == b.reasons for a, b in zip(one, many, strict=True))
        if not same:
            raise SystemExit("batched candidates differ from the same candidates one by one")
        t = interleaved({"one": lambda o=objective: [o.evaluate(z) for z in zs],
                         "many": lambda o=objective: o.evaluate_many(zs)}, repeat=repeat, min_time=0.0, clock="cpu")
        label = "1 ms (the file's)" if dt is None else f"{dt * 1e3:g} ms"
        rows.append([label, sum(c.feasible for c in one), f"{t['one'] / len(zs) * 1e3:.2f} ms",
                     f"{t['many'] / len(zs) * 1e3:.2f} ms", f"{t['one'] / t['many']:.2f}x"])
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--quick", action="store_true", help="one round of each, the horse leg's global search left out")
    a = ap.parse_args()
    repeat = 1 if a.quick else a.repeat
    print("# horseleg fit\n")
    print(machine_info())
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        start, targets = jansen_problem(work)
        log("1. Jansen's five bars, default search settings")
        fitted = work / "fitted.yaml"
        r = timed_fit([str(start), "--targets", str(targets), "-o", str(fitted), "--jobs", str(a.jobs)], repeat)
        true = foot_path(JANSEN)
        before, after = foot_path(start), foot_path(fitted)
        rep = r["report"]
        print("\n## 1. Jansen's five bars from a 10 % error, default search settings, "
              f"`--jobs {a.jobs}`\n")
        print(table(["", "value"], [
            [f"wall (median of {repeat})", f"{r['wall']:.1f} s  ({', '.join(f'{w:.1f}' for w in r['walls'])})"],
            ["CPU, both processes", f"{r['cpu']:.1f} s"],
            ["evaluations", f"{rep['evaluations']:,}"],
            ["evaluations per second (wall)", f"{rep['evaluations'] / r['wall']:.0f}"],
            ["stages", "; ".join(f"{s.get('name')}: {s.get('generations')} generations, {s.get('evaluations')} "
                                 "evaluations" for s in rep["stages"])],
            ["foot path off Jansen's, start", f"{largest_distance(before, true) * 1e3:.3f} mm"],
            ["foot path off Jansen's, fitted", f"{largest_distance(after, true) * 1e3:.3g} mm (floor 0.5 mm)"],
            ["target", "<= 60 s with --jobs 2, path <= 0.5 mm"],
        ]))
        log("2. the horse leg's targets file")
        horse = MECH / "horse_leg.yaml"
        horse_targets = MECH / "targets" / "horse_leg.targets.yaml"
        rows = []
        r = timed_fit([str(horse), "--targets", str(horse_targets), "-o", str(work / "h.yaml"), "--jobs", str(a.jobs)],
                      repeat)
        rows.append(["local stages (the shipped refit)", f"{r['wall']:.1f} s", f"{r['cpu']:.1f} s",
                     f"{r['report']['evaluations']:,}", f"{r['report']['evaluations'] / r['wall']:.0f}"])
        if not a.quick:
            text = horse_targets.read_text()
            text = re.sub(r"\nsearch: .*\n", "\nsearch: {method: global, maxiter: 5, polish: false}\n", text)
            text = re.sub(r"\nstages:\n(  .*\n|    .*\n|\s*#.*\n)*", "\n", text)
            glob = work / "horse_global.targets.yaml"
            glob.write_text(text.replace("true/", str(MECH / "targets") + "/"))
            r = timed_fit([str(horse), "--targets", str(glob), "-o", str(work / "hg.yaml"), "--jobs", str(a.jobs)], 1)
            rows.append(["global, 5 generations, one stage", f"{r['wall']:.1f} s", f"{r['cpu']:.1f} s",
                         f"{r['report']['evaluations']:,}", f"{r['report']['evaluations'] / r['wall']:.0f}"])
        print(f"\n## 2. The horse leg's targets file, `--jobs {a.jobs}`\n")
        print(table(["search", "wall", "CPU", "evaluations", "evaluations / s"], rows))
        log("3. batched against one by one")
        print("\n## 3. 60 Jansen candidates: one by one against one batched call (CPU per candidate)\n")
        print(table(["run dt", "feasible", "one by one", "batched", "ratio"], batched_rows(start, targets, repeat)))


if __name__ == "__main__":
    main()
