"""The core's per-model caches (single-sample evaluators, batch buffers) are bounded: a fit compiles
a model per candidate, and a cache that held each one (its value refers to its model, so a weak
reference alone never lets go) grew a worker to 4.8 GB in eight minutes."""

from __future__ import annotations

import gc
import weakref
from pathlib import Path

import numpy as np

from horseleg_cli.core import kinematics as K
from horseleg_cli.model.compile import compile_model
from horseleg_cli.spec.load import load_spec

ROOT = Path(__file__).resolve().parent.parent


def test_models_a_run_no_longer_uses_are_released():
    loaded = load_spec(ROOT / "mechanisms" / "fourbar_crank_rocker.yaml")
    refs, first = [], None
    for _ in range(3 * K.CACHED_MODELS):
        model = compile_model(loaded)
        refs.append(weakref.ref(model))
        q = K.initial_position(model)  # fills the single-sample cache
        if first is None:
            first = q
        assert np.array_equal(q, first)  # a fresh evaluator gives the same pose
        del model
    gc.collect()
    alive = sum(r() is not None for r in refs)
    assert 1 <= alive <= K.CACHED_MODELS


def test_a_model_in_use_keeps_its_evaluator():
    loaded = load_spec(ROOT / "mechanisms" / "fourbar_crank_rocker.yaml")
    model = compile_model(loaded)
    assert K._pose(model) is K._pose(model)
    for _ in range(K.CACHED_MODELS - 1):  # other models, fewer than the cache holds
        K._pose(compile_model(loaded))
    assert K._pose(model) is K._pose(model)
