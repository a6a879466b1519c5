"""`horseleg view`: the interactive page of a results file, opened in a real headless Chromium.

The page must draw the linkage from the file's positions at one equal scale, move it with the time
slider and play/pause, change the path with the run slider, show a point's name and coordinates on
hover, load with the network off without trying a request, and show hostile names as text.

The browser tests need Playwright (the `test` extra) and a Chromium (Debian's `chromium` package,
or HORSELEG_BROWSER=/path/to/chrome). Without one they skip, unless HORSELEG_REQUIRE_BROWSER=1
(set by `.ci/run`), which makes a missing browser a failure.
"""

from __future__ import annotations

import io
import json
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image
from results_fixtures import MECH, ONE_PERIOD, invoke

from horseleg_cli.analysis.gait import GroundRule
from horseleg_cli.figures import view
from horseleg_cli.figures.data import FigureData
from horseleg_cli.io.results import ResultsFile

CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]
VIEWPORT = {"width": 1366, "height": 768}  # a laptop screen
GALLERY = sorted((Path(__file__).resolve().parents[1] / "docs" / "figures").glob("*/view.html"))
HOSTILE = '</script><script>window.__pwned = 1</script><img src=x onerror="window.__pwned = 2">'


# ---------------------------------------------------------------------------------- the browser
def _chromium() -> str | None:
    given = os.environ.get("HORSELEG_BROWSER")
    if given:
        return given
    for name in ("chromium", "chromium-browser", "google-chrome"):
        found = shutil.which(name)
        if found:
            return found
    return None


@pytest.fixture(scope="module")
def browser():
    required = os.environ.get("HORSELEG_REQUIRE_BROWSER") == "1"
    why = ""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        why = "Playwright is not installed (pip install -e '.[test]')"
    exe = _chromium()
    if not why and exe is None:
        why = "no Chromium found (apt-get install chromium, or set HORSELEG_BROWSER)"
    elif not why and not os.access(exe, os.X_OK):
        why = f"HORSELEG_BROWSER={exe} is not an executable file"
    if why:
        if required:
            pytest.fail(f"HORSELEG_REQUIRE_BROWSER=1 and {why}")
        pytest.skip(why)
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=exe, args=CHROMIUM_ARGS)
        yield b
        b.close()


class Opened:
    """A page in its own browser context, with every console message, page error and request."""

    def __init__(self, browser, path: Path, **context_options):
        self.context = browser.new_context(viewport=VIEWPORT, **context_options)
        self.problems: list[str] = []
        self.requests: list[str] = []
        self.page = self.context.new_page()
        self.page.on("console", lambda m: self.problems.append(f"console {m.type}: {m.text}")
                     if m.type in ("error", "warning") else None)
        self.page.on("pageerror", lambda e: self.problems.append(f"page error: {e}"))
        self.page.on("request", lambda r: self.requests.append(r.url))

    def load(self, path: Path):
        self.page.goto(path.resolve().as_uri())
        self.page.wait_for_selector("body[data-ready='1']", timeout=10_000)
        return self.page

    def close(self):
        self.context.close()


@pytest.fixture()
def opened(browser, page_file):
    o = Opened(browser, page_file)
    o.load(page_file)
    yield o
    o.close()


# -------------------------------------------------------------------------------------- the data
@pytest.fixture(scope="module")
def sweep(tmp_path_factory) -> Path:
    """The three-level L3 sweep at the default resolution (dt 1 ms: 3,142 samples per cycle)."""
    out = tmp_path_factory.mktemp("view") / "s.h5"
    invoke("sweep", MECH / "horse_leg.yaml", "--l3", "min,avg,max", "-o", out)
    return out


@pytest.fixture(scope="module")
def page_file(sweep) -> Path:
    out = sweep.with_name("view.html")
    with ResultsFile(sweep) as rf:
        view.write(FigureData(rf, GroundRule.parse("2%")), out)
    return out


@pytest.fixture(scope="module")
def truth(sweep):
    """What the file holds, read without the viewer: per run its label, the instants drawn, and
    every point's position and the time at those instants."""
    out = []
    with ResultsFile(sweep) as rf:
        data = FigureData(rf, GroundRule.parse("2%"))
        for r in data.runs:
            idx = r.instants(view.FRAMES)
            points = {p.split("/")[1]: rf.dataset(r.name, p)[idx] for p, *_ in rf.list_datasets(r.name)
                      if p.startswith("points/") and p.endswith("/position")}
            out.append({"label": r.label, "time": r.time[idx], "points": points,
                        "L3": rf.dataset(r.name, "drivers/L3/value")[idx]})
    return out


