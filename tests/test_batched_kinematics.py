"""The batched kinematic solve against the sequential one.

The batched path (a coarse sequential pass, batched Newton on a finer grid and then on every
sample, the sequential pass as the fallback) must give what the sequential time loop gives, on every
shipped mechanism, and keep its guards: the same lock-up and branch-jump stops, at the same sample,
with the same partial trajectory. Positions are compared to 1e-12 m (or rad); rates to 1e-12
relative where the Jacobian is well conditioned, and to what its condition number allows next to a
singular pose (there a change of 1e-16 in the pose moves the rates by kappa and kappa^2 times that).
"""

from __future__ import annotations

import math
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from test_kinematics import DT, PERIOD, _lockup_text, _parallelogram_text, fourbar_reference, fourbar_text

from horseleg_cli.core import constraints as C
from horseleg_cli.core import kinematics as K
from horseleg_cli.core import newton as NR
from horseleg_cli.core.jacobian import column_scale, row_scales
from horseleg_cli.errors import BranchJumpError, LockupError, NumericalError
from horseleg_cli.model.compile import compile_model
from horseleg_cli.simulation.run import RunOptions, RunRequest, execute, resolve_drivers
from horseleg_cli.spec.load import parse_spec

ROOT = Path(__file__).resolve().parents[1]
FILES = sorted(ROOT.glob("mechanisms/*.yaml")) + sorted(ROOT.glob("tests/data/*.yaml"))


@cache
def model_of(path: Path):
    return compile_model(parse_spec(path.read_text(), str(path)))


def fully_driven_cases():
    """(label, path, driver settings) of every fully driven file; the horse leg at each L3 level."""
    cases = []
    for path in FILES:
        m = model_of(path)
        if m.mobility_after_drivers != 0:
            continue
        l3 = [d for d in m.drivers if d.name == "L3"]
        if l3:
            cases += [(f"{path.stem}-L3-{lv}", path, (("L3", lv),)) for lv in l3[0].levels]
        else:
            cases.append((path.stem, path, ()))
    return cases


CASES = fully_driven_cases()


def test_the_cases_cover_every_shipped_mechanism_and_level():
    labels = {c[0] for c in CASES}
    shipped = {p.stem for p in ROOT.glob("mechanisms/*.yaml")}
    assert shipped <= {label.split("-L3-")[0] for label in labels}
    for stem in ("horse_leg", "horse_leg_gait"):  # a file with L3 levels is a case per level
        assert {f"{stem}-L3-min", f"{stem}-L3-avg", f"{stem}-L3-max"} <= labels


def _condition(model, q: np.ndarray, f: np.ndarray) -> np.ndarray:
    """2-norm condition number of the scaled Jacobian at every sample."""
    J = C.jacobian(model, q)
    s = row_scales(model, f)
    return np.linalg.cond(s[:, :, None] * J * column_scale(model)[None, None, :])


def assert_same_samples(a, b, model, exact_rates: bool = True):
    """Positions to 1e-12; rates to 1e-12 relative, times kappa (velocities) and kappa^2
    (accelerations) unless `exact_rates`."""
    assert len(a) == len(b)
    assert np.array_equal(a.time, b.time)
    assert np.max(np.abs(a.q - b.q), initial=0.0) <= 1e-12
    kappa = np.ones(len(a)) if exact_rates else _condition(model, a.q, a.f)
    for name, power in (("qd", 1), ("qdd", 2)):
        x, y = getattr(a, name), getattr(b, name)
        rel = np.abs(x - y).max(axis=1) / np.maximum(1.0, np.abs(x).max(axis=1))
        bound = 1e-12 * kappa**power
        assert np.all(rel <= bound), (name, float(np.max(rel / bound)))


def _both(model, times, functions=None, **kw):
    """(sequential, batched): trajectories, or the errors they raised."""
    out = []
    for method in ("sequential", "batched"):
        try:
            out.append(K.solve_kinematics(model, None, times, functions, method=method, **kw))
        except NumericalError as exc:
            out.append(exc)
    return out


# =============================================================== 1. the same result everywhere
@pytest.mark.parametrize("label,path,drivers", CASES, ids=[c[0] for c in CASES])
def test_batched_equals_sequential_on_every_shipped_mechanism(label, path, drivers):
    model = model_of(path)
    functions, _ = resolve_drivers(model, drivers)
    times = K.time_grid(PERIOD, DT)  # a full crank turn
    q0 = K.initial_position(model, None, functions)
    seq, bat = _both(model, times, functions, q_start=q0)
    assert seq.stats["method"] == "sequential" and bat.stats["method"] == "batched"
    assert bat.stats["batched_samples"] == len(times) - 1  # every sample but the start, in batches
    assert bat.stats["sequential_samples"] == 0
    assert_same_samples(seq, bat, model)
    # and both satisfy the tolerance everywhere
    for tr in (seq, bat):
        pos, ang = C.violations(model, tr.q, tr.f)
        assert max(pos.max(), ang.max()) <= 1e-12


