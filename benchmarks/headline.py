"""The headline figures against their targets, measured in one run, as medians with ratios.

Run:  .venv/bin/python benchmarks/headline.py [--quick] [--repeat N] [--no-references]

Rows (Jansen: mechanisms/theo_jansen.yaml, 4 s at dt = 1 ms, crank at 2 rad/s, the shipped mass model):
  1. the Jansen inverse pass, 4000 samples, solve alone: the closed-form floor (benchmarks/jansen_floor.py,
     checked against horseleg to 1e-9 m first), the closed-form steps alone (positions, velocities,
     accelerations), `solve_kinematics` (the closed form with Newton's stops and residual guard),
     the inverse pass (the same with the multipliers), Newton's batched and sequential passes;
     in-process CPU time, interleaved medians; and where the closed-form time goes;
  2. `horseleg simulate theo_jansen.yaml --analysis inverse`, the whole process, beside Exudyn and
     MuJoCo running the same leg (benchmarks/reference_engines.py) when a Python with them is found;
  3. `--analysis dynamic --integrator euler`: us per step in-process, and the whole process;
  4. `--integrator rk4`: us per step in-process;
  5. a 100-value L3 sweep of the horse leg, inverse, `--jobs 2` (gzip, the default, and
     `--compression none`), the whole process, and where one member's time goes;
  6. `horseleg classify horse_leg.yaml`, the whole process;
  7. the peak RSS of a 10^6-step kinematic run (10^5 with --quick), and of one ten times shorter;
  8. start-up: `horseleg --help` and `horseleg validate theo_jansen.yaml`.

Whole processes: every command (horseleg's and the engines') is run once to warm the file cache,
then `--repeat` rounds (default 5) of all of them in turn, so a burst of load hits them alike; the
figures are medians of the wall clock and of the child's CPU time, and each ratio divides two medians
of the same rounds. In-process figures: process CPU time, interleaved round-robin, median of 7.
The BLAS runs one thread (OPENBLAS_NUM_THREADS=1, set before numpy loads, as horseleg does).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy loads (horseleg's own default)

import argparse  # noqa: E402
import contextlib  # noqa: E402
import pickle  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from _common import MECH, ROOT, interleaved, machine_info, run_once, table  # noqa: E402

VENV_BIN = ROOT / ".venv" / "bin"
HORSELEG = str(VENV_BIN / "horseleg")
JANSEN = str(MECH / "theo_jansen.yaml")
HORSE = str(MECH / "horse_leg.yaml")
T_END, DT = 4.0, 1e-3


def fmt(seconds: float | None) -> str:
    if seconds is None or seconds != seconds:
        return "-"
    if seconds < 1e-3:
        return f"{seconds * 1e6:.1f} us"
    if seconds < 1.0:
        return f"{seconds * 1e3:.1f} ms"
    return f"{seconds:.2f} s"


def ratio(a: float | None, b: float | None) -> str:
    return f"{a / b:.2f}x" if a is not None and b else "-"


# ----------------------------------------------------------------------------- whole processes
def rounds(commands: dict[str, list[str]], repeat: int, cwd: Path) -> dict[str, dict]:
    """Every command once (warm-up), then `repeat` rounds of all of them in turn (the order rotated
    each round). Medians of wall and CPU time, the largest peak RSS, the last exit code."""
    for cmd in commands.values():
        run_once(cmd, cwd)
    got: dict[str, list] = {k: [] for k in commands}
    keys = list(commands)
    for r in range(repeat):
        for key in keys[r % len(keys):] + keys[: r % len(keys)]:
            got[key].append(run_once(commands[key], cwd))
    return {k: {"wall": statistics.median(x[0] for x in v), "cpu": statistics.median(x[1] for x in v),
                "rss": max(x[2] for x in v), "code": v[-1][3]} for k, v in got.items()}


def jansen_model():
    from horseleg_cli.model.compile import compile_model
    from horseleg_cli.spec.load import parse_spec

    return compile_model(parse_spec(Path(JANSEN).read_text(), JANSEN))


# ----------------------------------------------------------------------------- 1. solve alone
def row_solve(repeat: int) -> tuple[list[list], dict]:
    import jansen_floor

    from horseleg_cli.core import constructive as CS
    from horseleg_cli.core import dynamics as D
    from horseleg_cli.core import kinematics as K
    from horseleg_cli.core.workspace import Workspace

    model = jansen_model()
    ws = Workspace(model)  # every solve below reuses its buffers and its LU plan
    times = K.time_grid(T_END, DT)
    q0 = K.initial_position(model, ws)
    g = model.analysis.gravity
    c0 = time.process_time()
    traj = K.solve_kinematics(model, ws, times, q_start=q0)  # the closed form (the model decomposes)
    cold = time.process_time() - c0
    assert traj.stats["method"] == "constructive"
    err = jansen_floor.check(model, traj)
    assert err <= 1e-9, f"the floor and horseleg differ by {err:.3g}"
    newton_ws = Workspace(model)
    newton = K.solve_kinematics(model, newton_ws, times, q_start=q0, method="batched")
    seq = K.solve_kinematics(model, newton_ws, times, q_start=q0, method="sequential")
    assert np.max(np.abs(seq.q - traj.q)) <= 1e-12 and np.max(np.abs(newton.q - traj.q)) <= 1e-12
    fused = K.solve_kinematics(model, ws, times, q_start=q0, gravity=g)
    separate = D.inverse_dynamics(model, ws, traj, g)
    assert np.max(np.abs(fused.lam - separate)) <= 1e-9 * np.max(np.abs(separate))
    d = ws.decomposition
    geom = CS.geometry(d, model)
    F, Fd, Fdd = model.functions.evaluate(times)
    block = np.empty((3, 1, model.n_coords, len(times)))

    fns = {
        "floor": lambda: jansen_floor.jansen_points(times),
        "pva": lambda: CS.evaluate(d, geom, F, Fd, Fdd, out=block),
        "auto": lambda: K.solve_kinematics(model, ws, times, q_start=q0),
        "inverse": lambda: K.solve_kinematics(model, ws, times, q_start=q0, gravity=g),
        "newton": lambda: K.solve_kinematics(model, newton_ws, times, q_start=q0, method="batched"),
        "newton inverse": lambda: K.solve_kinematics(model, newton_ws, times, q_start=q0, method="batched",
                                                     gravity=g),
    }
    med = interleaved(fns, repeat=repeat, min_time=0.05, clock="cpu")
    med_seq = interleaved({"seq": lambda: K.solve_kinematics(model, newton_ws, times, q_start=q0,
                                                             method="sequential")},
                          repeat=1, min_time=0.0, clock="cpu")["seq"]
    f, n = med["floor"], len(times)

    def line(label, v, target=""):
        return [label, fmt(v), f"{v / f:.1f}", f"{v / n * 1e6:.2f} us", target]

    rows = [
        ["closed-form floor (positions, velocities, accelerations; checked to 1e-9 m)", fmt(f), "1.0", "", ""],
        line("closed form, the steps alone: positions, velocities, accelerations (`constructive.evaluate`)",
             med["pva"], "<= 3x floor"),
        line("`solve_kinematics` (closed form + Newton's stops and residual guard)", med["auto"],
             "<= 3x floor (the whole solve)"),
        line("the inverse pass: the same + the multipliers (batched transposed LU)", med["inverse"]),
        line("Newton, `solve_kinematics(method='batched')`", med["newton"]),
        line("Newton, the inverse pass", med["newton inverse"]),
        line("Newton, sequential", med_seq),
        line("closed form, first call on a fresh workspace (decomposition, buffers)", cold),
    ]
    return rows, {"stats": traj.stats, "floor": f, "auto": med["auto"], "inverse": med["inverse"],
                  "pva": med["pva"], "floor_error": err}


def where_constructive_time_goes(repeat: int) -> list[list]:
    """The parts of the closed-form solve on the same run (`core.constructive`)."""
    from horseleg_cli.core import constructive as CS
    from horseleg_cli.core import kinematics as K
    from horseleg_cli.core.workspace import Workspace

    model = jansen_model()
    ws = Workspace(model)
    times = K.time_grid(T_END, DT)
    d, s = ws.decomposition, K.KinematicSettings()
    geom = CS.geometry(d, model)
    F, Fd, Fdd = model.functions.evaluate(times)
    block = np.empty((3, 1, model.n_coords, len(times)))
    guard = ws.guard(len(times))
    rotors = guard.data.rotor[None]
    sol = CS.evaluate(d, geom, F, Fd, Fdd, times=times, branch_ratio=s.branch_ratio, out=block, rotor_out=rotors)
    g = model.analysis.gravity
    fns = {
        "positions (x, y, phi of every body)": lambda: CS.evaluate(d, geom, F, out=block[:1]),
        "+ velocities": lambda: CS.evaluate(d, geom, F, Fd, out=block[:2]),
        "+ accelerations": lambda: CS.evaluate(d, geom, F, Fd, Fdd, out=block),
        "+ Newton's stops (branch crossing, continuation test), rotors out":
            lambda: CS.evaluate(d, geom, F, Fd, Fdd, times=times, branch_ratio=s.branch_ratio, out=block,
                                rotor_out=rotors),
        "the residual guard (arm table, constraint kernels)":
            lambda: CS.residual_guard(model, guard, sol, 0, F, Fd, Fdd, s),
        "the multipliers (forces, Jacobian slots, batched transposed LU)":
            lambda: CS.multipliers(model, ws, guard.data, sol, 0, len(times), Fd, Fdd, g, 0),
    }
    med = interleaved(fns, repeat=repeat, min_time=0.02, clock="cpu")
    return [[k, fmt(v)] for k, v in med.items()]


def rows_steps(repeat: int) -> dict:
    from horseleg_cli.core import dynamics as D
    from horseleg_cli.core import kinematics as K
    from horseleg_cli.core.workspace import Workspace
    from horseleg_cli.model.compile import compile_model
    from horseleg_cli.spec.load import parse_spec

    model = jansen_model()
    ws = Workspace(model)
    times = K.time_grid(0.5, DT)
    q0 = K.initial_position(model, ws)
    qd0 = D.project_velocities(model, ws, q0, model.qd_init, model.functions, 0.0, model.qd_init_given)
    g = model.analysis.gravity
    fb = compile_model(parse_spec((MECH / "fourbar_crank_rocker.yaml").read_text(), "fourbar"))
    fb_ws = Workspace(fb)
    fq = K.initial_position(fb, fb_ws)
    fqd = D.project_velocities(fb, fb_ws, fq, np.zeros(fb.n_coords), fb.functions, 0.0)
    eom = D.EquationsOfMotion(fb, fb_ws, fb.functions, fb.analysis.gravity, D.DynamicSettings())
    fns = {
        "euler": lambda: D.forward_dynamics(model, ws, times, q0, qd0, g, D.DynamicSettings(integrator="euler")),
        "rk4": lambda: D.forward_dynamics(model, ws, times, q0, qd0, g, D.DynamicSettings(integrator="rk4")),
        "eom": lambda: eom.accelerations(0.1, fq, fqd),
    }
    med = interleaved(fns, repeat=repeat, min_time=0.0, clock="cpu")
    steps = len(times) - 1
    return {"euler": med["euler"] / steps, "rk4": med["rk4"] / steps, "eom": med["eom"]}


# ----------------------------------------------------------------------------------- 5. sweep
def sweep_breakdown(count: int) -> list[list]:
    """One group of an L3 sweep of the horse leg (inverse), in-process CPU, stage by stage: what a
    worker does per member, and what the leader does per member."""
    from horseleg_cli.analysis.ground import ground_rule
    from horseleg_cli.api.results import Result
    from horseleg_cli.io import results as R
    from horseleg_cli.model.compile import compile_model
    from horseleg_cli.simulation import run as X
    from horseleg_cli.simulation import sweep as S
    from horseleg_cli.spec.load import parse_spec

    text = Path(HORSE).read_text()
    model = compile_model(parse_spec(text, HORSE))
    lv = model.driver("L3").levels
    reqs = S.plan(text, HORSE, [S.parse_axis("driver", f"L3={lv['min']!r}:{lv['max']!r}:{count}")],
                  X.RunOptions(analysis="inverse", store="motion"))  # what `sweep` stores by default
    group = next(S.grouped(reqs, S.group_size(len(reqs))))
    rule = ground_rule(text)
    stages: dict[str, list[float]] = {}

    @contextlib.contextmanager
    def stage(name):
        c0 = time.process_time()
        yield
        stages.setdefault(name, []).append(time.process_time() - c0)

    tmp = Path(tempfile.mkdtemp(prefix="horseleg-sweep-"))
    for rep in range(3):
        with stage("the group's parse, compile, assembly and closed-form solve with multipliers, one call "
                   "(here per member)"):
            solved, workspaces = X.solve_together(group.requests)
        with R.ResultsWriter(tmp / f"r{rep}.h5", mechanism_text=text, command="bench", software_version="bench",
                             force=True) as writer:
            for request in group.requests:
                with stage("execute: datasets and record of the solved run"):
                    outcome = X.execute(request, workspace=workspaces[request.overrides],
                                        solved=solved[request.index])
                for compression in ("gzip", "none"):
                    with stage(f"pack_run ({compression}) in the worker"):
                        packed = R.pack_run(outcome.record, compression)
                with stage("pickle + unpickle the packed record"):
                    packed = pickle.loads(pickle.dumps(packed))
                with stage("leader: copy the packed run into the file"):
                    writer.add_run(packed)
                with stage("leader: summary metrics (read from the packed run)"):
                    Result.from_record(packed).summary(rule=rule)
    per = len(group.requests)
    rows = []
    for name, v in stages.items():
        each = statistics.median(v) / (per if "per member" in name else 1)  # once per group
        rows.append([name, fmt(each), fmt(each * count / 2) if "leader" not in name else fmt(each * count)])
    rows.append([f"group size {per} ({count} runs)", "", ""])
    return rows


# ------------------------------------------------------------------------------------ main
def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="3 rounds, a 20-value sweep, a 10^5-step memory run")
    ap.add_argument("--repeat", type=int, default=None, help="rounds of the whole processes (default 5, quick 3)")
    ap.add_argument("--no-references", action="store_true", help="do not time Exudyn / MuJoCo even if installed")
    args = ap.parse_args(argv)
    repeat = args.repeat or (3 if args.quick else 5)
    inner = 5 if args.quick else 7
    print("## The headline figures, measured in one run\n")
    print(machine_info())
    print(f"Jansen {T_END} s at dt {DT} s ({int(round(T_END / DT))} steps); whole processes: {repeat} interleaved "
          f"rounds, medians; in-process: CPU time, interleaved, median of {inner} rounds\n", flush=True)

    solve_rows, solve = row_solve(inner)
    print("### 1. Jansen inverse pass, 4000 samples, solve alone\n")
    print(table(["what", "CPU (median)", "x floor", "per sample", "target"], solve_rows, "lrrrl"))
    s = solve["stats"]
    print(f"\nclosed-form run: {s['steps']} steps, {s['polished_samples']} samples polished by Newton; "
          f"floor vs horseleg: {solve['floor_error']:.1e} m\n")
    print("Where the closed-form solve's time goes:\n")
    print(table(["part", "CPU (median)"], where_constructive_time_goes(inner), "lr"))
    print(flush=True)

    print("  measuring whole processes ...", file=sys.stderr, flush=True)
    tmp = Path(tempfile.mkdtemp(prefix="horseleg-bench-"))
    out = str(tmp / "out.h5")
    base = [HORSELEG, "simulate", JANSEN, "--t-end", str(T_END), "--dt", str(DT), "-o", out, "--force"]
    commands = {
        "inverse": base + ["--analysis", "inverse"],
        "euler": base + ["--analysis", "dynamic", "--integrator", "euler"],
        "classify": [HORSELEG, "classify", HORSE],
        "help": [HORSELEG, "--help"],
        "validate": [HORSELEG, "validate", JANSEN],
    }
    engines = {} if args.no_references else reference_commands(tmp)
    commands.update({k: v["cmd"] for k, v in engines.items() if "cmd" in v})
    procs = rounds(commands, repeat, tmp)  # every path is absolute; MuJoCo may write a log in its cwd
    steps = rows_steps(inner)

    print("  measuring the sweeps ...", file=sys.stderr, flush=True)
    count = 20 if args.quick else 100
    from horseleg_cli.model.compile import compile_model
    from horseleg_cli.spec.load import parse_spec

    lv = compile_model(parse_spec(Path(HORSE).read_text(), HORSE)).driver("L3").levels
    sweep = [HORSELEG, "sweep", HORSE, "--l3", f"{lv['min']!r}:{lv['max']!r}:{count}", "--analysis", "inverse",
             "--jobs", "2", "-o", str(tmp / "sweep.h5"), "--force"]
    sweeps = rounds({"gzip": sweep, "none": sweep + ["--compression", "none"]}, 1 if args.quick else 2, tmp)

    print("  measuring the long runs' memory ...", file=sys.stderr, flush=True)
    steps_long = 100_000 if args.quick else 1_000_000
    long_cmd = [HORSELEG, "simulate", JANSEN, "--analysis", "kinematic", "--dt", str(DT), "-o",
                str(tmp / "long.h5"), "--force", "--t-end"]
    long = run_once(long_cmd + [repr(steps_long * DT)], tmp)
    short = run_once(long_cmd + [repr(steps_long * DT / 10)], tmp)
    with contextlib.suppress(OSError):
        os.remove(tmp / "long.h5")

    ex, mj = procs.get("exudyn"), procs.get("mujoco")
    inv, eul = procs["inverse"], procs["euler"]

    def vs(p, key="wall"):
        parts = []
        for name, ref in (("Exudyn", ex), ("MuJoCo", mj)):
            parts.append(f"{name} {fmt(ref[key])} ({ratio(p[key], ref[key])})" if ref else f"{name} not timed")
        return ", ".join(parts)

    gz, nz = sweeps["gzip"], sweeps["none"]
    rows = [
        ["`simulate theo_jansen.yaml --analysis inverse`, whole process, wall", fmt(inv["wall"]), vs(inv),
         "<= 0.75x Exudyn, <= 1.0x MuJoCo"],
        ["  the same, CPU", fmt(inv["cpu"]), vs(inv, "cpu"), ""],
        ["the same, solve alone (row 1, the inverse pass)", fmt(solve["inverse"]),
         f"floor {fmt(solve['floor'])} ({solve['inverse'] / solve['floor']:.1f}x)", ""],
        ["Jansen p+v+a, closed form, solve alone (row 1)", fmt(solve["pva"]),
         f"floor {fmt(solve['floor'])} ({solve['pva'] / solve['floor']:.1f}x)", "<= 3x floor"],
        ["`--analysis dynamic --integrator euler`, per step", f"{steps['euler'] * 1e6:.1f} us",
         f"Exudyn (implicit, per step) {engines['exudyn']['step'] * 1e6:.0f} us" if "exudyn" in engines
         and "step" in engines["exudyn"] else "", "<= 25 us"],
        ["  the same, whole process, wall", fmt(eul["wall"]), vs(eul), "<= 1.0x Exudyn"],
        ["`--integrator rk4`, per step", f"{steps['rk4'] * 1e6:.1f} us", "", "<= 100 us"],
        ["one equations-of-motion call, four-bar", f"{steps['eom'] * 1e6:.1f} us", "", ""],
        [f"{count}-value L3 sweep of the horse leg, inverse, `--jobs 2`, whole process (gzip)",
         f"{fmt(gz['wall'])} ({fmt(gz['cpu'])} CPU)",
         f"one Exudyn process {fmt(ex['wall'])} ({ratio(gz['wall'], ex['wall'])})" if ex else "",
         "<= 3x one Exudyn Jansen process"],
        ["  the same, `--compression none`", f"{fmt(nz['wall'])} ({fmt(nz['cpu'])} CPU)",
         f"({ratio(nz['wall'], ex['wall'])})" if ex else "", ""],
        ["`classify horse_leg.yaml`, whole process", fmt(procs["classify"]["wall"]), "", "<= 1 s"],
        [f"{steps_long:,}-step kinematic run, peak RSS", f"{long[2] / 2**20:.0f} MB ({fmt(long[0])})"
         + ("" if long[3] == 0 else f" exit {long[3]}"),
         f"{steps_long // 10:,} steps: {short[2] / 2**20:.0f} MB", "flat, <= 200 MB"],
        ["`horseleg --help`", fmt(procs["help"]["wall"]), "", ""],
        ["`horseleg validate theo_jansen.yaml`", fmt(procs["validate"]["wall"]), "", ""],
    ]
    print("### 2. The headline table\n")
    print(table(["what", "horseleg", "reference (same rounds)", "target"], rows, "lrll"))
    for name, info in engines.items():
        print(f"\n{name}: {info['note']}")
    print(f"\n### 3. Where one member of the {count}-value L3 sweep spends its time (in-process CPU, median of 3)\n")
    print(table(["stage", "one member", f"x {count} (workers: / 2)"], sweep_breakdown(count), "lrr"))
    print()


def reference_commands(tmp: Path) -> dict:
    """The engines' whole-process commands (benchmarks/reference_engines.py), where a Python with
    them is found, with a note on what each computes."""
    import json

    import reference_engines as RE

    out: dict = {}
    py = RE.python_for("exudyn")
    if py is None:
        out["exudyn"] = {"note": "not installed (set HORSELEG_REFERENCE_PYTHON to a python with exudyn)"}
    else:
        spec = tmp / "jansen.json"
        spec.write_text(json.dumps(RE.jansen_spec(T_END, DT)))
        proc = subprocess.run([py, RE.__file__, "exudyn", str(spec)], capture_output=True, text=True, check=True,
                              cwd=tempfile.gettempdir())
        took, dev = (float(x) for x in proc.stdout.split())
        out["exudyn"] = {"cmd": [py, RE.__file__, "exudyn", str(spec)], "step": took / round(T_END / DT),
                         "note": f"the same leg, model and start (RigidBody2D, RevoluteJoint2D, the crank held by a "
                                 f"velocity-level coordinate constraint, implicit generalized-alpha); stepping "
                                 f"{took * 1e3:.0f} ms; the foot ends {dev:.1e} m from horseleg's; it writes no "
                                 "results file"}
    py = RE.python_for("mujoco")
    if py is None:
        out["mujoco"] = {"note": "not installed (set HORSELEG_REFERENCE_PYTHON to a python with mujoco)"}
    else:
        proc = subprocess.run([py, RE.__file__, "mujoco", repr(T_END), repr(DT)], capture_output=True, text=True,
                              check=True, cwd=tempfile.gettempdir())
        took, dev = (float(x) for x in proc.stdout.split())
        out["mujoco"] = {"cmd": [py, RE.__file__, "mujoco", repr(T_END), repr(DT)],
                         "note": f"forward dynamics with a position servo on the crank and soft loop constraints "
                                 f"(not the same computation: the foot strays up to {dev * 1e3:.2f} mm from the "
                                 f"closed form); stepping {took * 1e3:.0f} ms"}
    return out


if __name__ == "__main__":
    main()
