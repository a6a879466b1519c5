"""Regenerate the gallery docs/figures/ from the shipped mechanisms (`make figures`). Nobody draws
these by hand.

    .venv/bin/python tools/make_figures.py [--only NAME ...] [--output docs/figures]

For every entry of GALLERY it runs exactly what a user would, through the `horseleg` executable of
this venv, in a scratch directory:

    horseleg sweep|simulate MECHANISM ... -o NAME.h5
    horseleg plot NAME.h5 --kind all -o docs/figures/NAME --force
    horseleg animate NAME.h5 --run RUN -o docs/figures/NAME/cycle.gif --force      (GIF entries only)
    horseleg view NAME.h5 -o docs/figures/NAME/view.html --force

then writes docs/figures/README.md: every figure under the commands that made it, and a link to the
interactive page (every run of the file: the horse models' three L3 levels). Another mechanism is
one more line in GALLERY.
"""

from __future__ import annotations

import argparse
import shlex
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
HORSELEG = Path(sys.executable).with_name("horseleg")
KINDS = ("mechanism", "trajectory", "kinematics", "torque", "loops", "metrics")

# name, mechanism file, the run command and its options (-o NAME.h5 is added), the run to animate or None
GALLERY: list[tuple[str, str, list[str], str | None]] = [
    ("horse_leg", "mechanisms/horse_leg.yaml", ["sweep", "--l3", "min,avg,max", "--analysis", "inverse"], "L3=avg"),
    ("horse_leg_gait", "mechanisms/horse_leg_gait.yaml", ["sweep", "--l3", "min,avg,max", "--analysis", "inverse"],
     "L3=avg"),
    ("theo_jansen", "mechanisms/theo_jansen.yaml", ["simulate", "--analysis", "inverse"], "0"),
    ("klann", "mechanisms/klann.yaml", ["simulate", "--analysis", "inverse"], None),
    ("fourbar_crank_rocker", "mechanisms/fourbar_crank_rocker.yaml", ["simulate", "--analysis", "inverse"], None),
    ("slider_crank", "mechanisms/slider_crank.yaml", ["simulate", "--analysis", "inverse"], None),
]


def horseleg(args: list[str], cwd: Path) -> str:
    res = subprocess.run([str(HORSELEG), *args], capture_output=True, text=True, cwd=cwd)
    if res.returncode != 0:
        raise SystemExit(f"horseleg {shlex.join(args)} failed ({res.returncode}):\n{res.stderr}")
    return res.stdout


def commands(name: str, mechanism: str, run: list[str], gif_run: str | None, folder: str) -> list[list[str]]:
    """The commands behind one entry, with paths as a user types them from the repository root."""
    cmds = [[run[0], mechanism, *run[1:], "-o", f"{name}.h5"],
            ["plot", f"{name}.h5", "--kind", "all", "-o", folder, "--force"]]
    if gif_run is not None:
        cmds.append(["animate", f"{name}.h5", "--run", gif_run, "-o", f"{folder}/cycle.gif", "--force"])
    cmds.append(["view", f"{name}.h5", "-o", f"{folder}/view.html", "--force"])
    return cmds


def absolute(cmd: list[str], scratch: Path) -> list[str]:
    """The same command run from a scratch directory: repository paths made absolute."""
    out = []
    for a in cmd:
        if a.startswith(("mechanisms/", "docs/")):
            out.append(str(ROOT / a))
        elif a.endswith(".h5"):
            out.append(str(scratch / a))
        else:
            out.append(a)
    return out


def make(entry, output: Path, scratch: Path) -> list[str]:
    name, mechanism, run, gif_run = entry
    folder = output / name
    rel = folder.relative_to(ROOT).as_posix() if folder.is_relative_to(ROOT) else str(folder)
    if folder.exists():
        shutil.rmtree(folder)  # no stale figure of a kind that no longer applies
    folder.parent.mkdir(parents=True, exist_ok=True)
    cmds = commands(name, mechanism, run, gif_run, rel)
    for cmd in cmds:
        horseleg(absolute(cmd, scratch), scratch)
        print("horseleg", shlex.join(cmd), flush=True)
    lines = [f"## {name}", "", "```sh", *(f"horseleg {shlex.join(c)}" for c in cmds), "```", ""]
    for kind in KINDS:
        if (folder / f"{kind}.png").exists():
            lines += [f"![{name} {kind}]({name}/{kind}.png)", ""]
    if (folder / "cycle.gif").exists():
        lines += [f"![{name}, one crank cycle]({name}/cycle.gif)", ""]
    if (folder / "view.html").exists():
        size = (folder / "view.html").stat().st_size / 1024
        sliders = "the time slider and the run slider (L3)" if run[0] == "sweep" else "the time slider"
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
