"""The HDF5 results file: the one module that knows its layout (users' description: docs/results-format.md).

Layout (``format = "horseleg-results"``, ``format_version = 1``)::

    /                       attrs: format, format_version, software_version, created, command, [extra]
    /input/mechanism        scalar UTF-8 string: the mechanism YAML verbatim; attr sha256 (hex, UTF-8 bytes)
    /runs/<NNNN_label>/     attrs: analysis, status, dt, t_end, driver values, overrides, integrator, ...
        time, bodies/<b>/q, points/<p>/position, drivers/<d>/effort, joints/<j>/reaction, energy/..., ...
    /sweep/                 attr columns (column order); one 1-D dataset per column

Conventions, all private to this module:

- Every dataset given a unit gets a ``unit`` string attribute; a unit of ``None`` means no attribute.
- Datasets with more than ``CHUNK_MIN_ROWS`` rows are chunked along axis 0 (time), at most
  ``CHUNK_ROWS`` rows per chunk, with the shuffle filter and gzip (deflate) level 1 by default.
  gzip rather than lzf because every HDF5 build (h5dump, MATLAB, netCDF, HDF5 C/Fortran) reads
  deflate, while lzf exists only where h5py is installed; a writer's ``compression`` ("gzip", "lzf",
  "none") chooses. Measured on a horse-leg inverse run (103 datasets, 8.1 MB raw): gzip-4 188 ms,
  gzip-1 162 ms, lzf 141 ms, none 49 ms, files 6.1, 6.1, 6.4 and 8.4 MB (simulation doubles have
  noisy mantissas, so deflate gains ~25 %; the level barely changes the size). Without shuffle
  gzip-1 is slower and larger (238 ms, 7.3 MB).
- A run can arrive packed (`pack_run`): written and compressed into an in-memory HDF5 file where it
  was computed (a sweep's worker), whose group the writer copies with H5Ocopy, chunks as they are
  (~9 ms a run instead of ~160 ms of compression in the writing process). The file is the same.
- A run can be streamed (`ResultsWriter.begin_run`): its datasets are then resizable along time
  (``maxshape`` None), chunked like the others, and filled by appends; its attributes come last.
- Attribute values: ``str``, ``int``, ``float``, ``bool``, numpy scalars and numeric numpy arrays are
  stored natively. ``None`` is *skipped* (the attribute is absent, and reads back as absent). ``dict``,
  ``list`` and ``tuple`` values are stored as JSON strings; their names are recorded in the hidden
  ``_json_attrs`` attribute, so that reading decodes them back to Python objects.
- A run's ``overrides`` dict is stored as the JSON attribute ``overrides`` and, in addition, one attribute
  ``override.<key>`` per entry (so ``h5dump``/``h5ls`` users see them without parsing JSON).
- Strings in datasets (e.g. the sweep table's ``run`` and ``status`` columns) are variable-length UTF-8;
  they read back as numpy ``str`` arrays.
- Run groups are named ``NNNN_<label>`` (at least four digits). Readers order them by the integer
  prefix, which equals plain sorted order below 10 000 runs.
- A writer works on ``.<name>.tmp-<pid>`` next to the target (the name part shortened when the whole
  would pass 255 bytes) and renames it on success; on any exception (``KeyboardInterrupt``
  included) the temporary file is deleted, and a writer first deletes the temporary files of the
  same target whose process is gone (a killed writer's). Without ``force`` the final step is a hard
  link, which refuses atomically if the target appeared in the meantime; with ``force`` only a
  regular file is ever replaced.
- HDF5 writes through `_GuardedFile`, which never lets HDF5 see a failed write (disk full): the
  first failure is remembered, the writer reports it after the step, removes its temporary file,
  and the previous target stays as it was.
- Strings are stored as valid UTF-8: the undecodable bytes of a file name appear as ``\\xNN``.
"""

from __future__ import annotations

import datetime as _dt
import functools
import hashlib
import io
import itertools
import json
import os
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from horseleg_cli.errors import InputFileError, OutputPathError, ResultsFileError, printable
from horseleg_cli.io.outputs import check_output, finish_file, free_temp_name, remove_stale_temporaries

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "COMPRESSIONS",
    "PackedDatasets",
    "RunRecord",
    "RunStream",
    "pack_run",
    "run_name",
    "stored_attrs",
    "ResultsWriter",
    "write_results",
    "ResultsFile",
]

FORMAT = "horseleg-results"
FORMAT_VERSION = 1

CHUNK_ROWS = 4096  # rows (samples along time) per chunk, at most
CHUNK_MIN_ROWS = 8  # datasets with at most this many rows are stored contiguous and uncompressed
COMPRESSIONS = ("gzip", "lzf", "none")  # the writers' `compression` choices; gzip is the default
GZIP_LEVEL = 1
# each dataset's chunk cache while writing: one partly filled chunk of a streamed run (a 4096 x 3
# chunk of doubles is 96 KiB). HDF5's default, 1 MiB, let a 10^6-sample streamed run's memory grow
# with its length (to 0.65 GB) through the file-object driver; with this it stays flat.
CHUNK_CACHE_BYTES = 256 * 1024

_JSON_ATTRS = "_json_attrs"  # hidden attribute: names of the attributes stored as JSON
_RESERVED_ROOT = ("format", "format_version")
_RUN_NAME_RE = re.compile(r"^\d{4,}(_|$)")


class _Deferred:
    """A module imported at its first use: h5py costs ~0.1 s at start-up, and the commands that
    never open a results file (`validate`, `--help`), or open it only at the end, should not wait
    for it. Stands in for the module name until then."""

    def __init__(self, name: str):
        self._name = name

    def __getattr__(self, attr: str):
        import importlib

        module = importlib.import_module(self._name)
        globals()[self._name] = module
        return getattr(module, attr)


h5py = _Deferred("h5py")


@functools.cache
def _str_dtype():
    return h5py.string_dtype("utf-8")


