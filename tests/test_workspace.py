"""The solvers' workspace (`core.workspace`): owned by its caller, bounded, and never a source of
bits.

- a fit compiles a model per candidate: a thousand models, each solved in its own workspace and
  dropped, leave the process's memory where it was after the first fifty (the module-level caches
  that held a model per entry grew a fit's worker to 4.8 GB) and leave no model alive;
- a workspace asked for many batch sizes keeps one Data of the largest and a bounded number of
  kernels over views of it;
- a run on a reused workspace gives the bits of the same run on a fresh one, for the kinematic,
  inverse and dynamic solvers and for `execute` (its buffers are always written before they are
  read, and its LU plan was chosen on that run's values);
- a workspace serves its own model only.
"""

from __future__ import annotations

import copy
import gc
import os
import tracemalloc
import weakref
from pathlib import Path

import numpy as np
import pytest

from horseleg_cli.core import dynamics as D
from horseleg_cli.core import kinematics as K
from horseleg_cli.core.data import Data
from horseleg_cli.core.workspace import SIZES, Workspace, workspace_for
from horseleg_cli.model.compile import compile_model
from horseleg_cli.simulation.run import RunOptions, RunRequest, execute
from horseleg_cli.spec.load import Override, parse_spec, validate_data
from horseleg_cli.spec.source import load_yaml

ROOT = Path(__file__).resolve().parent.parent
FOURBAR = ROOT / "mechanisms" / "fourbar_crank_rocker.yaml"
JANSEN = ROOT / "mechanisms" / "theo_jansen.yaml"
HORSE = ROOT / "mechanisms" / "horse_leg.yaml"


def _model(path: Path):
    return compile_model(parse_spec(path.read_text(), str(path)))


def _resident_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


@pytest.mark.skipif(not os.path.exists("/proc/self/statm"), reason="reads the resident set size from /proc")
def test_four_hundred_models_each_in_its_own_workspace_leave_memory_flat():
    """As a fit does: the file read once, a copy validated with a new coupler length per candidate,
    compiled, solved (inverse, batched: the plan, the batch buffers, the single-sample evaluator)
    in a workspace of its own, and dropped."""
    text = FOURBAR.read_text()
    data, smap = load_yaml(text, str(FOURBAR))
    times = K.time_grid(0.1, 0.004)  # 26 samples: the coarse pass, the batched levels, the rates
    models = []
    for i in range(400):
        if i == 50:
            gc.collect()
            before = _resident_bytes()
        loaded = validate_data(copy.deepcopy(data), smap, text, str(FOURBAR),
                               (Override("bodies.coupler.length", 0.35 + 1e-5 * i),))
        model = compile_model(loaded)
        ws = Workspace(model)
        traj = K.solve_kinematics(model, ws, times, gravity=model.analysis.gravity, method="batched")
        assert traj.stats["batched_samples"] == len(times) - 1 and ws.plan is not None
        models.append(weakref.ref(model))
        del model, ws, traj
    gc.collect()
    growth = _resident_bytes() - before
    assert sum(m() is not None for m in models) == 0  # nothing kept a model (or its workspace)
    # each workspace with its model is about 0.1 MB: kept, the 350 measured would take 35 MB
    assert growth < 4 * 2**20, f"resident memory grew {growth / 2**20:.1f} MB over 350 models"


def test_a_workspace_keeps_one_batch_of_its_largest_size_whatever_sizes_it_is_asked_for():
    model = _model(JANSEN)
    one = Data(model, 1000)
    one.head(1)  # makes its lazy buffers: what a Data of 1000 states holds once a solver has used it
    size_of_one = sum(v.nbytes for v in vars(one).values() if isinstance(v, np.ndarray) and v.base is None)
    del one
    sizes = [int(B) for B in np.random.default_rng(5).permutation(np.arange(1, 1000))[:400]]
    tracemalloc.start()
    try:
        start = tracemalloc.get_traced_memory()[0]
        ws = Workspace(model)
        batches = ws.batches
        full, _ = batches.state(1000)
        for B in sizes:
            data, kernels = batches.state(B)
            assert data.shape == (B,) and kernels.data is data
            assert np.shares_memory(data.q, full.q) and np.shares_memory(data.jac_slots, full.jac_slots)
        held = tracemalloc.get_traced_memory()[0] - start
    finally:
        tracemalloc.stop()
    assert batches.largest == 1000 and batches.state(1000)[0] is full
    assert len(batches.sizes) <= SIZES
    # one Data of the largest size, and views and bound kernels for the last few sizes only
    assert held < 1.1 * size_of_one, (held, size_of_one)
    bigger, _ = batches.state(1500)  # a larger batch replaces the Data; the views of the old one go
    assert batches.largest == 1500 and batches.sizes == [1500] and bigger is not full