def set_slider(page, selector: str, value: int) -> None:
    page.eval_on_selector(selector, "(e, v) => { e.value = String(v); e.dispatchEvent(new Event('input')); }", value)


def centres(page, selector: str) -> dict[str, tuple[float, float]]:
    return {k: tuple(v) for k, v in page.eval_on_selector_all(
        selector, "es => Object.fromEntries(es.map(e => [e.dataset.point, [+e.getAttribute('cx'), "
                  "+e.getAttribute('cy')]]))").items()}


def instant(page) -> int:
    return int(page.eval_on_selector("#time", "e => e.value"))


# ------------------------------------------------------------------------------- without a browser
def test_the_page_holds_the_files_positions_rounded_at_most_360_instants_a_cycle(sweep, truth):
    with ResultsFile(sweep) as rf:
        doc = view.page_data(FigureData(rf, GroundRule.parse("2%")))
    assert [r["label"] for r in doc["runs"]] == [t["label"] for t in truth]
    assert [r["label"] for r in doc["runs"]] == ["L3 = 0.0952 m (min)", "L3 = 0.106 m (avg)", "L3 = 0.165 m (max)"]
    for r, t in zip(doc["runs"], truth, strict=True):
        assert len(r["time"]) == view.FRAMES  # 3,142 samples per cycle decimated
        assert np.ptp(t["time"]) == pytest.approx(np.pi * (1 - 1 / view.FRAMES), rel=1e-3)  # one cycle
        for p, xy in t["points"].items():
            got = np.array(r["points"][p]).reshape(-1, 2)
            assert np.max(np.abs(got - xy)) <= 5e-7 + 1e-12, p
            assert np.array_equal(got, np.round(got, 6))
        assert r["drivers"][1]["name"] == "L3" and np.ptp(r["drivers"][1]["values"]) < 1e-6  # L3 held
    with ResultsFile(sweep) as rf, pytest.raises(ValueError):
        view.page_data(FigureData(rf, GroundRule.parse("2%")), frames=1)


def test_the_page_is_one_small_file_that_references_nothing_outside(page_file):
    text = page_file.read_text(encoding="utf-8")
    assert page_file.stat().st_size < 1_000_000  # three runs of 3,142 samples a cycle; 5 MB was the bound
    assert not re.search(r"https?://|//[a-z0-9.-]+\.[a-z]{2,}/", text, re.I)
    assert not re.search(r"\b(src|href|action|srcset)\s*=", text, re.I)
    assert "@import" not in text and "innerHTML" not in text and "eval(" not in text
    assert set(re.findall(r"url\(([^)]*)\)", text)) == {"#hatch"}
    assert "default-src 'none'" in text  # and the policy forbids any request


def test_script_data_cannot_end_its_element():
    doc = {"name": "</script><!--<script>", "line": "\u2028"}
    text = view.page({"x": doc}).split('id="horseleg-data">', 1)[1]
    data, rest = text.split("</script>", 1)
    assert json.loads(data) == {"x": doc}
    assert "<!--" not in data and "<" not in data


def _without_data(text: str) -> str:
    return re.sub(r'(id="horseleg-data">).*?(</script>)', r"\1\2", text, count=1, flags=re.S)


def test_the_gallery_has_a_page_per_mechanism_made_by_this_template():
    shipped = sorted(p.stem for p in (Path(__file__).resolve().parents[1] / "mechanisms").glob("*.yaml"))
    assert [p.parent.name for p in GALLERY] == shipped
    assert sum(p.stat().st_size for p in GALLERY) < 3_000_000
    template = _without_data(view.page({}))
    for p in GALLERY:  # `make figures` was rerun after the template last changed
        assert _without_data(p.read_text(encoding="utf-8")) == template, p
    runs = {p.parent.name: len(json.loads(re.search(r'id="horseleg-data">(.*?)</script>', p.read_text(), re.S)
                                          .group(1))["runs"]) for p in GALLERY}
    assert runs == {name: 3 if name.startswith("horse_leg") else 1 for name in shipped}  # the horse legs' L3 levels