@dataclass
class RunRecord:
    """One run, as handed to `ResultsWriter.add_run`.

    ``datasets`` maps a path relative to the run group (``"time"``, ``"bodies/crank/q"``,
    ``"points/foot/position"``, ...) to ``(array, unit)``, the unit being a string or ``None``.
    ``attrs`` must hold at least ``analysis`` and ``status``.
    """

    name: str
    attrs: dict[str, Any] = field(default_factory=dict)
    datasets: Mapping[str, tuple[np.ndarray, str | None]] = field(default_factory=dict)
    image: bytes | None = None  # the run already written and compressed (`pack_run`), copied as it is


def run_name(index: int, label: str) -> str:
    """``run_name(0, "L3=min") == "0000_L3=min"``. '/' (an HDF5 path separator) becomes '_'."""
    if isinstance(index, bool) or not isinstance(index, int | np.integer) or index < 0:
        raise ValueError(f"run index must be a non-negative integer, not {index!r}")
    label = printable(str(label)).replace("/", "_").replace("\x00", "")
    return f"{int(index):04d}_{label}" if label else f"{int(index):04d}"


# --------------------------------------------------------------------------------------------------
# attribute and dataset encoding


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"cannot store {type(o).__name__} value {o!r} in a results attribute")


def _encode_attr(name: str, value: Any) -> tuple[Any, bool] | None:
    """(value to store, stored-as-JSON) or None to skip."""
    if value is None:
        return None
    if isinstance(value, bool | np.bool_):
        return np.bool_(value), False
    if isinstance(value, str | np.str_ | Path):
        return printable(str(value)), False
    if isinstance(value, int | float | np.integer | np.floating):
        return value, False
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "UO":
            return np.array([str(v) for v in value.ravel()], dtype=_str_dtype()).reshape(value.shape), False
        if value.dtype.kind in "biuf":
            return value, False
    if isinstance(value, Mapping | list | tuple):
        return json.dumps(value, default=_json_default), True
    raise TypeError(f"attribute {name!r}: cannot store a value of type {type(value).__name__} ({value!r})")


def _write_attrs(obj: h5py.HLObject, attrs: Mapping[str, Any]) -> None:
    json_names = set(json.loads(obj.attrs[_JSON_ATTRS])) if _JSON_ATTRS in obj.attrs else set()
    for key, value in attrs.items():
        if not isinstance(key, str) or not key or key == _JSON_ATTRS:
            raise ValueError(f"invalid attribute name {key!r}")
        enc = _encode_attr(key, value)
        if enc is None:
            if key in obj.attrs:
                del obj.attrs[key]
            json_names.discard(key)
            continue
        stored, is_json = enc
        obj.attrs[key] = stored
        if is_json:
            json_names.add(key)
        else:
            json_names.discard(key)
    if json_names:
        obj.attrs[_JSON_ATTRS] = json.dumps(sorted(json_names))
    elif _JSON_ATTRS in obj.attrs:
        del obj.attrs[_JSON_ATTRS]


def _decode_value(value: Any) -> Any:
    if isinstance(value, bytes):
        return value.decode("utf-8", errors="replace")
    if isinstance(value, np.generic):
        value = value.item()
        return value.decode("utf-8", errors="replace") if isinstance(value, bytes) else value
    if isinstance(value, np.ndarray) and value.dtype.kind in "OS":
        return np.array([_decode_value(v) for v in value.ravel()], dtype=str).reshape(value.shape)
    return value


MAX_ATTR_BYTES = 1024 * 1024  # one attribute; horseleg's largest (a run's parameters as JSON) is a few kB


def _read_attrs(obj: h5py.HLObject) -> dict[str, Any]:
    """The attributes of `obj`, decoded. An untrusted file's attributes are read only when they are
    numbers or text of a reasonable size (a reference or an opaque blob is no horseleg attribute)."""
    raw = {}
    for key in obj.attrs:
        aid = obj.attrs.get_id(key)
        dtype = aid.dtype
        if h5py.check_string_dtype(dtype) is None and (dtype.kind not in "biuf" or dtype.names is not None):
            raise ResultsFileError(f"{obj.name}: attribute {key!r} holds {dtype} values, neither numbers nor text")
        if aid.get_storage_size() > MAX_ATTR_BYTES:
            raise ResultsFileError(f"{obj.name}: attribute {key!r} is {aid.get_storage_size():,} bytes, more than a "
                                   f"results file's attribute may hold ({MAX_ATTR_BYTES:,})")
        raw[key] = obj.attrs[key]
    json_names = set(json.loads(raw.pop(_JSON_ATTRS))) if _JSON_ATTRS in raw else set()
    out: dict[str, Any] = {}
    for key, value in raw.items():
        value = _decode_value(value)
        if key in json_names and isinstance(value, str):
            value = json.loads(value)
        kind = ATTR_KINDS.get(key)
        if kind is not None and not _is_kind(value, kind):
            raise ResultsFileError(f"{obj.name}: attribute {key!r} is {type(value).__name__}, not {kind} "
                                   "(a damaged file, or not one horseleg wrote)")
        out[key] = value
    return out


# What the readers take the attributes they read to be; a damaged file may hold anything in them
ATTR_KINDS = {
    "status": "text", "message": "text", "analysis": "text", "mechanism": "text", "end_effector": "text",
    "reference_point": "text", "store": "text", "kinematics": "text", "unit": "text", "command": "text",
    "format": "text", "software_version": "text", "created": "text", "integrator": "text",
    "period": "a number", "dt": "a number", "t_end": "a number", "samples": "a number", "total_mass": "a number",
    "mobility": "a number", "format_version": "a number",
    "parameters": "a table of values", "overrides": "a table of values",
    "driver_names": "a list of texts", "columns": "a list of texts",
}