def test_simulate_writes_the_same_datasets_either_way(monkeypatch):
    """execute() (what `simulate` writes to HDF5) on the inverse analysis of Jansen's leg: the same
    datasets and attributes from the batched default and from the sequential pass."""
    text = (ROOT / "mechanisms" / "theo_jansen.yaml").read_text()
    req = RunRequest(text, "theo_jansen.yaml", 0, "run", RunOptions(analysis="inverse", t_end=1.0))
    batched = execute(req)
    original = K.solve_kinematics
    monkeypatch.setattr(K, "solve_kinematics", lambda *a, **kw: original(*a, **{**kw, "method": "sequential"}))
    sequential = execute(req)
    assert batched.status == sequential.status == "ok"
    assert batched.record.attrs.pop("kinematics") == "constructive"  # the default where a model decomposes
    sequential.record.attrs.pop("kinematics")
    assert batched.record.attrs == sequential.record.attrs
    a, b = sequential.record.datasets, batched.record.datasets
    assert a.keys() == b.keys()
    for key in a:
        x, y = np.asarray(a[key][0]), np.asarray(b[key][0])
        assert a[key][1] == b[key][1], key
        if key.endswith("violation"):  # round-off residuals, compared as such
            assert np.max(y) <= 1e-12, key
            continue
        assert np.max(np.abs(x - y)) <= 1e-12 * max(1.0, np.max(np.abs(x))), key


# ====================================================================== 2. the guards, batched
def test_lockup_mid_run_is_caught_by_the_batched_path_like_the_sequential_one():
    model = compile_model(parse_spec(_lockup_text(), "<lockup>"))
    times = K.time_grid(PERIOD, DT)
    seq, bat = _both(model, times)
    assert isinstance(seq, LockupError) and isinstance(bat, LockupError)
    assert bat.status == seq.status == "lockup"
    # the same stop: time and driver value in the message, the same joints named
    assert bat.message.split(": Newton")[0] == seq.message.split(": Newton")[0]
    joints = [set(d.split(": ", 1)[1].split(", ")) for e in (seq, bat) for d in e.details if d.startswith("joints")]
    assert len(joints) == 2 and joints[0] == joints[1] and "B" in joints[0]
    # the same partial trajectory, most of it from the batches
    assert bat.partial.stats["batched_samples"] > 0.9 * len(bat.partial)
    assert bat.partial.status == "lockup"
    assert_same_samples(seq.partial, bat.partial, model, exact_rates=False)


def test_branch_change_at_a_change_point_is_caught_by_the_batched_path():
    """A parallelogram reaching its change point (crank 180 deg between two samples) must stop,
    not slide onto the anti-parallelogram branch, batched or not."""
    model = compile_model(parse_spec(_parallelogram_text(), "<parallelogram>"))
    times = K.time_grid(PERIOD, DT)
    seq, bat = _both(model, times)
    assert isinstance(seq, BranchJumpError | LockupError)
    assert type(bat) is type(seq) and bat.status == seq.status
    assert bat.message == seq.message
    assert bat.partial.stats["batched_samples"] > 0.9 * len(bat.partial)
    assert_same_samples(seq.partial, bat.partial, model, exact_rates=False)


def test_a_sample_on_the_singular_pose_is_caught_by_the_batched_conditioning_check():
    """With a sample exactly at the parallelogram's change point the Jacobian is singular there:
    the batched conditioning test (a lower bound, then LAPACK's estimate) must stop at it."""
    model = compile_model(parse_spec(_parallelogram_text(), "<parallelogram>"))
    times = K.time_grid(PERIOD, (math.pi / 4) / 785)  # sample 785 is t = pi/4, crank at 180 deg
    seq, bat = _both(model, times)
    for exc in (seq, bat):
        assert isinstance(exc, LockupError) and "singular" in exc.message
        assert len(exc.partial) == 785
    assert bat.message.split(" (reciprocal")[0] == seq.message.split(" (reciprocal")[0]
    assert_same_samples(seq.partial, bat.partial, model, exact_rates=False)


# ===================================================== 3. branch detection inside the batch
def _fourbar_model():
    A0 = np.array([0.10, 0.0])
    B0 = fourbar_reference(np.array([0.0]))[1][0][0]
    return compile_model(parse_spec(fourbar_text(0.10, 0.35, 0.30, 0.40, A0, B0), "<fourbar>")), A0, B0


def _fourbar_pose(model, A, B, A0, B0):
    """Body coordinates (crank O-A, coupler A-B, rocker Q-B bars; origins at their midpoints, angles
    from the reference pose) of the four-bar with pins at A and B (N, 2), crank angles below pi."""
    O, Q = np.zeros(2), np.array([0.40, 0.0])

    def bar(P, R, P0, R0):
        d, d0 = R - P, R0 - P0
        phi = np.unwrap(np.arctan2(d[:, 1], d[:, 0]) - math.atan2(d0[1], d0[0]))  # samples in time order
        mid = 0.5 * (P + R)
        return np.column_stack([mid, phi])

    N = len(A)
    On, Qn = np.tile(O, (N, 1)), np.tile(Q, (N, 1))
    assert list(model.body_names) == ["crank", "coupler", "rocker"]
    return np.hstack([bar(On, A, O, A0), bar(A, B, A0, B0), bar(Qn, B, Q, B0)])