# ------------------------------------------------------------------------------ the command, the API
def test_view_writes_one_page_and_reports_it_as_one_json_document(sweep, tmp_path):
    import horseleg_cli as hl

    out = tmp_path / "leg.html"
    rep = json.loads(invoke("view", sweep, "-o", out, "--json").stdout)
    assert rep == {"file": str(out), "bytes": out.stat().st_size,
                   "runs": [{"name": "0000_L3=min", "label": "L3 = 0.0952 m (min)", "frames": 360},
                            {"name": "0001_L3=avg", "label": "L3 = 0.106 m (avg)", "frames": 360},
                            {"name": "0002_L3=max", "label": "L3 = 0.165 m (max)", "frames": 360}]}
    # the API writes the same page, byte for byte (nothing in it depends on when or where it was made)
    again = hl.view(sweep, tmp_path / "api.html")
    assert again["runs"] == rep["runs"] and (tmp_path / "api.html").read_bytes() == out.read_bytes()
    one = hl.view(sweep, tmp_path / "max.html", runs=["L3=max"], frames=90)
    assert one["runs"] == [{"name": "0002_L3=max", "label": "L3 = 0.165 m (max)", "frames": 90}]
    assert one["bytes"] < rep["bytes"] / 6


def test_view_never_overwrites_without_force_nor_replaces_its_input(sweep, tmp_path):
    out = tmp_path / "v.html"
    out.write_text("mine")
    res = invoke("view", sweep, "-o", out, code=7)
    assert "already exists; pass --force" in res.stderr and res.stdout == "" and out.read_text() == "mine"
    invoke("view", sweep, "-o", out, "--force")
    assert out.read_text().startswith("<!DOCTYPE html>")
    named = tmp_path / "results.html"  # a results file that happens to end in .html
    shutil.copy(sweep, named)
    before = named.read_bytes()
    res = invoke("view", named, "-o", named, "--force", code=3)
    assert "is the input file" in res.stderr and named.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.html", "v.html"]  # no temporary left


@pytest.mark.parametrize(
    ("args", "code", "words"),
    [
        (["-o", "{tmp}/v.png"], 2, "view writes an HTML page; give a name ending in .html"),
        (["-o", "{tmp}/v.html", "--frames", "1"], 2, "--frames"),
        (["-o", "{tmp}/v.html", "--run", "L3=huge"], 2, "--run L3=huge: no such run"),
        (["-o", "{tmp}/nowhere/v.html"], 3, "does not exist"),
    ],
)
def test_view_errors_are_one_screen_with_their_exit_code(sweep, tmp_path, args, code, words):
    res = invoke("view", sweep, *[a.format(tmp=tmp_path) for a in args], code=code)
    assert words in res.stderr and len(res.stderr.splitlines()) <= 4 and not list(tmp_path.iterdir())


def test_view_of_a_file_that_is_not_a_results_file_exits_8(tmp_path):
    bad = tmp_path / "x.h5"
    bad.write_bytes(b"\x89HDF\r\n\x1a\n" + b"\0" * 64)
    res = invoke("view", bad, "-o", tmp_path / "v.html", code=8)
    assert res.stderr.startswith("error:") and not (tmp_path / "v.html").exists()


# ---------------------------------------------------------------------------------- in the browser
def test_the_page_opens_without_console_or_page_errors(opened):
    assert opened.problems == []
    assert opened.page.title() == "horse_leg \u2013 horseleg view"
    assert opened.page.text_content("#title") == "horse_leg: L3 = 0.0952 m (min)"
    assert "mechanism file horse_leg.yaml" in opened.page.text_content("footer")


def test_the_linkage_is_drawn_as_the_mechanism_figure_draws_it(opened):
    page = opened.page
    doc = yaml.safe_load((MECH / "horse_leg.yaml").read_text())
    bodies = doc["bodies"]
    revolute = {j.get("point", n): j for n, j in doc["joints"].items() if j["type"] == "revolute"}
    pivots = {p for p, j in revolute.items() if "ground" in j["bodies"]}
    count = lambda sel: page.eval_on_selector_all(sel, "es => es.length")  # noqa: E731
    assert count("#linkage polyline.body") == sum(b["type"] == "bar" for b in bodies.values())
    assert count("#linkage polygon.body") == sum(b["type"] == "triangle" for b in bodies.values())
    assert set(centres(page, "circle.pin")) == set(revolute)
    assert set(page.eval_on_selector_all(".pivot", "es => es.map(e => e.dataset.point)")) == pivots == {"O1", "O2"}
    assert page.eval_on_selector_all("line.actuator", "es => es.length") == 1
    assert page.text_content(".actuator-label") == "L3"
    labels = page.eval_on_selector_all("text.point-label", "es => es.map(e => e.textContent)")
    assert sorted(labels) == sorted(doc["points"])
    assert count("line.ground-line") == 1 and count("#ee-path") == 1 and count("path.other-path") == 2
    shot = Image.open(io.BytesIO(page.screenshot())).convert("RGB")
    pixels = np.asarray(shot).reshape(-1, 3)
    assert len(np.unique(pixels.astype(np.int64) @ [65536, 256, 1])) > 50  # not blank: text, lines, fills
    dark_blue = np.all(np.abs(pixels.astype(int) - [8, 48, 107]) < 30, axis=1)
    orange = np.all(np.abs(pixels.astype(int) - [255, 127, 14]) < 40, axis=1)
    assert dark_blue.mean() > 0.005 and orange.mean() > 0.0005  # the bars and the path, in their colours


