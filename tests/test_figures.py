"""`horseleg plot` and `horseleg animate`: every kind renders headless from a short run, shows the
stored data (not a recomputation), is labelled, and a kind that does not apply exits 8 with one
line and no file."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image
from results_fixtures import MECH, ONE_PERIOD, ROOT, horse_sweep, invoke, single_run, summary

from horseleg_cli.analysis.gait import GroundRule
from horseleg_cli.errors import ExitCode
from horseleg_cli.figures import kinds
from horseleg_cli.figures.data import FigureData
from horseleg_cli.io.results import ResultsFile

KINDS = ("mechanism", "trajectory", "kinematics", "torque", "loops", "metrics", "energy", "coordinates", "series")
DRAWN = KINDS[:-1]  # what --kind all draws without a --y
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("figures")
    return {
        "horse": horse_sweep(d),
        "jansen": single_run(d, "theo_jansen", "kinematic"),
        "slider": single_run(d, "slider_crank", "inverse"),
    }


@pytest.fixture()
def horse(files):
    with ResultsFile(files["horse"]) as rf:
        yield FigureData(rf, GroundRule.parse("2%"))


def data_lines(ax):
    """Lines that carry data (a label not starting with '_' or many points)."""
    return [ln for ln in ax.get_lines() if len(ln.get_xdata()) > 2]


# -------------------------------------------------------------------------------------- the CLI
def test_plot_all_writes_every_kind_that_applies(files, tmp_path):
    res = invoke("plot", files["horse"], "--kind", "all", "-o", tmp_path / "figs", "--json")
    out = json.loads(res.stdout)
    assert [f["kind"] for f in out["files"]] == list(DRAWN)
    assert [s["kind"] for s in out["skipped"]] == ["series"] and "--y" in out["skipped"][0]["reason"]
    for f in out["files"]:
        data = (tmp_path / "figs" / f"{f['kind']}.png").read_bytes()
        assert data.startswith(PNG) and len(data) == f["bytes"] > 10_000
        w, h = Image.open(tmp_path / "figs" / f"{f['kind']}.png").size
        assert 400 < w < 2000 and 300 < h < 1600, (f["kind"], w, h)  # a few hundred kB at most
    assert sorted(p.name for p in (tmp_path / "figs").iterdir()) == sorted(f"{k}.png" for k in DRAWN)


def test_plot_all_skips_what_does_not_apply(files, tmp_path):
    res = invoke("plot", files["jansen"], "-o", tmp_path / "j", "--json")
    out = json.loads(res.stdout)
    assert [f["kind"] for f in out["files"]] == ["mechanism", "trajectory", "kinematics", "energy", "coordinates"]
    reasons = {s["kind"]: s["reason"] for s in out["skipped"]}
    assert set(reasons) == {"torque", "loops", "metrics", "series"}
    assert "--analysis inverse" in reasons["torque"] and "no loops" in reasons["loops"]
    assert "one run" in reasons["metrics"]


@pytest.mark.parametrize(
    ("name", "kind", "words"),
    [
        ("jansen", "metrics", "needs a sweep, and the file holds one run"),
        ("jansen", "loops", "declares no loops"),
        ("jansen", "torque", "no driver efforts are stored"),
    ],
)
def test_a_kind_that_does_not_apply_exits_8_with_one_line_and_no_file(files, tmp_path, name, kind, words):
    target = tmp_path / "x.png"
    res = invoke("plot", files[name], "--kind", kind, "-o", target, code=ExitCode.RESULTS)
    assert res.stdout == ""
    message = " ".join(res.stderr.split())  # one message; rich folds it at 120 columns when piped
    assert message.startswith("error: ") and message.count("error") == 1 and words in message, res.stderr
    assert len(message) < 240
    assert list(tmp_path.iterdir()) == []


def test_plot_refuses_to_overwrite_without_force(files, tmp_path):
    target = tmp_path / "m.png"
    invoke("plot", files["jansen"], "--kind", "mechanism", "-o", target)
    before = target.read_bytes()
    res = invoke("plot", files["jansen"], "--kind", "mechanism", "-o", target, "--at", "1.0",
                 code=ExitCode.OUTPUT_EXISTS)
    assert "--force" in res.stderr and target.read_bytes() == before
    invoke("plot", files["jansen"], "--kind", "mechanism", "-o", target, "--at", "1.0", "--force")
    assert target.read_bytes() != before
    assert [p.name for p in tmp_path.iterdir()] == ["m.png"]  # no temporary file left


def test_plot_format_follows_the_extension(files, tmp_path):
    invoke("plot", files["jansen"], "--kind", "trajectory", "-o", tmp_path / "t.svg")
    invoke("plot", files["jansen"], "--kind", "trajectory", "-o", tmp_path / "t.pdf")
    svg = (tmp_path / "t.svg").read_text()
    assert svg.lstrip().startswith("<?xml") and "<svg" in svg
    assert (tmp_path / "t.pdf").read_bytes().startswith(b"%PDF")


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (("--kind", "bogus"), "unknown --kind"),
        (("--kind", "mechanism", "-o", "x.jpg"), "unknown figure format"),
        (("--kind", "all", "-o", "x.png"), "give -o a directory"),
        (("--kind", "mechanism", "--at", "99"), "outside run"),
        (("--kind", "mechanism", "--run", "nosuch"), "no such run"),
    ],
)
def test_bad_options_exit_2(files, tmp_path, monkeypatch, args, words):
    monkeypatch.chdir(tmp_path)
    res = invoke("plot", files["jansen"], *args, code=ExitCode.USAGE)
    assert words in res.stderr
    assert list(tmp_path.iterdir()) == []


def test_commands_that_draw_nothing_never_import_matplotlib():
    res = subprocess.run([sys.executable, "-X", "importtime", "-m", "horseleg_cli", "--help"],
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 0 and "plot" in res.stdout and "animate" in res.stdout and "export" in res.stdout
    modules = {line.rsplit("|", 1)[-1].strip().split(".")[0] for line in res.stderr.splitlines() if "|" in line}
    assert "typer" in modules  # the probe sees imports (numpy: no longer, --help does not load it)
    assert not modules & {"matplotlib", "PIL"}, modules & {"matplotlib", "PIL"}


# ---------------------------------------------------------------------------- what is drawn
def test_mechanism_draws_the_stored_positions_of_every_pin(horse, files):
    fig, _ = kinds.build("mechanism", horse, at=2.0)
    assert len(fig.axes) == 2  # one panel per run
    pins = horse.geometry.pins
    assert set(pins) == {"O1", "O2", "A", "B", "C", "D", "E", "F", "I", "J", "H"}
    with ResultsFile(files["horse"]) as rf:
        for ax, name in zip(fig.axes, rf.run_names, strict=True):
            t = rf.dataset(name, "time")
            i = int(np.argmin(np.abs(t - 2.0)))
            want = np.array([rf.dataset(name, f"points/{p}/position")[i] for p in pins])
            marker_lines = [ln for ln in ax.get_lines() if ln.get_marker() == "o" and len(ln.get_xdata()) == len(pins)]
            assert len(marker_lines) == 1
            got = np.column_stack([marker_lines[0].get_xdata(), marker_lines[0].get_ydata()])
            np.testing.assert_array_equal(got, want)
            assert ax.get_xlabel() == "x (m)" and ax.get_aspect() == 1.0
            labels = {t.get_text() for t in ax.texts}
            assert set(pins) | {"G", "L3"} <= labels  # joint names, the toe and the distance driver
    titles = [ax.get_title() for ax in fig.axes]
    assert "L3 = 0.0952 m (min)" in titles[0] and "L3 = 0.165 m (max)" in titles[1], titles


def test_mechanism_overlays_instants_light_to_dark(horse):
    fig, _ = kinds.build("mechanism", horse, instants=5)
    ax = fig.axes[0]
    bars = sum(1 for b in horse.geometry.bodies if b.kind == "bar")
    triangles = sum(1 for b in horse.geometry.bodies if b.kind == "triangle")
    poses = {}
    for ln in ax.get_lines():
        if ln.get_marker() in ("None", "", None) and len(ln.get_xdata()) in (2, 4) and ln.get_linestyle() == "-":
            color = ln.get_color()
            poses.setdefault(color if isinstance(color, str) else tuple(color), []).append(ln)
    per_pose = [len(v) for v in poses.values() if len(v) == bars + triangles]
    assert len(per_pose) == 5, {k: len(v) for k, v in poses.items()}
    lightness = [sum(c[:3]) for c, v in poses.items() if len(v) == bars + triangles]
    assert lightness == sorted(lightness, reverse=True)  # drawn light first, dark last
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "end-effector path (G)" in legend and any("ground of the gait rule" in s for s in legend)


def test_trajectory_marks_lowest_point_and_depth_from_the_metrics(horse, files):
    fig, _ = kinds.build("trajectory", horse)
    ax = fig.axes[0]
    runs = summary(files["horse"])["runs"]
    paths = [ln for ln in ax.get_lines() if ln.get_label().startswith("L3 = ")]
    assert len(paths) == 2
    lows = [ln for ln in ax.get_lines() if ln.get_marker() == "v" and len(ln.get_xdata()) == 1]
    assert len(lows) == 2
    for path, low, r in zip(paths, lows, runs, strict=True):
        m = r["metrics"]
        y_min = m["stance_threshold"] - m["ground_tolerance"]
        assert float(np.min(path.get_ydata())) == pytest.approx(y_min, abs=1e-15)
        assert float(low.get_ydata()[0]) == pytest.approx(y_min, abs=1e-15)
        assert f"step {m['step_height']:.3f} m, duty {m['duty_factor']:.3f}" in path.get_label()
    depths = {t.get_text() for t in ax.texts}
    assert {f"{r['metrics']['depth_below_pivot']:.3f} m" for r in runs} <= depths
    assert ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)"


def test_kinematics_shows_stored_speed_over_one_cycle_with_stance_shaded(horse, files):
    fig, _ = kinds.build("kinematics", horse)
    ax_v, ax_a = fig.axes
    assert ax_v.get_ylabel() == "speed |v| of G (m/s)" and ax_a.get_ylabel() == "acceleration |a| of G (m/s²)"
    assert ax_a.get_xlabel() == "time t (s)"
    assert len(data_lines(ax_v)) == len(data_lines(ax_a)) == 2
    with ResultsFile(files["horse"]) as rf:
        name = rf.run_names[0]
        t = rf.dataset(name, "time")
        v = rf.dataset(name, "points/G/velocity")
    line = data_lines(ax_v)[0]
    x = np.asarray(line.get_xdata())
    assert x[-1] == t[-1] and x[-1] - x[0] == pytest.approx(np.pi, abs=0.011)  # one crank cycle
    np.testing.assert_array_equal(line.get_ydata(), np.hypot(*v[t >= x[0]].T))
    stance = [iv for r in summary(files["horse"])["runs"] for iv in r["metrics"]["stance"]]
    assert any(td > lo for td, lo in stance), stance  # the fixture has a stance across the window edge
    want = []
    for td, lo in stance:  # a wrapping interval is shaded at both ends of the window [t_end - T, t_end]
        want += [(td, lo)] if td < lo else [(td, x[-1]), (x[-1] - np.pi, lo)]
    spans = sorted((p.get_x(), p.get_x() + p.get_width()) for p in ax_v.patches if p.get_height() == 1)
    np.testing.assert_allclose(spans, sorted(want), rtol=0, atol=1e-12)


def test_torque_has_effort_and_power_of_every_driver(horse):
    fig, _ = kinds.build("torque", horse)
    assert len(fig.axes) == 4
    ylabels = [ax.get_ylabel() for ax in fig.axes]
    assert ylabels == ["crank torque (N m)", "crank power (W)", "L3 force (N)", "L3 power (W)"]
    for ax in fig.axes:
        assert len(data_lines(ax)) == 2  # a line per run
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend[:2] == ["L3 = 0.0952 m (min)", "L3 = 0.165 m (max)"]
    assert any("stance" in s for s in legend)
    # L3 is held still: its power is round-off, shown flat on the crank power's scale
    assert fig.axes[3].get_ylim()[1] == pytest.approx(0.05 * max(abs(y) for ln in data_lines(fig.axes[1])
                                                                for y in ln.get_ydata()))


def test_loops_plot_each_declared_loop_with_range_ends(horse, files):
    fig, _ = kinds.build("loops", horse)
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert [ax.get_title().split(":")[0] for ax in visible] == [
        "three_bar", "parallelogram_1", "five_bar", "parallelogram_2", "foot"]
    three = visible[0]
    assert three.get_xlabel() == "input α = O1→A (deg)" and three.get_ylabel() == "output β = O2→B (deg)"
    curves = data_lines(three)
    assert len(curves) == 2
    with ResultsFile(files["horse"]) as rf:
        for line, name in zip(curves, rf.run_names, strict=True):
            t = rf.dataset(name, "time")
            b = rf.dataset(name, "points/B/position")[t >= t[-1] - np.pi - 1e-9]
            o2 = rf.dataset(name, "points/O2/position")[0]
            beta = np.degrees(np.arctan2(b[:, 1] - o2[1], b[:, 0] - o2[0]))  # independent of angle_series
            assert np.nanmax(line.get_ydata()) == pytest.approx(beta.max(), abs=1e-9)
            assert np.nanmin(line.get_ydata()) == pytest.approx(beta.min(), abs=1e-9)
    highs = [ln for ln in three.get_lines() if ln.get_marker() == "^" and len(ln.get_xdata()) == 1]
    lows = [ln for ln in three.get_lines() if ln.get_marker() == "o" and len(ln.get_xdata()) == 1]
    assert len(highs) == len(lows) == 2
    for line, hi, lo in zip(curves, highs, lows, strict=True):
        assert hi.get_ydata()[0] == np.nanmax(line.get_ydata()) and lo.get_ydata()[0] == np.nanmin(line.get_ydata())
    x = np.asarray(curves[0].get_xdata())
    assert np.nanmin(x) >= 0 and np.nanmax(x) < 360 and np.isnan(x).sum() <= 2  # the crank wraps at 360


def test_metrics_against_the_swept_parameter_are_the_summary_numbers(horse, files):
    fig, _ = kinds.build("metrics", horse)
    runs = summary(files["horse"])["runs"]
    l3 = [r["parameters"]["L3"] for r in runs]
    panels = {ax.get_ylabel(): ax for ax in fig.axes}
    assert set(panels) == {"duty factor (–)", "step height (m)", "depth below O2 (m)", "speed (m/s)"}
    for label, key in (("duty factor (–)", "duty_factor"), ("step height (m)", "step_height"),
                       ("depth below O2 (m)", "depth_below_pivot")):
        (line,) = panels[label].get_lines()
        assert list(line.get_xdata()) == l3
        assert list(line.get_ydata()) == [r["metrics"][key] for r in runs]
    assert fig.axes[-1].get_xlabel() == "L3 (m)"
    levels = {t.get_text() for t in panels["duty factor (–)"].texts}
    assert levels == {"min", "max"}
    speeds = panels["speed (m/s)"].get_lines()
    assert [list(s.get_ydata()) for s in speeds[:2]] == [[r["metrics"]["foot_speed_max"] for r in runs],
                                                         [r["metrics"]["foot_speed_min"] for r in runs]]


def test_a_slider_path_has_no_ground_and_no_stance_shading(files):
    with ResultsFile(files["slider"]) as rf:
        data = FigureData(rf, GroundRule())
        metrics = data.runs[0].metrics
        assert "duty_factor" not in metrics and "stance" not in metrics  # the slider is no foot
        assert metrics["stroke"] == pytest.approx(0.2, abs=1e-6)
        fig, _ = kinds.build("kinematics", data)
        assert all(len(ax.patches) == 0 for ax in fig.axes)
        fig, _ = kinds.build("mechanism", data)
        legend = [t.get_text() for t in fig.legends[0].get_texts()]
        assert not any("ground" in s for s in legend)


# -------------------------------------------------------------------------------------- animate
def test_animate_writes_the_frames_asked_for(files, tmp_path):
    out = tmp_path / "leg.gif"
    res = invoke("animate", files["horse"], "-o", out, "--run", "L3=max", "--frames", "12", "--fps", "10", "--json")
    info = json.loads(res.stdout)
    assert info == {"file": str(out), "run": "0001_L3=max", "frames": 12, "fps": 10.0, "bytes": out.stat().st_size}
    gif = Image.open(out)
    assert gif.format == "GIF" and gif.n_frames == 12 and gif.size == (448, gif.size[1])
    assert gif.info["duration"] == 100 and gif.info.get("loop") == 0
    first = np.asarray(gif.convert("RGB"))
    gif.seek(6)
    assert not np.array_equal(first, np.asarray(gif.convert("RGB")))  # the linkage moves
    assert [p.name for p in tmp_path.iterdir()] == ["leg.gif"]


def test_animate_default_is_one_cycle_well_under_5_mb(files, tmp_path):
    out = tmp_path / "leg.gif"
    invoke("animate", files["horse"], "-o", out)
    gif = Image.open(out)
    assert gif.n_frames == 60 and gif.info["duration"] == 50
    assert out.stat().st_size < 2 * 1024 * 1024


def test_animate_refuses_other_formats_and_overwrites(files, tmp_path):
    invoke("animate", files["jansen"], "-o", tmp_path / "a.mp4", code=ExitCode.USAGE)
    (tmp_path / "a.gif").write_bytes(b"old")
    invoke("animate", files["jansen"], "-o", tmp_path / "a.gif", "--frames", "3", code=ExitCode.OUTPUT_EXISTS)
    assert (tmp_path / "a.gif").read_bytes() == b"old"


def test_shipped_mechanisms_are_drawn_from_their_yaml():
    from horseleg_cli.figures.data import Geometry
    from horseleg_cli.spec.load import load_spec

    for path in sorted(MECH.glob("*.yaml")):
        spec = load_spec(path).spec
        g = Geometry.from_spec(spec)
        assert set(g.pivots) <= set(spec.ground), path.name
        assert {p for b in g.bodies for p in b.points} <= set(g.points), path.name


def test_the_ground_rule_options_reach_the_figures(files):
    """A looser rule gives more stance: the shaded time grows (the same rule `summary` applies)."""
    shaded = {}
    for tol in ("2%", "5mm"):
        with ResultsFile(files["horse"]) as rf:
            fig, _ = kinds.build("kinematics", FigureData(rf, GroundRule.parse(tol), ["0"]))
            shaded[tol] = sum(p.get_width() for p in fig.axes[0].patches)
    want = json.loads(invoke("summary", files["horse"], "--ground-tolerance", "5mm", "--json").stdout)
    duty = want["runs"][0]["metrics"]["duty_factor"]
    assert shaded["5mm"] > shaded["2%"] > 0
    assert shaded["5mm"] == pytest.approx(duty * np.pi, rel=1e-9)


def test_the_command_module_lists_the_same_kinds():
    from horseleg_cli.cli.commands.plot import KIND_NAMES

    assert KIND_NAMES == kinds.KINDS == KINDS


# ------------------------------------------------------------------ any run, any quantity
def test_series_draws_any_dataset_against_any_other_with_dots_or_slashes(files, tmp_path):
    with ResultsFile(files["horse"]) as rf:
        data = FigureData(rf, GroundRule())
        fig, _ = kinds.build("series", data, y=["joints.B.angle", "points/G/position/y"], x="drivers.crank.value")
        run = data.runs[0]
        w = run.window
        angle, toe = (data_lines(ax) for ax in fig.axes[:2])
        np.testing.assert_array_equal(angle[0].get_xdata(), np.degrees(run.fetch("drivers/crank/value")[w]))
        np.testing.assert_array_equal(angle[0].get_ydata(), np.degrees(run.fetch("joints/B/angle")[w][:, 0]))
        np.testing.assert_array_equal(toe[0].get_ydata(), run.fetch("points/G/position")[w][:, 1])
        assert len(angle) == len(toe) == 2  # a line per run
        assert fig.axes[0].get_ylabel() == "joints.B.angle (deg)" and fig.axes[1].get_xlabel() == \
            "drivers.crank.value (deg)"
    out = tmp_path / "s.png"
    invoke("plot", files["horse"], "--kind", "series", "--y", "loops.three_bar.transmission_angle", "--x", "angle",
           "-o", out)
    assert out.read_bytes().startswith(PNG)


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--kind", "series"], "needs at least one --y"),
        (["--kind", "series", "--y", "joints.Bx.angle"], "did you mean joints.B.angle"),
        (["--kind", "series", "--y", "points.G.position.z"], "unknown component 'z' (allowed: x, y"),
        (["--kind", "series", "--y", "time", "--x", "points.G.position"], "2 columns; name one"),
        (["--kind", "trajectory", "--x", "angle"], "--x applies to the figures against time"),
        (["--kind", "trajectory", "--y", "time"], "--y belongs to --kind series"),
        (["--kind", "kinematics", "--x", "crank"], "against time or angle"),
    ],
)
def test_a_quantity_or_axis_a_figure_cannot_draw_is_a_usage_error(files, tmp_path, args, words):
    res = invoke("plot", files["horse"], *args, "-o", tmp_path / "x.png", code=2)
    assert words in " ".join(res.stderr.split()), res.stderr
    assert not (tmp_path / "x.png").exists()


def test_against_the_crank_angle_the_stance_is_shaded_where_the_angle_was(files):
    with ResultsFile(files["horse"]) as rf:
        data = FigureData(rf, GroundRule(), ["0"])
        run = data.runs[0]
        fig, _ = kinds.build("kinematics", data, x="angle")
        x = data_lines(fig.axes[0])[0].get_xdata()
        theta = np.degrees(run.fetch("drivers/crank/value")[run.window])
        np.testing.assert_allclose(x, theta - 360.0 * np.floor(theta[0] / 360.0), rtol=0, atol=1e-9)
        step = np.degrees(2.0 * 0.01)  # 2 rad/s, dt 0.01
        assert 0 <= x[0] < 360 and abs(x[-1] - x[0] - 360) <= step  # one turn, to a step
        assert fig.axes[-1].get_xlabel() == "crank angle θ of crank (deg)"
        shaded = sum(p.get_width() for p in fig.axes[0].patches)
        assert shaded == pytest.approx(run.metrics["duty_factor"] * 360.0, rel=1e-3)  # at 2 rad/s, time is angle


def test_energy_and_coordinates_of_a_dynamic_run_without_a_crank(tmp_path):
    out = tmp_path / "p.h5"
    invoke("simulate", ROOT / "tests" / "data" / "double_pendulum.yaml", "--t-end", "1", "--dt", "0.01", "-o", out)
    listed = json.loads(invoke("plot", out, "-o", tmp_path / "figs", "--json").stdout)
    assert {f["kind"] for f in listed["files"]} >= {"mechanism", "energy", "coordinates"}
    with ResultsFile(out) as rf:
        data = FigureData(rf, GroundRule())
        run = data.runs[0]
        fig, _ = kinds.build("energy", data)
        total, kinetic, potential = data_lines(fig.axes[0])[:3]
        np.testing.assert_allclose(total.get_ydata(), run.fetch("energy/kinetic") + run.fetch("energy/potential"))
        assert abs(data_lines(fig.axes[1])[0].get_ydata()).max() < 1e-3  # rk4: energy kept
        fig, note = kinds.build("coordinates", data)
        assert note == "" and [ln.get_label() for ln in data_lines(fig.axes[0])] == ["upper", "lower"]
        phi = np.degrees(run.fetch("bodies/lower/q")[:, 2])
        np.testing.assert_allclose(data_lines(fig.axes[2])[1].get_ydata(), phi)
        for kind in ("mechanism", "energy", "coordinates"):
            fig, _ = kinds.build(kind, data)
            title = fig.get_suptitle()
            assert "crank cycle" not in title.replace("no crank cycle", ""), (kind, title)
            assert "no rotational driver" in title, (kind, title)
        with pytest.raises(Exception, match="no rotational driver, so no crank angle"):
            kinds.build("energy", data, x="angle")


def test_an_end_effector_that_is_no_foot_gets_no_gait_dressing(tmp_path):
    out = tmp_path / "f.h5"
    invoke("sweep", MECH / "fourbar_crank_rocker.yaml", "--set", "bodies.crank.length=0.08,0.1", *ONE_PERIOD,
           "-o", out)
    with ResultsFile(out) as rf:
        data = FigureData(rf, GroundRule())
        assert not data.foot
        fig, _ = kinds.build("trajectory", data)
        legend = " ".join(t.get_text() for t in fig.legends[0].get_texts())
        assert not re.search(r"\bstance\b|lowest point|duty", legend), legend
        assert "stroke" in legend and "straightest 25 % of the cycle" in legend
        fig, _ = kinds.build("mechanism", data)
        assert not any("ground of the gait rule" in t.get_text() for t in fig.legends[0].get_texts())
        fig, _ = kinds.build("kinematics", data)
        assert all(len(ax.patches) == 0 for ax in fig.axes)  # no stance shading
        fig, _ = kinds.build("metrics", data)
        panels = {ax.get_ylabel() for ax in fig.axes}
        assert panels == {"stroke (m)", "path length (m)", "straightness (m)", "time ratio (–)"}
        assert "no foot" in fig.get_suptitle()
