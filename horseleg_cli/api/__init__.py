"""The Python API, `import horseleg_cli as hl` (docs/api.md). Modules by concept:

- `mechanism`: `load`, `loads`, `Mechanism`, `validate`, `schema`;
- `results`: `Result` (one run), `open` (a results file), `summary`, `info`, `ground_rule`;
- `runs`: `simulate`, `sweep` (`Sweep`);
- `workflows`: `classify`, `classify_fourbar`, `check`, `fit` (`FitResult`);
- `figures`: `plot`, `animate`, `view`, `export`, `figure_data`.

The command line is a layer over these: each command parses its options, calls them and prints.
"""