def _is_kind(value: Any, kind: str) -> bool:
    def scalar(v: Any) -> bool:  # a JSON table's value (null and true/false included)
        return v is None or isinstance(v, str | int | float | bool | np.integer | np.floating | np.bool_)

    if kind == "text":
        return isinstance(value, str)
    if kind == "a number":
        return isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool | np.bool_)
    if kind == "a list of texts":
        items = value.tolist() if isinstance(value, np.ndarray) else value
        return isinstance(items, list | tuple) and all(isinstance(v, str) for v in items)
    return isinstance(value, Mapping) and all(isinstance(k, str) and scalar(v) for k, v in value.items())


def _as_storable_array(relpath: str, data: Any) -> np.ndarray:
    arr = np.asarray(data)
    if arr.dtype.kind in "UO":
        try:
            items = [printable(str(v)) if isinstance(v, str) else v.decode("utf-8") for v in arr.ravel()]
        except AttributeError:
            raise TypeError(f"dataset {relpath!r}: an object array must hold only strings") from None
        return np.array(items, dtype=_str_dtype()).reshape(arr.shape)
    if arr.dtype.kind not in "biufcS":
        raise TypeError(f"dataset {relpath!r}: cannot store dtype {arr.dtype}")
    return arr


def _filters(compression: str) -> dict[str, Any]:
    if compression not in COMPRESSIONS:
        raise ValueError(f"unknown compression {compression!r} (allowed: {', '.join(COMPRESSIONS)})")
    if compression == "gzip":
        return dict(compression="gzip", compression_opts=GZIP_LEVEL, shuffle=True)
    if compression == "lzf":
        return dict(compression="lzf", shuffle=True)
    return {}


def _create_dataset(parent: h5py.Group, name: str, arr: np.ndarray, unit: str | None,
                    compression: str = "gzip", stream: bool = False) -> h5py.Dataset:
    """A dataset of the layout; `stream`: resizable along time (rows appended later), chunked."""
    kwargs: dict[str, Any] = {}
    numeric = arr.dtype.kind in "biufc"
    if numeric and arr.ndim >= 1 and (stream or arr.shape[0] > CHUNK_MIN_ROWS) and 0 not in arr.shape[1:]:
        rows = CHUNK_ROWS if stream else min(arr.shape[0], CHUNK_ROWS)
        kwargs = dict(chunks=(rows, *arr.shape[1:]), **_filters(compression))
        if stream:
            kwargs["maxshape"] = (None, *arr.shape[1:])
    ds = parent.create_dataset(name, data=arr, **kwargs)
    if unit is not None:
        if not isinstance(unit, str):
            raise TypeError(f"dataset {name!r}: unit must be a string or None, not {unit!r}")
        ds.attrs["unit"] = unit
    return ds


def _split_relpath(relpath: str) -> list[str]:
    parts = relpath.split("/") if isinstance(relpath, str) else []
    if not parts or any(p in ("", ".", "..") or "\x00" in p for p in parts):
        raise ValueError(f"invalid dataset path {relpath!r} (want e.g. 'bodies/crank/q')")
    return parts


def _escape_column(name: str) -> str:
    esc = name.replace("%", "%25").replace("/", "%2F")
    return "%2E" if esc == "." else esc


# --------------------------------------------------------------------------------------------------
# writing


class _GuardedFile(io.RawIOBase):
    """The file object HDF5 writes through (h5py's ``fileobj`` driver).

    HDF5 does not survive a failed write: when the disk fills up, h5py reports the error again from
    every object it frees and the process may end in a segmentation fault. So a write that fails is
    not passed on. The first OSError is kept in `error`, and that write and every later one go to
    memory, where reads still find them, so HDF5 sees a consistent file and closes cleanly. The
    writer checks `error` after each step and then discards the whole temporary file.
    """

    def __init__(self, fd: int):
        super().__init__()
        self.fd = fd
        self.pos = 0
        self.error: OSError | None = None
        self._held: list[tuple[int, bytes]] = []  # (offset, bytes) written after the failure

    def readable(self) -> bool:
        return True

    def writable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def tell(self) -> int:
        return self.pos

    def _size(self) -> int:
        size = os.fstat(self.fd).st_size
        return max([size, *(off + len(b) for off, b in self._held)])

    def seek(self, offset: int, whence: int = io.SEEK_SET) -> int:
        base = {io.SEEK_SET: 0, io.SEEK_CUR: self.pos, io.SEEK_END: None}[whence]
        self.pos = (self._size() if base is None else base) + offset
        return self.pos

    def readinto(self, buffer) -> int:
        view = memoryview(buffer).cast("B")
        data = os.pread(self.fd, len(view), self.pos)
        end = len(data)
        view[:end] = data
        for off, held in self._held:
            lo, hi = max(off, self.pos), min(off + len(held), self.pos + len(view))
            if lo < hi:
                if lo - self.pos > end:
                    view[end : lo - self.pos] = bytes(lo - self.pos - end)
                view[lo - self.pos : hi - self.pos] = held[lo - off : hi - off]
                end = max(end, hi - self.pos)
        self.pos += end
        return end

    def write(self, data) -> int:
        data = bytes(data)
        done = 0
        if self.error is None:
            try:
                while done < len(data):
                    done += os.pwrite(self.fd, data[done:], self.pos + done)
            except OSError as exc:
                self.error = exc
        if done < len(data):
            self._held.append((self.pos + done, data[done:]))
        self.pos += len(data)
        return len(data)

    def truncate(self, size: int | None = None) -> int:
        size = self.pos if size is None else size
        if self.error is None:
            try:
                os.ftruncate(self.fd, size)
            except OSError as exc:
                self.error = exc
        return size

    def flush(self) -> None:
        pass


