"""Measured speed-up candidates for the core, tried by monkeypatching (the core is NOT changed).

Run:  .venv/bin/python benchmarks/opportunities.py [--quick]

Each candidate is applied inside a context manager, the Jansen kinematic run (solve_kinematics) and
rk4 run (forward_dynamics) are timed against the unpatched baseline (median of several runs), and
the patched results are compared with the baseline's (max abs difference over q, qd, qdd, lambda):
a candidate that changes the answer beyond round-off is flagged.

  A  constraints.rotate / perp build their (.., 2) result in a preallocated array instead of
     np.stack (np.stack costs ~4 us of Python per call; rotate is the most-called function)
  B  DenseLU calls LAPACK getrf/getrs directly (scipy.linalg.lapack) instead of lu_factor/lu_solve,
     whose scipy >= 1.15 batching/array-API wrappers cost more than a 21 x 21 LU
  C  the dense EquationsOfMotion solve calls LAPACK gesv directly instead of numpy.linalg.solve
  D  one pose evaluation per state: the pin/slider geometry (_Pair: 2 rotations, trig) computed once
     and shared by residual, jacobian_values and gamma (emulated with an exact-content cache)
  all  A + B + C + D together
Start-up candidates (fresh interpreters, median of 5):
  E  console.py importing numpy lazily: `horseleg --help` with numpy replaced by an empty stub
  F  scipy.interpolate (table drivers only) and scipy.sparse (sparse path only) imported lazily:
     `horseleg validate` with those modules replaced by empty stubs
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import subprocess
import sys
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
import scipy.linalg as sla  # noqa: E402
from _common import MECH, ROOT, machine_info, per_call, table  # noqa: E402

from horseleg_cli.core import constraints as C  # noqa: E402
from horseleg_cli.core import dynamics as D  # noqa: E402
from horseleg_cli.core import kinematics as K  # noqa: E402
from horseleg_cli.core import linsolve  # noqa: E402


# ---------------------------------------------------------------------------------- patches
def fast_rotate(phi, v):
    c, s = np.cos(phi), np.sin(phi)
    out = np.empty(np.shape(phi) + (2,))
    out[..., 0] = c * v[:, 0] - s * v[:, 1]
    out[..., 1] = s * v[:, 0] + c * v[:, 1]
    return out


def fast_perp(v):
    out = np.empty(np.shape(v))
    out[..., 0] = -v[..., 1]
    out[..., 1] = v[..., 0]
    return out


@contextlib.contextmanager
def patch_A():
    saved = C.rotate, C.perp
    C.rotate, C.perp = fast_rotate, fast_perp
    try:
        yield
    finally:
        C.rotate, C.perp = saved


_getrf, _getrs, _gesv = sla.lapack.dgetrf, sla.lapack.dgetrs, sla.lapack.dgesv


def _dense_init(self, A):
    A = np.asarray(A, dtype=float)
    self.lu, self.piv, info = _getrf(A)
    if info > 0:  # the same warning lu_factor gives; the callers' checks see the zero pivot
        warnings.warn(f"Diagonal number {info} is exactly zero. Singular matrix.", sla.LinAlgWarning, stacklevel=2)
    self._anorm = float(np.abs(A).sum(axis=0).max())


def _dense_solve(self, b):
    x, info = _getrs(self.lu, self.piv, b)
    return x


@contextlib.contextmanager
def patch_B():
    saved = linsolve.DenseLU.__init__, linsolve.DenseLU.solve
    linsolve.DenseLU.__init__, linsolve.DenseLU.solve = _dense_init, _dense_solve
    try:
        yield
    finally:
        linsolve.DenseLU.__init__, linsolve.DenseLU.solve = saved


@contextlib.contextmanager
def patch_C():
    """numpy.linalg.solve -> LAPACK gesv for single 2-D systems, only while forward dynamics runs
    (batched calls and everything else keep numpy's)."""
    original = np.linalg.solve

    def solve(a, b):
        if np.ndim(a) == 2 and np.ndim(b) == 1:
            lu, piv, x, info = _gesv(a, b)
            if info > 0:
                raise np.linalg.LinAlgError("Singular matrix")
            return x
        return original(a, b)

    np.linalg.solve = solve
    try:
        yield
    finally:
        np.linalg.solve = original


@contextlib.contextmanager
def patch_D():
    """_Pair positions cached on the exact bytes of (family, qe) for single-sample calls."""
    Original = C._Pair
    cache: dict = {}

    class CachedPair:
        def __new__(cls, qe, fam, qde=None):
            if qe.shape[0] != 1:
                return Original(qe, fam, qde)
            key = (id(fam), qe.tobytes())
            base = cache.get(key)
            if base is None:
                if len(cache) > 64:
                    cache.clear()
                base = Original(qe, fam)
                cache[key] = base
            if qde is None:
                return base
            pr = object.__new__(Original)
            pr.__dict__.update(base.__dict__)
            pr.w_i = qde[:, fam.bi, 2]
            pr.w_j = qde[:, fam.bj, 2]
            pr.dd = (qde[:, fam.bj, :2] + pr.w_j[..., None] * C.perp(pr.sj)
                     - qde[:, fam.bi, :2] - pr.w_i[..., None] * C.perp(pr.si))
            return pr

    C._Pair = CachedPair
    try:
        yield
    finally:
        C._Pair = Original


@contextlib.contextmanager
def patch_all():
    with patch_A(), patch_B(), patch_C(), patch_D():
        yield


PATCHES = [("baseline", contextlib.nullcontext), ("A rotate/perp without np.stack", patch_A),
           ("B DenseLU via LAPACK getrf/getrs", patch_B), ("C EOM dense solve via LAPACK gesv", patch_C),
           ("D one pose evaluation per state (cache)", patch_D), ("all of A-D", patch_all)]


# ------------------------------------------------------------------------------------ runs
def core_runs(file: str, t_end: float, dt: float):
    from horseleg_cli.model.compile import compile_model
    from horseleg_cli.spec.load import parse_spec

    model = compile_model(parse_spec((MECH / file).read_text(), file))
    times = K.time_grid(t_end, dt)
    q0 = K.initial_position(model)
    qd0 = D.project_velocities(model, q0, model.qd_init, model.functions, 0.0, model.qd_init_given)
    g = model.analysis.gravity

    def kin():
        return K.solve_kinematics(model, times, q_start=q0)

    def rk4():
        return D.forward_dynamics(model, times, q0, qd0, g, D.DynamicSettings(integrator="rk4"))

    return model, kin, rk4


def _diff(a, b) -> float:
    d = max(float(np.max(np.abs(a.q - b.q))), float(np.max(np.abs(a.qd - b.qd))),
            float(np.max(np.abs(a.qdd - b.qdd))))
    if a.lam is not None and b.lam is not None:
        d = max(d, float(np.max(np.abs(a.lam - b.lam))))
    return d


def core_table(t_end: float, dt: float, rounds: int) -> str:
    """Variants interleaved round by round (a burst of load hits every variant alike); medians of
    wall and of process CPU time (which leaves out the time other processes took the core)."""
    rows = []
    for file in ("theo_jansen.yaml", "slider_crank.yaml"):
        model, kin, rk4 = core_runs(file, t_end, dt)
        answers, wall, cpu = {}, {}, {}
        for label, patch in PATCHES:
            with patch():
                answers[label] = (kin(), rk4())  # warm-up, and the answer to compare
            wall[label], cpu[label] = {"k": [], "r": []}, {"k": [], "r": []}
        for rnd in range(rounds):
            order = PATCHES[rnd % len(PATCHES):] + PATCHES[: rnd % len(PATCHES)]
            for label, patch in order:
                with patch():
                    for key, fn in (("k", kin), ("r", rk4)):
                        t0, c0 = time.perf_counter(), time.process_time()
                        fn()
                        wall[label][key].append(time.perf_counter() - t0)
                        cpu[label][key].append(time.process_time() - c0)
        med = statistics.median
        b = {key: (med(wall["baseline"][key]), med(cpu["baseline"][key])) for key in ("k", "r")}
        for label, _ in PATCHES:
            cells = [file.removesuffix(".yaml"), label]
            for key in ("k", "r"):
                w, c = med(wall[label][key]), med(cpu[label][key])
                cells += [f"{w:.3f} s", f"{100 * (1 - w / b[key][0]):+.0f} %", f"{c:.3f} s",
                          f"{100 * (1 - c / b[key][1]):+.0f} %"]
            d = max(_diff(answers[label][0], answers["baseline"][0]), _diff(answers[label][1], answers["baseline"][1]))
            rows.append(cells + [f"{d:.1e}"])
        print(f"  measured {file}", file=sys.stderr, flush=True)
    return table(["mechanism", "candidate", "kinematic wall", "saved", "kinematic CPU", "saved", "rk4 wall", "saved",
                  "rk4 CPU", "saved", "max abs diff"], rows, "ll" + "r" * 9)


def micro_table(repeat: int) -> str:
    """The single calls behind B and C, on the Jansen Phi_q (21) and KKT (42)."""
    from horseleg_cli.model.compile import compile_model
    from horseleg_cli.spec.load import parse_spec

    model = compile_model(parse_spec((MECH / "theo_jansen.yaml").read_text(), "jansen"))
    q = K.initial_position(model)
    J = C.jacobian(model, q[None])[0]
    r = np.random.default_rng(0).standard_normal(21)
    eom = D.EquationsOfMotion(model, model.functions, np.array([0, -9.81]), D.DynamicSettings(linear_solver="dense"))
    eom.accelerations(0.0, q, np.zeros(21))
    Kk = eom.K.copy()
    rk = np.random.default_rng(1).standard_normal(42)
    rows = []
    cases = [
        ("DenseLU(Phi_q).solve(r), 21 x 21", lambda: linsolve.DenseLU(J).solve(r)),
        ("  same via getrf + getrs (B)", lambda: _dense_solve(_mk(J), r)),
        ("  LAPACK dgetrf alone", lambda: _getrf(J)),
        ("numpy.linalg.solve(KKT), 42 x 42", lambda: np.linalg.solve(Kk, rk)),
        ("  same via LAPACK dgesv (C)", lambda: _gesv(Kk, rk)),
        ("constraints.rotate, 10 pins", lambda: C.rotate(q[None, 2::3][:, :7].repeat(2, axis=1)[:, :10],
                                                        model.pins.si)),
        ("  fast_rotate (A)", lambda: fast_rotate(q[None, 2::3][:, :7].repeat(2, axis=1)[:, :10], model.pins.si)),
        ("C.residual, 1 sample", lambda: C.residual(model, q[None], np.zeros((1, 1)))),
        ("C.jacobian_values, 1 sample", lambda: C.jacobian_values(model, q[None])),
        ("C.gamma, 1 sample", lambda: C.gamma(model, q[None], q[None], np.zeros((1, 1)), np.ones((1, 1)),
                                              np.zeros((1, 1)))),
        ("D.applied_forces, 1 sample", lambda: D.applied_forces(model, q[None], q[None], np.array([0, -9.81]))),
        ("model.functions.evaluate(t)", lambda: model.functions.evaluate(0.3)),
        ("EquationsOfMotion.accelerations (dense)", lambda: eom.accelerations(0.3, q, np.zeros(21))),
    ]
    for label, fn in cases:
        rows.append([label, f"{per_call(fn, repeat=repeat) * 1e6:.1f}"])
    return table(["call (Jansen)", "us per call"], rows, "lr")


def _mk(J):
    o = object.__new__(linsolve.DenseLU)
    _dense_init(o, J)
    return o


# -------------------------------------------------------------------------------- start-up
def _wall(cmd: list[str], repeat: int) -> float:
    subprocess.run(cmd, cwd=ROOT, capture_output=True, check=True)
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(cmd, cwd=ROOT, capture_output=True, check=True)
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


STUB = ("import sys, types\nfor _n in {names!r}:\n"
        "    _m = types.ModuleType(_n); _m.CubicSpline = None; sys.modules[_n] = _m\n")
RUN_CLI = "sys.argv = {argv!r}\nfrom horseleg_cli.cli.app import main\nmain()\n"


def startup_table(repeat: int) -> str:
    py = sys.executable
    helpv = ["horseleg", "--help"]
    valv = ["horseleg", "validate", "mechanisms/theo_jansen.yaml"]
    rows = []
    for label, names, argv in (("E  horseleg --help", ("numpy",), helpv),
                               ("F  horseleg validate theo_jansen.yaml",
                                ("scipy.interpolate", "scipy.sparse", "scipy.sparse.linalg"), valv)):
        base = _wall([py, "-c", "import sys\n" + RUN_CLI.format(argv=argv)], repeat)
        stub = _wall([py, "-c", STUB.format(names=names) + RUN_CLI.format(argv=argv)], repeat)
        rows.append([label, ", ".join(names), f"{base * 1e3:.0f} ms", f"{stub * 1e3:.0f} ms",
                     f"{(base - stub) * 1e3:.0f} ms"])
    return table(["start-up", "modules stubbed (not imported)", "as is", "stubbed", "saved"], rows, "llrrr")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="t_end 0.25 s, 3 rounds (about 30 s)")
    args = ap.parse_args(argv)
    t_end, dt = (0.25, 1e-3) if args.quick else (0.3, 1e-3)
    repeat = 3 if args.quick else 5
    print("## Optimisation candidates (monkeypatched, not applied to the core)\n")
    print(machine_info())
    print(f"core runs: solve_kinematics and forward_dynamics(rk4), t_end {t_end} s, dt {dt} s, "
          f"variants interleaved, median of {repeat} rounds after a warm-up\n", flush=True)
    print(core_table(t_end, dt, repeat))
    print()
    print(micro_table(5 if args.quick else 9))
    print()
    print(startup_table(3 if args.quick else 5))
    print()


if __name__ == "__main__":
    main()
