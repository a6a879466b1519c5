"""A targets file in Python: `load_targets`, `loads_targets` and `Targets`.

A `Targets` is a targets file (docs/targets.md), read and validated: what `check` evaluates and
`fit` minimises. Like a `Mechanism` it is immutable; `replace` (a top-level block) and
`map_targets` (each target) return variants, validated in their turn, so a study can check the
same targets under another stance rule, refit with other weights, or check a fit's targets on a
mechanism its `parameters` do not apply to (`targets_only`), without writing a file. `check`,
`run_check` and `fit` take one wherever they take the path of a targets file.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from os import PathLike
from pathlib import Path
from typing import Any

from horseleg_cli.errors import UsageError

# The blocks only `fit` reads (check validates them against the mechanism, so a fit's targets file
# names fields of the mechanism it fits).
FIT_BLOCKS = ("parameters", "constraints", "search", "stages")


class Targets:
    """A validated targets file: `data` (the document as plain data: `schema_version`, `run`,
    `targets`, ...), `file` (the name messages use), `path` (where it was read; None for a
    variant), `text` (the YAML: the file as written, or a variant's dump). Relative path
    references start at the directory of the file it was read from, variants included."""

    def __init__(self, data: dict[str, Any], text: str, path: Path | None, loaded):
        self._data = data
        self.text = text
        self.path = path
        self._loaded = loaded

    @property
    def file(self) -> str:
        return self._loaded.file

    @property
    def data(self) -> dict[str, Any]:
        """A copy of the document (change it freely; `Targets.replace` makes a variant of it)."""
        return copy.deepcopy(self._data)

    @property
    def targets(self) -> list[dict[str, Any]]:
        """A copy of each target as written (`name`, `metric` / `loop` / ..., `value`, `tolerance`, ...)."""
        return copy.deepcopy(self._data["targets"])

    @property
    def loaded(self):
        """The validated file as check and fit plan it (spec.targets.LoadedTargets)."""
        return self._loaded

    def replace(self, **blocks: Any) -> Targets:
        """A variant with these top-level blocks in place of the file's (`run={"dt": 0.001}`,
        `stages=[...]`); None leaves a block out. Raises SpecError when the variant is invalid."""
        data = self.data
        for key, value in blocks.items():
            if value is None:
                data.pop(key, None)
            else:
                data[key] = copy.deepcopy(value)
        return self._variant(data)

    def map_targets(self, change: Callable[[dict[str, Any]], dict[str, Any] | None]) -> Targets:
        """A variant whose targets are `change(target)` of each (a copy; None drops the target),
        e.g. `t.map_targets(lambda g: {**g, "weight": 2.0} if "loop" in g else g)`."""
        data = self.data
        data["targets"] = [new for new in (change(t) for t in data["targets"]) if new is not None]
        return self._variant(data)

    def targets_only(self) -> Targets:
        """The variant without fit's blocks (parameters, constraints, search, stages): the same
        targets, checkable on any mechanism that has the names they use."""
        return self.replace(**dict.fromkeys(FIT_BLOCKS))

    def save(self, path: str | PathLike, *, force: bool = False) -> Path:
        """Write `text` to `path` (an existing file needs `force`), whole or not at all."""
        from horseleg_cli.io.outputs import published

        inputs = [self.path] if self.path is not None else []
        with published(path, force, inputs=inputs) as tmp:
            tmp.write_text(self.text, encoding="utf-8", newline="")
        return Path(path)

    def _variant(self, data: dict[str, Any]) -> Targets:
        import dataclasses

        import yaml

        from horseleg_cli.spec.targets import parse_targets

        text = yaml.safe_dump(data, sort_keys=False, allow_unicode=True)
        name = self.file if self.file.endswith(" (changed)") else f"{self.file} (changed)"
        loaded = dataclasses.replace(parse_targets(text, name), base=self._loaded.base)
        return Targets(data, text, None, loaded)

    def __len__(self) -> int:
        return len(self._data["targets"])

    def __repr__(self) -> str:
        return f"Targets({self.file!r}, {len(self)} targets)"


def load_targets(path: str | PathLike) -> Targets:
    """Read and validate a targets file. Raises InputFileError (unreadable) or SpecError (invalid,
    with file:line:column)."""
    from horseleg_cli.spec.load import read_text
    from horseleg_cli.spec.source import load_yaml
    from horseleg_cli.spec.targets import parse_targets

    p = Path(path)
    text = read_text(p)
    loaded = parse_targets(text, str(path))  # SpecError with the file's lines
    data, _ = load_yaml(text, str(path))
    return Targets(data, text, p, loaded)


def loads_targets(text: str, *, file: str = "<text>") -> Targets:
    """A targets file from its YAML text; `file` names it in messages (relative references start at
    the current directory)."""
    import dataclasses

    from horseleg_cli.spec.source import load_yaml
    from horseleg_cli.spec.targets import parse_targets

    if not isinstance(text, str):
        raise UsageError(f"loads_targets takes the YAML text (str), got {type(text).__name__}")
    loaded = dataclasses.replace(parse_targets(text, file), base=Path("."))
    data, _ = load_yaml(text, file)
    return Targets(data, text, None, loaded)


def targets_source(targets: Targets | str | PathLike):
    """What check and fit plan with (spec.targets.LoadedTargets): a Targets', or a file's."""
    from horseleg_cli.spec.targets import load_targets as load_file

    if isinstance(targets, Targets):
        return targets.loaded
    if isinstance(targets, str | PathLike):
        return load_file(targets)
    raise UsageError(f"targets: expected a Targets or the path of a targets file, got {type(targets).__name__}")


def targets_path(targets: Targets | str | PathLike) -> str | PathLike | None:
    """The file a Targets (or path) was read from, which no output may replace; None for a variant."""
    return targets.path if isinstance(targets, Targets) else targets
