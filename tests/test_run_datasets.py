"""A run's datasets made when read (`simulation.run.RunDatasets`, what a fit's candidate reads) are
the datasets a results file gets: the same paths in the same order, the same arrays to the bit, the
same units, and a `store` leaves out the same ones; reading one family makes only that family."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from horseleg_cli.simulation.run import RunDatasets, RunOptions, RunRequest, execute, stored
from horseleg_cli.spec.load import read_text

MECH = Path(__file__).resolve().parents[1] / "mechanisms"


@pytest.mark.parametrize("file, analysis", [("theo_jansen.yaml", "inverse"), ("slider_crank.yaml", "kinematic"),
                                            ("horse_leg.yaml", "inverse"), ("fourbar_crank_rocker.yaml", "dynamic")])
@pytest.mark.parametrize("store", ["all", "motion"])
def test_made_when_read_equals_made_at_once(file, analysis, store):
    path = MECH / file
    request = RunRequest(read_text(path), str(path), 0, "x", RunOptions(analysis=analysis, dt=0.01, t_end=0.5,
                                                                         store=store))
    eager = execute(request).record.datasets
    lazy = execute(request, lazy=True).record.datasets
    assert isinstance(lazy, RunDatasets) and not isinstance(eager, RunDatasets)
    assert list(lazy) == list(eager) and len(lazy) == len(eager)
    for key, (values, unit) in eager.items():
        assert key in lazy
        got, got_unit = lazy[key]
        assert got_unit == unit and np.array_equal(got, values), key
    assert set(eager) == set(stored(dict(eager), store))
    assert "points/nowhere/position" not in lazy and "bodies" not in lazy and "nothing" not in lazy


def test_reading_one_point_makes_that_point_alone():
    path = MECH / "theo_jansen.yaml"
    lazy = execute(RunRequest(read_text(path), str(path), 0, "x", RunOptions(dt=0.01)), lazy=True).record.datasets
    foot = lazy["points/foot/position"][0]
    assert set(lazy._made) == {"points/foot"} and lazy._state is None  # no pose evaluation of every body
    assert foot.shape == (len(lazy["time"][0]), 2)