class ResultsWriter:
    """Streams runs into a results file. Use as a context manager::

        with ResultsWriter(out, mechanism_text=text, command=cmd, software_version=v, force=f) as w:
            for rec in records:
                w.add_run(rec)
            w.set_sweep_table(columns)

    The target appears only when the ``with`` block ends without an exception. If writing fails
    (disk full, file-size limit), `OutputPathError` says so, the temporary file is removed and the
    previous target, if any, is left as it was.
    """

    def __init__(self, path: str | os.PathLike, *, mechanism_text: str, command: str,
                 software_version: str, force: bool = False, compression: str = "gzip",
                 inputs: Iterable[str | os.PathLike] = ()):
        _filters(compression)  # refuse an unknown one before anything is created
        self.compression = compression
        self.inputs = list(inputs)
        self.path = check_output(path, force, inputs=self.inputs, what="results")
        if not isinstance(mechanism_text, str):
            raise TypeError("mechanism_text must be the YAML text (str)")
        if "\x00" in mechanism_text:
            raise ValueError("mechanism_text contains a NUL character")
        self.mechanism_text = mechanism_text
        self.command = printable(str(command))
        self.software_version = str(software_version)
        self.force = force
        self.tmp_path: Path | None = None
        self._file: h5py.File | None = None
        self._io: _GuardedFile | None = None
        self._fd: int | None = None
        self._runs: h5py.Group | None = None
        self._names: set[str] = set()
        self._closed = False

    # -- life cycle ------------------------------------------------------------------------------

    def open(self) -> ResultsWriter:
        if self._file is not None or self._closed:
            raise RuntimeError("ResultsWriter can be opened only once")
        remove_stale_temporaries(self.path)
        tmp = free_temp_name(self.path)
        try:
            self._fd = os.open(tmp, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o666)
            self.tmp_path = tmp
            self._io = _GuardedFile(self._fd)
            self._file = h5py.File(self._io, "w", rdcc_nbytes=CHUNK_CACHE_BYTES)
            f = self._file
            f.attrs["format"] = FORMAT
            f.attrs["format_version"] = np.int64(FORMAT_VERSION)
            f.attrs["software_version"] = self.software_version
            f.attrs["created"] = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
            f.attrs["command"] = self.command
            mech = f.create_group("input").create_dataset("mechanism", data=self.mechanism_text,
                                                          dtype=_str_dtype())
            mech.attrs["sha256"] = hashlib.sha256(self.mechanism_text.encode("utf-8")).hexdigest()
            self._runs = f.create_group("runs", track_order=True)
            self._check_io()
        except BaseException as exc:
            self.abort()
            if isinstance(exc, OSError):
                raise OutputPathError(f"{self.path}: cannot create the results file: {exc.strerror or exc}") from None
            raise
        return self

    def _check_io(self) -> None:
        """Raise OutputPathError (after removing the temporary file) if a write has failed."""
        error = self._io.error if self._io is not None else None
        if error is not None:
            self.abort()
            what = "the file is unchanged" if self.path.exists() else "nothing was written"
            raise OutputPathError(
                f"{self.path}: cannot write the results: {error.strerror or error} ({what}; "
                "the temporary file was removed)"
            )

    def close(self) -> None:
        """Finish the file and move it to its target name."""
        if self._closed:
            return
        if self._file is None:
            self.open()
        assert self._file is not None and self.tmp_path is not None
        try:
            self._file.close()
            self._file = None
            self._check_io()
            os.fsync(self._fd)
            os.close(self._fd)
            self._fd = None
            finish_file(self.tmp_path, self.path, self.force, self.inputs)  # the target may have changed
        except BaseException as exc:
            self.abort()
            if isinstance(exc, OSError):
                raise OutputPathError(f"{self.path}: cannot write the results file: {exc.strerror or exc}") from None
            raise
        self.tmp_path = None
        self._closed = True

    def abort(self) -> None:
        """Close and delete the temporary file; the target is left as it was."""
        try:
            if self._file is not None:
                try:
                    self._file.close()
                except Exception:
                    pass
        finally:
            self._file = None
            if self._fd is not None:
                try:
                    os.close(self._fd)
                except OSError:
                    pass
                self._fd = None
            if self.tmp_path is not None:
                try:
                    self.tmp_path.unlink(missing_ok=True)
                except OSError:
                    pass
            self.tmp_path = None
            self._closed = True

    def __enter__(self) -> ResultsWriter:
        return self.open()

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc_type is None:
            self.close()
        else:
            self.abort()
        return False

    # -- content ---------------------------------------------------------------------------------

    def _require_open(self) -> h5py.File:
        if self._file is None:
            raise RuntimeError("ResultsWriter is not open (use it as a context manager)")
        return self._file

    def add_run(self, record: RunRecord) -> None:
        """Write one run (its group, attributes and datasets) now; nothing is kept in memory. A packed
        record (`pack_run`) is copied as it is, its chunks already compressed."""
        self._require_open()
        assert self._runs is not None
        name = _checked_name(record.name)
        if name in self._names:
            raise ValueError(f"duplicate run name {name!r}")
        if record.image is not None:
            _copy_packed(record.image, self._runs, name)
        else:
            _write_run(self._runs, name, _run_attrs(record), _prepared(name, record.datasets), self.compression)
        self._names.add(name)
        self._check_io()

    def begin_run(self, name: str) -> RunStream:
        """A run written as it is computed: `append` rows to its datasets, then `finish` with its
        attributes (status and samples are known only at the end). Reads back like `add_run`'s."""
        self._require_open()
        name = _checked_name(name)
        if name in self._names:
            raise ValueError(f"duplicate run name {name!r}")
        self._names.add(name)
        return RunStream(self, name)

    def set_sweep_table(self, columns: Mapping[str, Any],
                        units: Mapping[str, str | None] | None = None) -> None:
        """Write ``/sweep``: one 1-D dataset per column (all of one length), in the given order.

        Strings are stored as variable-length UTF-8. ``units`` optionally gives a unit per column.
        Calling it again replaces the table.
        """
        f = self._require_open()
        units = dict(units or {})
        arrays: dict[str, np.ndarray] = {}
        length = None
        for name, values in columns.items():
            if not isinstance(name, str) or not name:
                raise ValueError(f"invalid sweep column name {name!r}")
            arr = _as_storable_array(f"sweep/{name}", values)
            if arr.ndim != 1:
                raise ValueError(f"sweep column {name!r} must be 1-D, not shape {arr.shape}")
            if length is None:
                length = arr.shape[0]
            elif arr.shape[0] != length:
                raise ValueError(f"sweep column {name!r} has {arr.shape[0]} rows, the others {length}")
            arrays[name] = arr
        unknown = set(units) - set(arrays)
        if unknown:
            raise ValueError(f"units given for unknown sweep columns: {sorted(unknown)}")
        if "sweep" in f:
            del f["sweep"]
        group = f.create_group("sweep", track_order=True)
        group.attrs["columns"] = np.array(list(arrays), dtype=_str_dtype())
        for name, arr in arrays.items():
            _create_dataset(group, _escape_column(name), arr, units.get(name))
        self._check_io()

    def set_root_attrs(self, **extra: Any) -> None:
        """Add root attributes (same value rules as run attributes). ``format*`` cannot be changed."""
        f = self._require_open()
        bad = [k for k in extra if k in _RESERVED_ROOT]
        if bad:
            raise ValueError(f"root attribute(s) {', '.join(bad)} are reserved")
        _write_attrs(f, extra)
        self._check_io()


