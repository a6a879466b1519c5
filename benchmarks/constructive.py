"""The closed-form (constructive) solver against the closed-form floor and against Newton, on Jansen's
leg (mechanisms/theo_jansen.yaml, 4 s at dt = 1 ms: 4001 samples), and its throughput over many
parameter sets.

Run:  .venv/bin/python benchmarks/constructive.py [--repeat N] [--quick]

Rows, in-process CPU time, interleaved round-robin, medians of --repeat rounds (default 7):
  - the floor (benchmarks/jansen_floor.py: one hand-written dyad chain, points only);
  - `constructive.evaluate`: positions / + velocities / + accelerations (every body's x, y, phi and
    rates), into an output block that is reused, then into a fresh one (a run's real cost: fresh
    memory is paid per page on first touch, and on this machine's virtual machine a page costs more
    than the arithmetic on it);
  - the same + the stops Newton makes (a crossing of a dyad's branches; the continuation's
    extrapolation test);
  - `ConstructiveSolver.solve`: all of it + the reference continuation + Newton's residual guard
    from the constraint kernels: the trajectory `solve_kinematics` gives;
  - Newton (`solve_kinematics`, batched, assembly done beforehand);
  - rates by the batched LU of the Jacobian (`kinematics.batch_rates`) at the closed-form poses,
    against the closed-form rates (both exact: their largest difference is printed);
  - S parameter sets (Jansen legs with bars up to 2 % longer or shorter) x 4001 samples in one
    call, S = 1, 20, 100: `evaluate` and `solve_sets` (with the guard), per set and per sample.
Checks before timing: the floor, Newton and the constructive agree on every point to 1e-9 m.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy loads (horseleg's own default)

import argparse  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))

import jansen_floor  # noqa: E402
import numpy as np  # noqa: E402
from _common import MECH, compile_text, fmt_time, interleaved, machine_info, table  # noqa: E402

T_END, DT = 4.0, 1e-3


def jittered(text: str, k: int, rng) -> str:
    for length in ("15.0", "50.0", "61.9", "39.3", "39.4"):
        text = text.replace(f"length: {length},", f"length: {float(length) * (1 + rng.uniform(-0.02, 0.02))!r},")
    return text.replace("name: theo_jansen", f"name: jansen_{k}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--quick", action="store_true", help="fewer rounds, S up to 20")
    args = ap.parse_args()
    repeat = 3 if args.quick else args.repeat

    from horseleg_cli.core import constructive as CS
    from horseleg_cli.core import jacobian as J
    from horseleg_cli.core import kinematics as K
    from horseleg_cli.core.workspace import Workspace
    from horseleg_cli.model.decompose import decompose

    text = (MECH / "theo_jansen.yaml").read_text()
    model = compile_text(text, str(MECH / "theo_jansen.yaml"))
    d = decompose(model)
    g = CS.geometry(d, model)
    times = K.time_grid(T_END, DT)
    N = len(times)
    F, Fd, Fdd = model.functions.evaluate(times)
    q0 = K.initial_position(model, None)
    solver = CS.ConstructiveSolver(model, d)
    traj = solver.solve(times)
    newton = K.solve_kinematics(model, None, times, q_start=q0, method="batched")
    err = max(jansen_floor.check(model, traj), jansen_floor.check(model, newton))
    assert err <= 1e-9, f"the floor, Newton and the constructive differ by {err:.3g} m"
    pos_err = np.max(np.abs(traj.q - newton.q) * J.column_scale(model)) / model.length_scale
    sys.stderr.write(f"checked: floor, Newton and constructive agree to {err:.1e} m; "
                     f"constructive - Newton {pos_err:.1e} of the size\n")

    out = np.empty((3, 1, 3 * model.n_bodies, N))
    ratio = K.KinematicSettings().branch_ratio
    pos = CS.evaluate(d, g, F, out=out[:1])
    lu_qd, lu_qdd, _ = K.batch_rates(model, None, np.ascontiguousarray(pos.q[0]), F, Fd, Fdd)
    rate_diff = max(float(np.max(np.abs(lu_qd - traj.qd) * J.column_scale(model)) / np.max(np.abs(traj.qd))),
                    float(np.max(np.abs(lu_qdd - traj.qdd) * J.column_scale(model)) / np.max(np.abs(traj.qdd))))

    def by_lu():
        p = CS.evaluate(d, g, F, out=out[:1])
        K.batch_rates(model, None, np.ascontiguousarray(p.q[0]), F, Fd, Fdd)

    fns = {
        "floor": lambda: jansen_floor.jansen_points(times),
        "pos": lambda: CS.evaluate(d, g, F, out=out[:1]),
        "vel": lambda: CS.evaluate(d, g, F, Fd, out=out[:2]),
        "acc": lambda: CS.evaluate(d, g, F, Fd, Fdd, out=out),
        "acc fresh": lambda: CS.evaluate(d, g, F, Fd, Fdd),
        "stops": lambda: CS.evaluate(d, g, F, Fd, Fdd, times=times, branch_ratio=ratio, out=out),
        "solve": lambda: solver.solve(times),
        "solve reused": lambda: solver.solve(times, out=out),
        "lu": by_lu,
        "newton": lambda: K.solve_kinematics(model, None, times, q_start=q0, method="batched"),
    }
    sys.stderr.write("timing the Jansen rows ...\n")
    med = interleaved(fns, repeat=repeat, min_time=0.05, clock="cpu")
    f = med["floor"]

    def row(label, key, note=""):
        v = med[key]
        return [label, fmt_time(v), f"{v / f:.2f}", f"{v / N * 1e6:.2f} us", note]

    rows = [
        row("closed-form floor (points only; benchmarks/jansen_floor.py)", "floor"),
        row("`evaluate` positions (x, y, phi of every body), block reused", "pos"),
        row("  + velocities", "vel"),
        row("  + accelerations", "acc", "target <= 3x floor"),
        row("  + accelerations, into a fresh block", "acc fresh", "fresh pages on first touch"),
        row("  + Newton's stops (branch crossing, continuation test)", "stops"),
        row("`ConstructiveSolver.solve` (+ reference continuation, residual guard)", "solve",
            "what `solve_kinematics` returns"),
        row("  the same into a reused block", "solve reused", "no fresh pages"),
        row("positions, then rates by the batched LU (`batch_rates`)", "lu",
            f"rates differ from closed form by {rate_diff:.1e}"),
        row("Newton: `solve_kinematics`, batched", "newton"),
    ]
    print(f"## Constructive solver, Jansen's leg, {N} samples\n")
    print(machine_info())
    print()
    print(table(["what", "CPU (median)", "x floor", "per sample", "note"], rows, "lrrrl"))
    print(f"\nNewton / solve: {med['newton'] / med['solve']:.1f}x; closed-form rates vs LU rates: "
          f"{(med['lu'] - med['pos']) / (med['acc'] - med['pos']):.1f}x the cost\n")

    # ------------------------------------------------------------------ parameter sets
    rng = np.random.default_rng(5)
    sizes = (1, 20) if args.quick else (1, 20, 100)
    models = [compile_text(jittered(text, k, rng), f"<jansen {k}>") for k in range(max(sizes))]
    set_rows = []
    for n in (N, 100):  # a run's samples, and a probe's few
        t, Fn, Fdn, Fddn = times[:n], F[:n], Fd[:n], Fdd[:n]
        for S in sizes:
            geom = CS.geometry(d, models[:S])
            block = np.empty((3, S, 3 * model.n_bodies, n))
            ws = Workspace(models[0])  # its guard buffers serve every set
            sys.stderr.write(f"timing S = {S}, N = {n} ...\n")
            m = interleaved({
                "evaluate": lambda geom=geom, block=block, Fn=Fn, Fdn=Fdn, Fddn=Fddn:
                    CS.evaluate(d, geom, Fn, Fdn, Fddn, out=block),
                "sets": lambda S=S, ws=ws, t=t, Fn=Fn, Fdn=Fdn, Fddn=Fddn:
                    CS.solve_sets(d, models[:S], Fn, Fdn, Fddn, times=t, workspace=ws),
            }, repeat=max(3, repeat // 2), min_time=0.1, clock="cpu")
            for key, label in (("evaluate", "`evaluate` p+v+a"), ("sets", "`solve_sets` (+ stops, guard)")):
                v = m[key]
                set_rows.append([S, n, label, fmt_time(v), fmt_time(v / S), f"{v / (S * n) * 1e6:.3f} us"])
    print("## S parameter sets x N samples in one call\n")
    print(table(["S", "N", "what", "CPU (median)", "per set", "per set and sample"], set_rows, "rrlrrr"))


if __name__ == "__main__":
    main()
