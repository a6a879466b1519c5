"""Figures and animations drawn from a results file, with matplotlib (Agg, headless).

Nothing here recomputes physics: every position, speed and effort is a dataset of the file, the
linkage's shape (which points each body carries, which are pins and ground pivots) comes from the
mechanism YAML stored in the file, and the metrics and stance intervals come from
`analysis.metrics.run_metrics` under the file's ground rule.

Modules, one concept each:

- `data`: what a figure reads (runs, their labels, the linkage's geometry, windows, stance);
- `style`: colours, labels, axes and saving;
- `mechanism`: the linkage drawn at an instant, and the stroboscopic `mechanism` figure;
- `paths`: the end-effector paths (`trajectory`, the paper's Fig. 6a and 2c);
- `timeseries`: `kinematics` (Fig. 6b, 6c) and `torque` (Fig. 6d) against time, stance shaded;
- `loops`: each loop's output angle against its input angle (Fig. 4);
- `metrics`: the gait metrics against the swept parameter (Fig. 5);
- `animation`: one crank cycle as a GIF (Pillow, no ffmpeg);
- `view`: one self-contained interactive HTML page (plain JavaScript and SVG, no matplotlib);
- `kinds`: the list of kinds, which apply to a file, and drawing one to a file.

matplotlib is imported only by these modules, and these only by the commands that draw; this
package's own names (the kinds, the formats) load nothing, so the command line lists them in its help.
"""

KINDS = ("mechanism", "trajectory", "kinematics", "torque", "loops", "metrics")
FORMATS = ("png", "svg", "pdf")