def test_solve_batch_reports_the_branch_of_every_sample():
    """Seeds on the crossed branch of a four-bar converge there, and solve_batch says so: the sign of
    det Phi_q is the other one; the positions are the closed form's."""
    model, A0, B0 = _fourbar_model()
    t = np.linspace(0.0, PERIOD, 50)
    F, Fd, Fdd = model.functions.evaluate(t)
    opened = fourbar_reference(t)
    crossed = fourbar_reference(t, sign=-1.0)
    q_open = _fourbar_pose(model, opened[0][0], opened[1][0], A0, B0)
    q_cross = _fourbar_pose(model, crossed[0][0], crossed[1][0], A0, B0)
    seeds = np.concatenate([q_open, q_cross]) + 1e-4  # both branches in one batch, off by 0.1 mm
    sol = K.solve_batch(model, None, seeds, np.concatenate([F, F]), np.concatenate([Fd, Fd]),
                        np.concatenate([Fdd, Fdd]))
    assert sol.converged.all()
    assert np.max(np.abs(sol.q - np.concatenate([q_open, q_cross]))) <= 1e-12
    assert len(set(sol.det_sign[:50])) == 1 and len(set(sol.det_sign[50:])) == 1
    assert sol.det_sign[0] == -sol.det_sign[50]
    assert np.all(sol.rcond >= 1e-6)


def test_seeds_on_the_other_branch_send_the_samples_to_the_sequential_pass(monkeypatch):
    """Level-2 seeds replaced by the crossed branch over part of the run: the batch must notice (det
    sign, continuity) and re-solve those samples sequentially; the run stays on its branch."""
    model, A0, B0 = _fourbar_model()
    times = K.time_grid(PERIOD, DT)
    seq = K.solve_kinematics(model, None, times, method="sequential")
    hermite = K.hermite

    def wrong_branch(tn, qn, vn, an, ts):
        seeds = hermite(tn, qn, vn, an, ts)
        if an is not None:  # the every-sample level
            window = (ts > 1.0) & (ts < 1.3)
            crossed = fourbar_reference(ts[window], sign=-1.0)
            seeds[window] = _fourbar_pose(model, crossed[0][0], crossed[1][0], A0, B0)
        return seeds

    monkeypatch.setattr(NR, "hermite", wrong_branch)  # where the batched pass finds it
    bat = K.solve_kinematics(model, None, times, method="batched")
    assert bat.stats["sequential_samples"] >= 299  # the window, re-solved in time order
    assert bat.stats["batched_samples"] > 0.8 * len(times)
    assert_same_samples(seq, bat, model)
    assert np.all(fourbar_reference(times)[1][0][:, 1] > 0)
    B = C.point_kinematics(model, bat.q, bat.qd, bat.qdd, model.point_body, model.point_local)[0]
    assert np.max(np.abs(B[:, model.point_index("B")] - fourbar_reference(times)[1][0])) <= 1e-9


# ======================================================== 4. a batch across sweep members
def test_one_batch_mixes_sweep_members_and_times():
    """solve_batch takes seeds and driver values per sample with no time axis: the horse leg at its
    three L3 levels and many crank angles, shuffled into one batch, solves to what the runs of each
    level give (positions and rates; the runs are the batched ones, equal to the sequential ones
    by the test above)."""
    model = model_of(ROOT / "mechanisms" / "horse_leg.yaml")
    times = K.time_grid(PERIOD, DT)
    rng = np.random.default_rng(0)
    parts = {k: [] for k in ("seed", "f", "fd", "fdd", "q", "qd", "qdd")}
    for level in ("min", "avg", "max"):
        functions, _ = resolve_drivers(model, (("L3", level),))
        tr = K.solve_kinematics(model, None, times, functions, method="batched")
        pick = rng.choice(len(times), 200, replace=False)
        parts["seed"].append(tr.q[pick] + rng.normal(scale=1e-6, size=(200, model.n_coords)))
        for k in ("f", "fd", "fdd", "q", "qd", "qdd"):
            parts[k].append(getattr(tr, k)[pick])
    order = rng.permutation(600)
    cat = {k: np.concatenate(v)[order] for k, v in parts.items()}
    assert len(np.unique(cat["f"][:, model.driver("L3").column])) == 3
    sol = K.solve_batch(model, None, cat["seed"], cat["f"], cat["fd"], cat["fdd"])
    assert sol.converged.all()
    assert np.max(np.abs(sol.q - cat["q"])) <= 1e-12
    for k in ("qd", "qdd"):
        want = cat[k]
        assert np.max(np.abs(getattr(sol, k) - want) / np.maximum(1.0, np.abs(want))) <= 1e-12
    assert len(set(sol.det_sign)) == 1
