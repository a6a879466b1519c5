"""Regenerate the gallery docs/figures/ from the shipped mechanisms (`make figures`). Nobody draws
these by hand.

    .venv/bin/python tools/make_figures.py [--only NAME ...] [--output docs/figures]

Every entry of GALLERY is made through the Python API (`import horseleg_cli as hl`), the calls
that the commands under its section in docs/figures/README.md make:

    hl.sweep | hl.simulate (MECHANISM, ..., output=NAME.h5)    horseleg sweep|simulate MECHANISM ... -o NAME.h5
    hl.plot(NAME.h5, "all", docs/figures/NAME)                  horseleg plot NAME.h5 --kind all -o docs/figures/NAME
    hl.animate(NAME.h5, .../cycle.gif, run=RUN)                 horseleg animate NAME.h5 --run RUN -o .../cycle.gif
    hl.view(NAME.h5, .../view.html)                             horseleg view NAME.h5 -o .../view.html

(the results files in a scratch directory), then writes docs/figures/README.md: every figure under
the commands that made it, and a link to the interactive page (every run of the file: the horse
models' three L3 levels). Another mechanism is one more line in GALLERY.
"""

from __future__ import annotations

import argparse
import shlex
import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import horseleg_cli as hl  # noqa: E402

L3_LEVELS = {"drivers": {"L3": "min,avg,max"}, "analysis": "inverse"}
INVERSE = {"analysis": "inverse"}

# name, mechanism file, "simulate" or "sweep" and its keywords, the run to animate (None: no GIF)
GALLERY: list[tuple[str, str, str, dict, str | None]] = [
    ("horse_leg", "mechanisms/horse_leg.yaml", "sweep", L3_LEVELS, "L3=avg"),
    ("horse_leg_gait", "mechanisms/horse_leg_gait.yaml", "sweep", L3_LEVELS, "L3=avg"),
    ("theo_jansen", "mechanisms/theo_jansen.yaml", "simulate", INVERSE, "0"),
    ("klann", "mechanisms/klann.yaml", "simulate", INVERSE, None),
    ("fourbar_crank_rocker", "mechanisms/fourbar_crank_rocker.yaml", "simulate", INVERSE, None),
    ("slider_crank", "mechanisms/slider_crank.yaml", "simulate", INVERSE, None),
    ("hoekens_straight_line", "mechanisms/hoekens_straight_line.yaml", "simulate", INVERSE, "0"),
    ("quick_return_shaper", "mechanisms/quick_return_shaper.yaml", "simulate", INVERSE, "0"),
    ("peaucellier_lipkin", "mechanisms/peaucellier_lipkin.yaml", "simulate", INVERSE, "0"),
]


def flags(keywords: dict) -> list[str]:
    """The command line's options for the API keywords of a run."""
    out = []
    for key, value in keywords.items():
        if key == "drivers":
            for name, values in value.items():
                out += [f"--{name.lower()}", values] if name == "L3" else ["--driver", f"{name}={values}"]
        else:
            out += [f"--{key.replace('_', '-')}", str(value)]
    return out


def commands(name: str, mechanism: str, command: str, keywords: dict, gif_run: str | None,
             folder: str) -> list[list[str]]:
    """The commands behind one entry, with paths as a user types them from the repository root."""
    cmds = [[command, mechanism, *flags(keywords), "-o", f"{name}.h5"],
            ["plot", f"{name}.h5", "--kind", "all", "-o", folder, "--force"]]
    if gif_run is not None:
        cmds.append(["animate", f"{name}.h5", "--run", gif_run, "-o", f"{folder}/cycle.gif", "--force"])
    cmds.append(["view", f"{name}.h5", "-o", f"{folder}/view.html", "--force"])
    return cmds


def run_entry(mechanism: str, command: str, keywords: dict, gif_run: str | None, results: Path,
              folder: Path) -> list[str]:
    """The entry's API calls: its run or sweep into `results`, then its figures into `folder`.
    Returns the kinds drawn, in the order `plot` drew them."""
    run = hl.sweep if command == "sweep" else hl.simulate
    run(ROOT / mechanism, **keywords, output=results, force=True)
    kinds = [f["kind"] for f in hl.plot(results, "all", folder, force=True)["files"]]
    if gif_run is not None:
        hl.animate(results, folder / "cycle.gif", run=gif_run, force=True)
    hl.view(results, folder / "view.html", force=True)
    return kinds


def make(entry, output: Path, scratch: Path) -> list[str]:
    name, mechanism, command, keywords, gif_run = entry
    folder = output / name
    rel = folder.relative_to(ROOT).as_posix() if folder.is_relative_to(ROOT) else str(folder)
    if folder.exists():
        shutil.rmtree(folder)  # no stale figure of a kind that no longer applies
    folder.parent.mkdir(parents=True, exist_ok=True)
    cmds = commands(name, mechanism, command, keywords, gif_run, rel)
    kinds = run_entry(mechanism, command, keywords, gif_run, scratch / f"{name}.h5", folder)
    for cmd in cmds:
        print("horseleg", shlex.join(cmd), flush=True)
    lines = [f"## {name}", "", "```sh", *(f"horseleg {shlex.join(c)}" for c in cmds), "```", ""]
    for kind in kinds:
        lines += [f"![{name} {kind}]({name}/{kind}.png)", ""]
    if (folder / "cycle.gif").exists():
        lines += [f"![{name}, one crank cycle]({name}/cycle.gif)", ""]
    if (folder / "view.html").exists():
        size = (folder / "view.html").stat().st_size / 1024
        sliders = "the time slider and the run slider (L3)" if command == "sweep" else "the time slider"
        lines += [f"Interactive: [{name}/view.html]({name}/view.html) ({size:.0f} kB, one file that works offline; "
                  f"open it in a browser, drag {sliders}, hover a point for its name and coordinates)", ""]
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--only", nargs="*", help="names of GALLERY entries (default: all)")
    ap.add_argument("--output", default="docs/figures")
    args = ap.parse_args()
    output = (ROOT / args.output).resolve()
    entries = [e for e in GALLERY if not args.only or e[0] in args.only]
    lines = [
        "# Gallery",
        "",
        "Generated by `tools/make_figures.py` (`make figures`) from the shipped mechanisms; do not edit by hand.",
        "Each section lists the commands (run from the repository root) that made its figures.",
        "",
    ]
    with tempfile.TemporaryDirectory() as tmp:
        for entry in entries:
            lines += make(entry, output, Path(tmp))
    if not args.only:
        (output / "README.md").write_text("\n".join(lines))
        print(f"wrote {output / 'README.md'}")


if __name__ == "__main__":
    main()