def _checked_name(name: Any) -> str:
    if not isinstance(name, str) or not _RUN_NAME_RE.match(name) or "/" in name or "\x00" in name:
        raise ValueError(f"run name {name!r} must look like 'NNNN_label' (see run_name())")
    return name


def _run_attrs(record: RunRecord) -> dict[str, Any]:
    """The run group's attributes, checked (so that a bad record leaves no trace): the record's,
    with one ``override.<key>`` per entry of its overrides."""
    name = record.name
    missing = [k for k in ("analysis", "status") if record.attrs.get(k) is None]
    if missing:
        raise ValueError(f"run {name!r}: missing required attribute(s) {', '.join(missing)}")
    attrs = dict(record.attrs)
    overrides = attrs.get("overrides")
    if isinstance(overrides, Mapping):
        for key, value in overrides.items():
            attrs[f"override.{key}"] = value
    for key, value in attrs.items():
        _encode_attr(key, value)
    return attrs


def stored_attrs(record: RunRecord) -> dict[str, Any]:
    """The run's attributes as a results file gives them back (`ResultsFile.run_attrs`): with the
    ``override.<key>`` entries, None values left out, mappings, lists and tuples through JSON and
    numpy scalars as Python values. An in-memory run shows these, so it reads like its file."""
    out: dict[str, Any] = {}
    for key, value in _run_attrs(record).items():
        enc = _encode_attr(key, value)
        if enc is not None:
            stored, is_json = enc
            out[key] = json.loads(stored) if is_json else _decode_value(stored)
    return out


def _prepared(name: str, datasets: Mapping) -> list[tuple[list[str], np.ndarray, str | None]]:
    """(path parts, storable array, unit) per dataset, checked before any group exists."""
    prepared = []
    for relpath, entry in datasets.items():
        data, unit = entry if isinstance(entry, tuple) else (entry, None)
        if unit is not None and not isinstance(unit, str):
            raise TypeError(f"run {name!r}, dataset {relpath!r}: unit must be a string or None")
        prepared.append((_split_relpath(relpath), _as_storable_array(relpath, data), unit))
    leaves = {tuple(parts) for parts, _, _ in prepared}
    for parts, _, _ in prepared:
        for i in range(1, len(parts)):
            if tuple(parts[:i]) in leaves:
                raise ValueError(f"run {name!r}: {'/'.join(parts[:i])!r} is both a dataset and a group")
    return prepared


def _write_run(runs: h5py.Group, name: str, attrs: Mapping[str, Any] | None, prepared, compression: str,
               stream: bool = False) -> tuple[h5py.Group, dict[str, h5py.Dataset]]:
    """The run's group with its attributes (None: later) and datasets; returns (group, datasets)."""
    group = runs.create_group(name, track_order=True)
    if attrs is not None:
        _write_attrs(group, attrs)
    groups: dict[tuple[str, ...], h5py.Group] = {(): group}
    made: dict[str, h5py.Dataset] = {}
    for parts, arr, unit in prepared:
        parent = group
        for i, part in enumerate(parts[:-1]):
            key = tuple(parts[: i + 1])
            sub = groups.get(key)
            if sub is None:
                sub = groups[key] = parent.create_group(part, track_order=True)
            parent = sub
        made["/".join(parts)] = _create_dataset(parent, parts[-1], arr, unit, compression, stream)
    return group, made


class RunStream:
    """One run written in pieces (`ResultsWriter.begin_run`): every `append` adds rows (samples) to
    all the run's datasets, resizable and chunked along time; `finish` writes the attributes. The
    file keeps the writer's guarantees (temporary name, disk full): a run whose writer is aborted
    leaves nothing behind."""

    def __init__(self, writer: ResultsWriter, name: str):
        self.writer, self.name = writer, name
        self.rows = 0
        self._group: h5py.Group | None = None
        self._datasets: dict[str, h5py.Dataset] = {}

    def append(self, datasets: Mapping[str, tuple[np.ndarray, str | None]]) -> None:
        """Rows for every dataset of the run (the same paths each time, each with the same number of
        rows along its first axis)."""
        self.writer._require_open()
        prepared = _prepared(self.name, datasets)
        counts = {arr.shape[0] if arr.ndim else None for _, arr, _ in prepared}
        if len(counts) != 1 or None in counts:
            raise ValueError(f"run {self.name!r}: an append needs the same number of rows in every dataset")
        (k,) = counts
        if self._group is None:
            self._group, self._datasets = _write_run(self.writer._runs, self.name, None, prepared,
                                                     self.writer.compression, stream=True)
        else:
            paths = ["/".join(parts) for parts, _, _ in prepared]
            if sorted(paths) != sorted(self._datasets):
                raise ValueError(f"run {self.name!r}: an append must give the same datasets as the first")
            for path, (_, arr, _) in zip(paths, prepared, strict=True):
                ds = self._datasets[path]
                if arr.shape[1:] != ds.shape[1:]:
                    raise ValueError(f"run {self.name!r}, dataset {path!r}: rows of shape {arr.shape[1:]}, "
                                     f"not {ds.shape[1:]}")
                if k:
                    ds.resize(self.rows + k, axis=0)
                    ds[self.rows :] = arr
        self.rows += k
        self.writer._check_io()

    def finish(self, attrs: Mapping[str, Any]) -> None:
        """The run's attributes (at least ``analysis`` and ``status``)."""
        self.writer._require_open()
        checked = _run_attrs(RunRecord(self.name, dict(attrs)))
        if self._group is None:
            self._group = self.writer._runs.create_group(self.name, track_order=True)
        _write_attrs(self._group, checked)
        self.writer._check_io()