def _same(a, b) -> None:
    for name in ("q", "qd", "qdd", "lam"):
        x, y = getattr(a, name), getattr(b, name)
        assert (x is None) == (y is None), name
        if x is not None:
            assert np.array_equal(x, y), name  # bit for bit


def test_a_reused_workspace_gives_the_bits_of_a_fresh_one():
    """Run X, then another run Y, then X again, all on one workspace: the last X equals X on a fresh
    workspace bit for bit (the plan was chosen on X, Y refreshed nothing, and no buffer leaks)."""
    model = _model(JANSEN)
    g = model.analysis.gravity
    times = K.time_grid(1.0, 1e-3)
    other = K.time_grid(0.7, 1.3e-3, 0.2)  # another grid, other batch sizes, other poses
    fresh = K.solve_kinematics(model, Workspace(model), times, gravity=g)
    ws = Workspace(model)
    first = K.solve_kinematics(model, ws, times, gravity=g)
    plan = ws.plan
    K.solve_kinematics(model, ws, other)
    lam = D.inverse_dynamics(model, ws, K.solve_kinematics(model, ws, other), g)
    assert np.all(np.isfinite(lam))
    again = K.solve_kinematics(model, ws, times, gravity=g)
    assert ws.plan is plan
    _same(fresh, first)
    _same(fresh, again)
    # the equations of motion: their Data is the workspace's too
    q0 = K.initial_position(model, ws)
    qd0 = D.project_velocities(model, ws, q0, model.qd_init, model.functions, 0.0, model.qd_init_given)
    steps = K.time_grid(0.05, 1e-3)
    rk4 = D.DynamicSettings(integrator="rk4")
    alone = D.forward_dynamics(model, Workspace(model), steps, q0, qd0, g, rk4)
    D.forward_dynamics(model, ws, steps, q0 + 1e-3, 2 * qd0, 0.5 * g, D.DynamicSettings(integrator="euler"))
    _same(alone, D.forward_dynamics(model, ws, steps, q0, qd0, g, rk4))


def test_a_sweep_level_run_on_a_shared_workspace_equals_it_on_its_own():
    """`execute` at L3 = min, then max, then min again in one workspace (a sweep group's order): the
    second min is the first bit for bit, and the same as a run that makes its own workspace."""
    text = HORSE.read_text()

    def request(level: str) -> RunRequest:
        return RunRequest(text, HORSE.name, 0, level, RunOptions(analysis="inverse", t_end=1.0), (),
                          (("L3", level),))

    alone = execute(request("min"))
    first = execute(request("min"))
    ws = first.workspace
    assert ws is not None and ws is not alone.workspace and ws.model is first.model
    plan = ws.plan
    assert execute(request("max"), workspace=ws).status == "ok"
    again = execute(request("min"), workspace=ws)
    assert ws.plan is plan and again.workspace is ws
    for out in (first, again):
        assert out.status == alone.status == "ok"
        assert out.record.datasets.keys() == alone.record.datasets.keys()
        for key, (values, _) in alone.record.datasets.items():
            assert np.array_equal(out.record.datasets[key][0], values), key


def test_a_workspace_serves_its_own_model_only():
    a, b = _model(FOURBAR), _model(FOURBAR)
    ws = Workspace(a)
    assert workspace_for(a, ws) is ws
    assert workspace_for(a, None).model is a and workspace_for(a, None) is not ws  # a fresh one per call
    with pytest.raises(ValueError, match="another model"):
        K.initial_position(b, ws)
    with pytest.raises(TypeError, match="Workspace"):
        K.solve_kinematics(a, K.time_grid(0.1, 0.01), None)
    with pytest.raises(ValueError, match="another model"):
        execute(RunRequest(FOURBAR.read_text(), FOURBAR.name, 0, "run"), model=b, workspace=ws)