@pytest.mark.parametrize("frame", [0, 123, 359])
def test_pins_sit_at_the_files_positions_at_one_equal_scale(opened, truth, frame):
    page = opened.page
    set_slider(page, "#time", frame)
    drawn = centres(page, "circle.pin")
    names = sorted(drawn)
    xy = np.array([truth[0]["points"][p][frame] for p in names])
    px = np.array([drawn[p] for p in names])
    # one scale for both axes (y up on screen): px_x = k x + a, px_y = -k y + b
    A = np.zeros((2 * len(names), 3))
    A[0::2, 0], A[0::2, 1] = xy[:, 0], 1
    A[1::2, 0], A[1::2, 2] = -xy[:, 1], 1
    coef, *_ = np.linalg.lstsq(A, px.ravel(), rcond=None)
    assert np.max(np.abs(A @ coef - px.ravel())) < 0.05  # px: SVG coordinates keep 1e-6 m
    assert coef[0] > 500  # a ~0.4 m linkage fills most of a laptop screen's height
    assert page.text_content("#time-text").startswith(f"t = {truth[0]['time'][frame]:.3f} s")


def test_every_run_and_instant_stays_inside_one_fixed_view(opened):
    page = opened.page
    outside = page.evaluate("""() => {
        const svg = document.getElementById('view'), box0 = svg.getAttribute('viewBox');
        const frame = document.querySelector('#axes rect').getBBox();
        const run = document.getElementById('run'), time = document.getElementById('time');
        const bad = [];
        for (let j = 0; j <= +run.max; j++) {
            run.value = String(j); run.dispatchEvent(new Event('input'));
            for (let i = 0; i <= +time.max; i++) {
                time.value = String(i); time.dispatchEvent(new Event('input'));
                for (const g of ['linkage', 'paths']) {
                    const b = document.getElementById(g).getBBox();
                    if (b.x < frame.x || b.y < frame.y || b.x + b.width > frame.x + frame.width
                        || b.y + b.height > frame.y + frame.height) bad.push([j, i, g]);
                }
            }
            if (svg.getAttribute('viewBox') !== box0) bad.push([j, 'viewBox']);
        }
        return bad;
    }""")
    assert outside == []


def test_the_run_slider_changes_the_path(opened, truth):
    page = opened.page
    before = page.get_attribute("#ee-path", "d")
    page.focus("#run")
    page.keyboard.press("End")  # the slider's own keys: to the last run
    assert page.text_content("#run-label") == f"{truth[2]['label']} (3 of 3)"
    after = page.get_attribute("#ee-path", "d")
    assert after != before
    assert page.eval_on_selector_all("path.other-path", "es => es.map(e => e.dataset.run)") == ["0", "1"]
    # the new path's first vertex is the toe at the first instant of the max run
    first = [float(v) for v in re.match(r"M([-\d.]+),([-\d.]+)", after).groups()]
    assert instant(page) == 0 and first == pytest.approx(centres(page, ".target")["G"], abs=0.01)
    assert page.text_content("#drivers").endswith(f"L3 = {truth[2]['L3'][0]:.6f} m")