# --------------------------------------------------------------------------------------------------
# packed runs: written (and compressed) where they are computed, copied as they are by the writer

_IMAGES = itertools.count()


def pack_run(record: RunRecord, compression: str = "gzip") -> RunRecord:
    """The record with its run already written, as `add_run` would write it, into an in-memory HDF5
    file whose image the record carries: a sweep's worker processes compress their runs in parallel
    and the writer copies the chunks without decompressing them (H5Ocopy). The returned record reads
    its datasets from the image (`datasets[path]` as before) and pickles as the image."""
    if record.image is not None:
        return record
    name = _checked_name(record.name)
    attrs, prepared = _run_attrs(record), _prepared(name, record.datasets)
    f = h5py.File(f"horseleg-pack-{os.getpid()}-{next(_IMAGES)}", "w", driver="core", backing_store=False)
    try:
        _write_run(f.create_group("runs", track_order=True), name, attrs, prepared, compression)
        f.flush()
        image = f.id.get_file_image()
    finally:
        f.close()
    return RunRecord(name, dict(record.attrs), PackedDatasets(image, name), image)


def _open_image(image: bytes) -> h5py.File:
    fapl = h5py.h5p.create(h5py.h5p.FILE_ACCESS)
    fapl.set_fapl_core(backing_store=False)
    fapl.set_file_image(image)
    name = f"horseleg-image-{os.getpid()}-{next(_IMAGES)}".encode()
    return h5py.File(h5py.h5f.open(name, h5py.h5f.ACC_RDONLY, fapl=fapl))


def _copy_packed(image: bytes, runs: h5py.Group, name: str) -> None:
    src = _open_image(image)
    try:
        found = list(src["runs"])
        if len(found) != 1:
            raise ValueError(f"a packed run holds one run, not {len(found)}")
        h5py.h5o.copy(src.id, f"runs/{found[0]}".encode(), runs.id, name.encode())
    finally:
        src.close()


def _read_dataset(ds: h5py.Dataset) -> np.ndarray:
    if ds.dtype.kind == "O" or h5py.check_string_dtype(ds.dtype) is not None:
        return np.asarray(ds.asstr()[()], dtype=str)
    return np.asarray(ds[()])


class PackedDatasets(Mapping):
    """A packed run's datasets, read from its image when asked for: path -> (array, unit)."""

    def __init__(self, image: bytes, name: str):
        self.image, self.name = image, name
        self._file: h5py.File | None = None
        self._paths: list[str] | None = None

    def _group(self) -> h5py.Group:
        if self._file is None:
            self._file = _open_image(self.image)
        return self._file[f"runs/{self.name}"]

    def __getitem__(self, relpath: str) -> tuple[np.ndarray, str | None]:
        obj = self._group().get(relpath) if isinstance(relpath, str) and relpath else None
        if not isinstance(obj, h5py.Dataset):
            raise KeyError(relpath)
        return _read_dataset(obj), _decode_value(obj.attrs.get("unit"))

    def __iter__(self):
        if self._paths is None:
            paths: list[str] = []
            self._group().visititems(lambda p, o: paths.append(p) if isinstance(o, h5py.Dataset) else None)
            self._paths = paths
        return iter(self._paths)

    def __len__(self) -> int:
        return sum(1 for _ in self)

    def __contains__(self, relpath) -> bool:
        return isinstance(relpath, str) and bool(relpath) and isinstance(self._group().get(relpath), h5py.Dataset)

    def __getstate__(self) -> dict:
        return {"image": self.image, "name": self.name}

    def __setstate__(self, state: dict) -> None:
        self.__init__(state["image"], state["name"])


def write_results(path: str | os.PathLike, *, mechanism_text: str, command: str, software_version: str,
                  runs: Iterable[RunRecord], sweep: Mapping[str, Any] | None = None,
                  force: bool = False, compression: str = "gzip") -> None:
    """Write a whole results file in one call."""
    with ResultsWriter(path, mechanism_text=mechanism_text, command=command,
                       software_version=software_version, force=force, compression=compression) as w:
        for rec in runs:
            w.add_run(rec)
        if sweep is not None:
            w.set_sweep_table(sweep)


# --------------------------------------------------------------------------------------------------
# reading


def _wrap_read(method):
    """Turn low-level h5py failures (a damaged file) into ResultsFileError naming the file."""

    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        try:
            return method(self, *args, **kwargs)
        except ResultsFileError as exc:
            if not exc.message.startswith(f"{self.path}:"):
                exc.message = f"{self.path}: {exc.message}"
            raise
        except (OSError, KeyError, RuntimeError, ValueError, TypeError, MemoryError) as exc:
            raise ResultsFileError(f"{self.path}: cannot read {method.__name__}: {exc}") from exc

    return wrapper


# A results file is untrusted input: it may come from anyone. HDF5 can make a dataset's bytes come
# from another file (external raw storage, virtual datasets) or an object live in another file
# (external links); a reader that followed them would read, and `export` write out, any local file.
# So only hard links inside the file are followed, and only datasets whose bytes are in the file, of
# numbers or strings, and small enough to read, are read.
MAX_READ_BYTES = 4 * 1024**3  # one dataset; a 10^6-sample run's largest is 24 MB
MAX_MECHANISM_BYTES = 16 * 1024**2  # the stored YAML; a mechanism file is at most 4 MiB
MAX_EXPANSION = 2048  # declared bytes per stored byte of a dataset, at most


def _vetted_link(parent: h5py.Group, name: str, where: str):
    """parent[name] when it is an object of this file reached by a hard link, else ResultsFileError."""
    link = parent.get(name, getlink=True)
    if link is None:
        return None
    if isinstance(link, h5py.ExternalLink):
        raise ResultsFileError(f"{where} is an external link to {link.filename!r}; a results file must hold its own "
                               "data (external links are refused)")
    if not isinstance(link, h5py.HardLink):
        raise ResultsFileError(f"{where} is a soft link; a results file holds its objects directly")
    return parent.get(name)


def _vetted_dataset(ds: h5py.Dataset, limit: int = MAX_READ_BYTES) -> h5py.Dataset:
    """`ds` when its values are numbers or strings stored in this file, at most `limit` bytes."""
    if ds.is_virtual:
        raise ResultsFileError(f"{ds.name} is a virtual dataset (its values live in other files); refused")
    if ds.external:
        raise ResultsFileError(f"{ds.name} keeps its values in an external file; refused")
    kind = ds.dtype.kind
    if kind not in "biuf" and h5py.check_string_dtype(ds.dtype) is None:
        raise ResultsFileError(f"{ds.name} holds {ds.dtype} values, neither numbers nor text")
    size = int(np.prod(ds.shape, dtype=object)) * ds.dtype.itemsize if ds.shape is not None else 0
    if size > limit:
        raise ResultsFileError(f"{ds.name} declares {ds.shape} values ({size / 1024**3:.3g} GiB), more than a "
                               f"results file's dataset may hold ({limit / 1024**3:.3g} GiB)")
    # deflate expands at most ~1000-fold, so values the file does not store beyond that are only
    # declared (read, they would be fill values conjured into memory)
    stored = ds.id.get_storage_size()
    if size > max(1 << 20, MAX_EXPANSION * stored):
        raise ResultsFileError(f"{ds.name} declares {ds.shape} values ({size:,} bytes) but stores {stored:,} bytes; "
                               "the file is damaged or made up")
    return ds