def test_the_time_slider_moves_the_linkage_and_play_pause_works(opened):
    page = opened.page
    page.focus("#time")
    page.keyboard.press("Home")
    start = centres(page, "circle.pin")
    for _ in range(40):
        page.keyboard.press("ArrowRight")
    assert instant(page) == 40
    moved = centres(page, "circle.pin")
    assert moved["A"] != start["A"] and moved["O1"] == start["O1"]  # the crank pin turns, its axle stays
    page.click("#play")
    assert page.text_content("#play") == "Pause"
    page.wait_for_function("() => +document.getElementById('time').value > 60", timeout=5000)
    page.click("#play")
    assert page.text_content("#play") == "Play"
    held = instant(page)
    page.wait_for_timeout(400)  # at 1x a cycle is pi s: 400 ms would be ~46 instants
    assert instant(page) == held
    page.evaluate("() => document.activeElement.blur()")
    page.keyboard.press("Space")  # the page's own key, with the focus on no control
    page.wait_for_function(f"() => +document.getElementById('time').value !== {held}", timeout=5000)
    page.keyboard.press("Space")


def test_hovering_a_point_shows_its_name_and_coordinates(opened, truth):
    page = opened.page
    set_slider(page, "#time", 200)
    assert page.is_hidden("#tooltip")
    page.hover(".target[data-point='G']", force=True)
    page.wait_for_selector("#tooltip", state="visible")
    assert page.text_content("#tooltip-name") == "G"
    x, y = truth[0]["points"]["G"][200]
    fmt = lambda v: f"{v:.6f}".replace("-", "\u2212")  # noqa: E731
    assert page.text_content("#tooltip-xy") == f"x = {fmt(x)} m, y = {fmt(y)} m"
    page.mouse.move(2, 2)
    page.wait_for_selector("#tooltip", state="hidden")


def test_the_page_loads_with_the_network_off_and_tries_no_request(browser, page_file):
    o = Opened(browser, page_file, offline=True)
    tried: list[str] = []

    def refuse(route):
        url = route.request.url
        if url.startswith(("file:", "data:")):
            route.continue_()
        else:
            tried.append(url)
            route.abort()

    o.context.route("**/*", refuse)
    try:
        page = o.load(page_file)
        page.wait_for_timeout(300)
        assert tried == [] and o.problems == []
        assert o.requests == [page_file.resolve().as_uri()]  # the page itself, nothing else
        assert page.eval_on_selector_all("circle.pin", "es => es.length") > 10
    finally:
        o.close()


def test_hostile_names_are_shown_as_text_and_never_run(browser, tmp_path):
    text = (MECH / "slider_crank.yaml").read_text()
    text = re.sub(r"^name: .*$", f"name: {json.dumps(HOSTILE)}\ndescription: {json.dumps(HOSTILE)}", text, flags=re.M)
    mech = tmp_path / "<img src=x onerror=window.__pwned=3>.yaml"
    mech.write_text(text)
    results = tmp_path / "h.h5"
    invoke("simulate", mech, *ONE_PERIOD, "-o", results)
    with ResultsFile(results) as rf:
        doc = view.page_data(FigureData(rf, GroundRule.parse("2%")))
    # a point named like markup: the spec refuses such names, so the page data is renamed here
    doc = json.loads(json.dumps(doc).replace('"S"', json.dumps(HOSTILE)))
    page_file = tmp_path / "h.html"
    page_file.write_text(view.page(doc), encoding="utf-8")
    o = Opened(browser, page_file)
    try:
        page = o.load(page_file)
        assert page.evaluate("() => window.__pwned") is None
        assert page.eval_on_selector_all("img, iframe, object, embed", "es => es.length") == 0
        assert page.eval_on_selector_all("script", "es => es.length") == 2  # the data and the code
        assert page.text_content("#title") == HOSTILE and page.text_content("#subtitle") == HOSTILE
        assert "mechanism file <img src=x onerror=window.__pwned=3>.yaml" in page.text_content("footer")
        assert HOSTILE in page.eval_on_selector_all("text.point-label", "es => es.map(e => e.textContent)")
        page.hover(f".target[data-point={json.dumps(HOSTILE)}]", force=True)
        assert page.text_content("#tooltip-name") == HOSTILE
        assert page.evaluate("() => window.__pwned") is None and o.problems == []
    finally:
        o.close()


@pytest.mark.parametrize("path", GALLERY, ids=[p.parent.name for p in GALLERY])
def test_every_gallery_page_opens_cleanly_and_draws_its_linkage(browser, path):
    o = Opened(browser, path)
    try:
        page = o.load(path)
        assert page.eval_on_selector_all("#linkage .body", "es => es.length") >= 3
        assert page.eval_on_selector_all("#ee-path", "es => es.length") == 1
        set_slider(page, "#time", 100)
        assert o.problems == [] and o.requests == [path.as_uri()]
    finally:
        o.close()