class ResultsFile:
    """A results file opened read-only. Use as a context manager, or call `close()`.

    Runs may be named (``"0000_theo_jansen"``) or given by their position in `run_names` (an int).
    Every problem with the file's content raises ResultsFileError naming the file.
    """

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        p = self.path
        if not p.exists():
            raise InputFileError(f"{p}: no such file")
        if p.is_dir():
            raise InputFileError(f"{p}: is a directory, not a results file")
        if not p.is_file():
            raise InputFileError(f"{p}: is not a regular file (a device, pipe or socket), not a results file")
        if not os.access(p, os.R_OK):
            raise InputFileError(f"{p}: permission denied")
        try:
            is_hdf5 = h5py.is_hdf5(p)
        except OSError as exc:
            raise InputFileError(f"{p}: cannot read: {exc}") from exc
        if not is_hdf5:
            raise ResultsFileError(f"{p}: not an HDF5 file (expected a horseleg results file)")
        try:
            self._f = h5py.File(p, "r")
        except OSError as exc:
            raise ResultsFileError(f"{p}: cannot open HDF5 file (damaged or truncated?): {exc}") from exc
        try:
            self.attrs: dict[str, Any] = _read_attrs(self._f)
            self._check_format()
        except ResultsFileError as exc:
            self._f.close()
            if not exc.message.startswith(f"{p}:"):
                exc.message = f"{p}: {exc.message}"
            raise
        except Exception as exc:
            self._f.close()
            raise ResultsFileError(f"{p}: cannot read the file's attributes: {exc}") from exc

    def _check_format(self) -> None:
        fmt = self.attrs.get("format")
        if fmt != FORMAT:
            what = "no 'format' attribute" if fmt is None else f"format {fmt!r}"
            raise ResultsFileError(f"{self.path}: not a horseleg results file ({what}; expected {FORMAT!r})")
        ver = self.attrs.get("format_version")
        if isinstance(ver, bool) or not isinstance(ver, int):
            raise ResultsFileError(f"{self.path}: missing or invalid format_version ({ver!r})")
        if ver > FORMAT_VERSION:
            raise ResultsFileError(
                f"{self.path}: format_version {ver} is newer than this horseleg reads "
                f"({FORMAT_VERSION}); upgrade horseleg to read it")
        if ver < 1:
            raise ResultsFileError(f"{self.path}: unknown format_version {ver}")

    # -- life cycle --------------------------------------------------------------------------------

    def close(self) -> None:
        self._f.close()

    def __enter__(self) -> ResultsFile:
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        self.close()
        return False

    def _err(self, msg: str) -> ResultsFileError:
        return ResultsFileError(f"{self.path}: {msg}")

    # -- file level --------------------------------------------------------------------------------

    def _object(self, path: str, base: h5py.Group | None = None):
        """The object at `path` (components separated by '/') below `base` (default: the root),
        each step a hard link of this file (`_vetted_link`); None when there is none."""
        obj = self._f if base is None else base
        for name in path.split("/"):
            if not isinstance(obj, h5py.Group) or not name:
                return None
            where = f"{obj.name.rstrip('/')}/{name}"
            try:
                obj = _vetted_link(obj, name, where)
            except ResultsFileError as exc:
                raise self._err(exc.message) from None
            if obj is None:
                return None
        return obj

    def _vetted(self, ds: h5py.Dataset, limit: int = MAX_READ_BYTES) -> h5py.Dataset:
        try:
            return _vetted_dataset(ds, limit)
        except ResultsFileError as exc:
            raise self._err(exc.message) from None

    def _mechanism_ds(self) -> h5py.Dataset:
        ds = self._object("input/mechanism")
        if not isinstance(ds, h5py.Dataset):
            raise self._err("no /input/mechanism in the file")
        return self._vetted(ds, MAX_MECHANISM_BYTES)

    @property
    @_wrap_read
    def mechanism_text(self) -> str:
        """The mechanism YAML, verbatim; ResultsFileError if it does not match its sha256."""
        ds = self._mechanism_ds()
        try:
            text = ds.asstr()[()]
        except (OSError, TypeError, ValueError) as exc:
            raise self._err(f"cannot read /input/mechanism: {exc}") from exc
        want = _read_attrs(ds).get("sha256")
        if want is not None and hashlib.sha256(text.encode("utf-8")).hexdigest() != want:
            raise self._err("/input/mechanism does not match its sha256 (the file was altered)")
        return text

    @property
    @_wrap_read
    def mechanism_sha256(self) -> str | None:
        return _read_attrs(self._mechanism_ds()).get("sha256")

    @property
    @_wrap_read
    def run_names(self) -> list[str]:
        runs = self._object("runs")
        if not isinstance(runs, h5py.Group):
            return []

        def key(n: str) -> tuple[int, str]:
            m = re.match(r"^(\d+)", n)
            return (int(m.group(1)) if m else -1, n)

        return sorted(runs.keys(), key=key)

    def _run(self, run: str | int) -> h5py.Group:
        if isinstance(run, int | np.integer) and not isinstance(run, bool):
            names = self.run_names
            if not -len(names) <= run < len(names):
                raise self._err(f"no run number {run} (the file has {len(names)} runs)")
            run = names[run]
        g = self._object(f"runs/{run}") if isinstance(run, str) and run and "/" not in run else None
        if not isinstance(g, h5py.Group):
            names = self.run_names
            listed = ", ".join(names[:5]) + (", ..." if len(names) > 5 else "")
            raise self._err(f"no run {run!r} (runs: {listed or 'none'})")
        return g

    # -- runs ------------------------------------------------------------------------------------

    @_wrap_read
    def run_attrs(self, run: str | int) -> dict[str, Any]:
        return _read_attrs(self._run(run))

    def _find(self, run: str | int, relpath: str) -> h5py.Dataset | None:
        """The run's dataset at `relpath`, vetted; None when it has none (a refused one raises)."""
        g = self._run(run)
        obj = self._object(relpath, g) if isinstance(relpath, str) and relpath and not relpath.startswith("/") else None
        return self._vetted(obj) if isinstance(obj, h5py.Dataset) else None

    def _dataset(self, run: str | int, relpath: str) -> h5py.Dataset:
        ds = self._find(run, relpath)
        if ds is None:
            raise self._err(f"run {self._run(run).name.rsplit('/', 1)[-1]!r} has no dataset {relpath!r}")
        return ds

    @_wrap_read
    def has(self, run: str | int, relpath: str) -> bool:
        return self._find(run, relpath) is not None

    @_wrap_read
    def dataset(self, run: str | int, relpath: str) -> np.ndarray:
        ds = self._dataset(run, relpath)
        try:
            return _read_dataset(ds)
        except OSError as exc:
            raise self._err(f"cannot read {ds.name}: {exc}") from exc

    @_wrap_read
    def unit(self, run: str | int, relpath: str) -> str | None:
        return _read_attrs(self._dataset(run, relpath)).get("unit")

    @_wrap_read
    def list_datasets(self, run: str | int) -> list[tuple[str, tuple[int, ...], np.dtype, str | None]]:
        """``(relpath, shape, dtype, unit)`` for every dataset of the run, in the order written."""
        out: list[tuple[str, tuple[int, ...], np.dtype, str | None]] = []

        def walk(group: h5py.Group, prefix: str) -> None:
            for name in group:
                obj = self._object(name, group)
                path = f"{prefix}{name}"
                if isinstance(obj, h5py.Group):
                    walk(obj, path + "/")
                elif isinstance(obj, h5py.Dataset):
                    ds = self._vetted(obj)
                    out.append((path, ds.shape, ds.dtype, _read_attrs(ds).get("unit")))

        walk(self._run(run), "")
        return out

    # -- sweep -----------------------------------------------------------------------------------

    def _sweep_columns(self) -> tuple[h5py.Group, list[str]] | None:
        g = self._object("sweep")
        if not isinstance(g, h5py.Group):
            return None
        cols = _read_attrs(g).get("columns")
        if cols is None:
            raise self._err("/sweep has no 'columns' attribute")
        names = [str(c) for c in np.atleast_1d(_decode_value(cols))]
        for n in names:
            if not isinstance(self._object(_escape_column(n), g), h5py.Dataset):
                raise self._err(f"/sweep lists column {n!r} but has no such dataset")
        return g, names

    @_wrap_read
    def sweep_table(self) -> dict[str, np.ndarray] | None:
        """The sweep table's columns in order, or None if the file has no table."""
        found = self._sweep_columns()
        if found is None:
            return None
        g, names = found
        out: dict[str, np.ndarray] = {}
        for n in names:
            ds = self._vetted(self._object(_escape_column(n), g))
            if h5py.check_string_dtype(ds.dtype) is not None:
                out[n] = np.asarray(ds.asstr()[()], dtype=str)
            else:
                out[n] = np.asarray(ds[()])
        return out

    @_wrap_read
    def sweep_units(self) -> dict[str, str | None] | None:
        found = self._sweep_columns()
        if found is None:
            return None
        g, names = found
        return {n: _read_attrs(self._object(_escape_column(n), g)).get("unit") for n in names}
