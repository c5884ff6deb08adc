"""Results on disk: per-run files as runs finish, merged into the sweep's Parquet tables.

Layout of ``OUT/<config name>/``:

- ``runs/<hash>.arrow``: one row per finished run, an Arrow IPC file (pyarrow.ipc.open_file
  or pandas.read_feather read it; a third of the time of the one-row Parquet file it
  replaced, whose cost is per column), written to a temporary name and renamed, so a
  reader never sees half a file; a crash loses at most the runs still in flight. Row files
  of the former format, ``runs/<hash>.parquet``, are not read (their runs are computed
  again), and ``fcomp clean`` lists them.
- ``responses/<hash>.parquet``: what the metrics need of each run that ended ok (x, x_o,
  r and e on the log grid, LZ4-compressed; fcomp.sim.metrics.RESPONSE_COLUMNS), so that a
  change of the metric conventions re-measures runs instead of simulating them again. A
  response names its run in its metadata and is measured only for that run: one that
  names another (copied or swapped) or none is not used, and its run is simulated again.
- ``metrics.parquet``: every run of the config, one typed column per parameter, label and
  metric; its schema metadata holds the config's TOML text (fcomp.sweep.provenance.config_record).
- ``table.parquet``: the same numbers in the paper's layout (fcomp.experiment.table.paper_layout).
- ``timeseries/<hash>.parquet``: optional time series.
- ``.lock`` and ``.claims``: the lock of the merged tables and the claims of runs in
  progress (fcomp.sweep.outdir, which also checks a directory before a sweep writes into it).

A run file counts as done only if it is what fcomp writes for its run: its ``run_hash``
column is its name and its schema is the run's (:func:`run_schema`); any other file is
reported (fcomp.errors.RunFileWarning) and its run computed again. A write that fails
raises fcomp.errors.OutputError naming the file, and leaves no partial file behind.

Every merged table and time series carries a provenance record (fcomp.sweep.provenance) in its
schema metadata. A merged table whose content is unchanged (wall times aside) is not
rewritten, so rerunning a finished sweep leaves its files, provenance included, as they
were. Files are created with the permissions the umask gives, as any other file.

This is the only module that touches pyarrow, and the only one that converts missing
values: a row handed to it holds None or NaN for a missing number; on disk a missing value
is null; read back, a missing number is NaN (an integer parameter's <NA>, in its nullable
Int64 column) and a missing text None (pandas' convention).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import secrets
import warnings
from pathlib import Path
from typing import Any, BinaryIO, Iterator, Mapping

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from fcomp.errors import OutputError, ParameterError, RunFileWarning
from fcomp.sweep.outdir import RUN_FOLDERS, check_utf8
from fcomp.model.params import int_field_names, text_field_names
from fcomp.experiment.conditioning import CHECK_HASHES
from fcomp.experiment.stepcheck import CHECK_HASH

META_KEY = b"fcomp"
#: The metadata key of a response file that holds the hash of its run.
RESPONSE_KEY = b"fcomp_run"


def run_dir(out: Path) -> Path:
    return out / "runs"


#: The suffix of a run's row file in runs/, and the suffix of the format before (Parquet).
RUN_SUFFIX = ".arrow"
FORMER_RUN_SUFFIX = ".parquet"


def run_path(out: Path, run_hash: str) -> Path:
    """The row file of run ``run_hash`` under ``out``."""
    return run_dir(out) / f"{run_hash}{RUN_SUFFIX}"


def response_dir(out: Path) -> Path:
    return out / "responses"


def run_states(out: Path, expected: Mapping[str, pa.Schema] | None = None
               ) -> dict[str, dict[str, Any]]:
    """What is on disk of each persisted run: run_hash -> {"status", "metrics_hash",
    "response", "timeseries"} (the last two: whether those files are there). A run file cut
    short by a crash of the machine does not count, so its run is redone; reading the two
    columns of each file costs about 0.15 ms a run (a Parquet row file took about 1 ms).

    With ``expected`` (run hash -> the schema fcomp writes for that run, :func:`run_schema`)
    only those runs are read, and a file whose schema is another is not counted either."""
    d = run_dir(out)
    if not d.is_dir():
        return {}
    responses = {p.stem for p in response_dir(out).glob("*.parquet")}
    series = {p.stem for p in (out / "timeseries").glob("*.parquet") if _footer_ok(p)}
    states: dict[str, dict[str, Any]] = {}
    for p in d.glob(f"*{RUN_SUFFIX}"):
        if expected is not None and p.stem not in expected:
            continue
        table = _read_run_file(p, ["status", "metrics_hash"],
                               None if expected is None else expected[p.stem])
        if table is None:  # dropped at once: a thousand held tables cost ~100 MB
            continue
        states[p.stem] = {
            "status": table.column("status").to_pylist()[0],
            "metrics_hash": table.column("metrics_hash").to_pylist()[0],
            "response": p.stem in responses,
            "timeseries": p.stem in series,
        }
    return states


def run_state(out: Path, run_hash: str, schema: pa.Schema) -> dict[str, Any] | None:
    """{"status", "metrics_hash", "timeseries"} of one run on disk if its file is what fcomp
    writes for it, else None (without a warning: another sweep may be writing it)."""
    table = _read_run_file(run_path(out, run_hash), ["status", "metrics_hash"], schema,
                           warn=False)
    if table is None:
        return None
    return {"status": table.column("status").to_pylist()[0],
            "metrics_hash": table.column("metrics_hash").to_pylist()[0],
            "timeseries": _footer_ok(out / "timeseries" / f"{run_hash}.parquet")}


def run_schema(row: dict[str, Any]) -> pa.Schema:
    """The schema :func:`write_run` gives ``row`` (a run's row, or a template of it with
    values of the same types): what a run file of that run must have. The schema depends
    only on the names and Python types of the values; it is built once per such signature
    (3 ms each, seconds for a thousand runs otherwise)."""
    known = _SCHEMAS.get(_signature(row))
    return _run_table(row).schema if known is None else known[0]


#: A row's signature (:func:`_signature`) -> its schema and the struct type of that schema.
_SCHEMAS: dict[tuple, tuple[pa.Schema, pa.StructType]] = {}


def _signature(row: dict[str, Any]) -> tuple:
    return tuple((k, type(v)) for k, v in row.items())


def _schema_problem(found: pa.Schema, expected: pa.Schema) -> str | None:
    have = {f.name: f.type for f in found}
    want = {f.name: f.type for f in expected}
    missing = [n for n in want if n not in have]
    if missing:
        return f"lacks the column{'s' if len(missing) > 1 else ''} {', '.join(missing[:3])}" + \
            (f" and {len(missing) - 3} more" if len(missing) > 3 else "")
    extra = [n for n in have if n not in want]
    if extra:
        return f"has columns fcomp does not write ({', '.join(extra[:3])})"
    for name, t in want.items():
        if have[name] != t:
            return f"column {name} is {have[name]}, not {t}"
    return None


def _read_run_file(path: Path, columns: list[str] | None, schema: pa.Schema | None,
                   warn: bool = True) -> pa.Table | None:
    """``columns`` (None: all) of a run file that is what fcomp writes for the run its name
    gives (one row, its run_hash column equal to its name, ``schema`` unless None), else
    None with a RunFileWarning naming the file and what is wrong with it."""
    try:
        with open(path, "rb") as fh:  # read whole: the table must outlive the file
            f = pa.ipc.open_file(pa.py_buffer(fh.read()))
        if schema is not None:
            problem = _schema_problem(f.schema, schema)
        elif "run_hash" not in f.schema.names:
            problem = "has no run_hash column"
        else:
            problem = None
        if problem is None:
            table = f.read_all()
            # Arrow does not check a file's data as it reads it: a damaged byte could
            # make to_pylist read out of bounds (a crash, not an exception)
            table.validate(full=True)
            if columns is not None:
                table = table.select(list(dict.fromkeys([*columns, "run_hash"])))
            held = table.column("run_hash").to_pylist()
            if len(held) != 1:
                problem = f"holds {len(held)} rows, not one"
            elif held[0] != path.stem:
                problem = f"holds run {held[0]}, not {path.stem} (copied over it?)"
    except (pa.ArrowException, OSError, ValueError, LookupError) as exc:  # damaged bytes:
        # Arrow's own errors, and undecodable names or out-of-range indices
        problem = f"unreadable ({str(exc).splitlines()[0] if str(exc) else type(exc).__name__})"
    if problem is None:
        return table
    if warn and path.exists():
        warnings.warn(f"{path}: {problem}; not taken as that run's result (a sweep computes "
                      "it again)", RunFileWarning, stacklevel=3)
    return None


def _footer_ok(path: Path) -> bool:
    """A cheap check of a large file (a time series): its footer reads."""
    try:
        pq.read_metadata(path)
    except (pa.ArrowInvalid, OSError):
        return False
    return True


def _missing_to_null(row: dict[str, Any]) -> dict[str, Any]:
    """NaN numbers as None, which Arrow stores as null (a missing metric is null to any
    Parquet reader); the one place where fcomp converts missing values on the way out."""
    return {k: None if isinstance(v, float) and math.isnan(v) else v for k, v in row.items()}


def _read(path: Path, columns: list[str] | None = None) -> pa.Table | None:
    """A Parquet file (its ``columns``, or whole), or None when it cannot be read.
    ParquetFile.read: for one-row files it is 1.6x faster than pq.read_table."""
    try:
        return pq.ParquetFile(path).read(columns=columns)
    except (pa.ArrowInvalid, OSError, KeyError):
        return None


@contextlib.contextmanager
def atomic_file(path: Path) -> Iterator[BinaryIO]:
    """A binary file that becomes ``path`` only once complete: written under a fresh
    temporary name in the same folder (created exclusively and without following a link,
    so never through a link nor over another file; with the permissions the umask gives,
    as any other file) and renamed over ``path``; removed on any error or interrupt. An
    OSError (a full disk, a folder not writable) is an OutputError naming ``path``."""
    path = Path(path)
    tmp = path.parent / f".{path.name}.{secrets.token_hex(8)}.tmp"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0),
                     0o666)
    except OSError as exc:
        raise OutputError.writing(path, exc) from None
    try:
        with os.fdopen(fd, "wb") as fh:
            yield fh
        os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise OutputError.writing(path, exc) from None
        raise


def _atomic_write(table: pa.Table, path: Path, **options: Any) -> None:
    """``table`` as the Parquet file ``path`` (:func:`atomic_file`), streamed to it."""
    with atomic_file(path) as fh:
        pq.write_table(table, fh, **options)


def _small_write(table: pa.Table, path: Path, **options: Any) -> bytes:
    """A small ``table`` (a run's response) as the Parquet file ``path``, encoded in memory
    and written in one call: through a Python file object Arrow makes one call per piece,
    which doubles the cost of a file of a few kB. Returns the file's bytes."""
    buffer = pa.BufferOutputStream()
    pq.write_table(table, buffer, **options)
    return _write_bytes(buffer.getvalue().to_pybytes(), path)


def _write_bytes(data: bytes, path: Path) -> bytes:
    """``data`` as the file ``path`` (:func:`atomic_file`), in one call; returns ``data``."""
    with atomic_file(path) as fh:
        fh.write(data)
    return data


#: Columns that may hold only missing values in one file but are text when present: labels,
#: and the parameters that name a model choice (null where they do not act on a run,
#: fcomp.model.relevance).
TEXT_COLUMNS = {"case", "message", "status", "row", "result", *text_field_names()}
#: Columns of the integer parameters: integers in a merged table (pandas' nullable Int64,
#: int64 on disk), null where the parameter does not act.
INT_COLUMNS = int_field_names()
#: Columns of lists of numbers.
LIST_COLUMNS = {"predictor.coeffs"}
#: Columns that differ between two runs of the same simulation: a merged table that
#: differs from the one on disk only there is not rewritten.
VOLATILE_COLUMNS = ("wall_time",)


def _column_type(f: pa.Field) -> pa.DataType:
    """The stored type of a column: text as dictionary, all-null columns typed by name, so
    that every per-run file and every merged table has the same schema."""
    t = f.type
    if pa.types.is_null(t):
        t = (pa.string() if f.name in TEXT_COLUMNS
             else pa.list_(pa.float64()) if f.name in LIST_COLUMNS else pa.float64())
    if pa.types.is_list(t) and pa.types.is_null(t.value_type):
        t = pa.list_(pa.float64())
    if pa.types.is_string(t) or pa.types.is_large_string(t):
        t = pa.dictionary(pa.int32(), pa.string())
    return t


def _to_table(df: pd.DataFrame, meta: dict[str, Any] | None = None) -> pa.Table:
    table = pa.Table.from_pandas(df, preserve_index=False)
    fields = [f.with_type(_column_type(f)) for f in table.schema]
    table = table.cast(pa.schema(fields))
    if meta is not None:
        table = table.replace_schema_metadata({META_KEY: json.dumps(meta).encode()})
    return table


def write_run(out: Path, row: dict[str, Any]) -> None:
    """Persist one finished run as ``runs/<hash>.arrow``: one row of some 70 columns as an
    uncompressed Arrow IPC file, encoded in memory and written in one call. Encoding takes
    about 0.1-0.2 ms, against 1.3-1.7 ms for a Parquet file of that row (Parquet's cost is
    per column); the whole call about 1.3 ms (bench/run_cost_ab.py)."""
    batch = _run_table(row)
    sink = pa.BufferOutputStream()
    with pa.ipc.new_file(sink, batch.schema) as writer:
        writer.write_batch(batch)
    path = run_path(out, row["run_hash"])
    data = _write_bytes(sink.getvalue().to_pybytes(), path)
    while len(_WRITTEN) >= MAX_WRITTEN:  # the oldest first
        del _WRITTEN[next(iter(_WRITTEN))]
    # the row as a reader gets it: missing values None, as _run_table stored them
    _WRITTEN[path] = (data, batch.schema, _missing_to_null(row))


#: Run files this process wrote and has not read back since: path -> (the file's bytes, its
#: schema, its row as a reader gets it). A merge in the same process takes the row from
#: here while the file on disk still holds those bytes (reading them back and comparing:
#: 0.08 ms), instead of parsing the file again (0.5 ms; 3-4 ms for the Parquet row files
#: before). At most MAX_WRITTEN entries (some 20-30 kB each).
_WRITTEN: dict[Path, tuple[bytes, pa.Schema, dict[str, Any]]] = {}
MAX_WRITTEN = 2000


def _written_row(path: Path, schema: pa.Schema | None) -> tuple[pa.Schema, dict] | None:
    """(schema, row) of a run file this process wrote, if the file still holds what was
    written and is of ``schema`` (None: any); forgotten once asked for."""
    entry = _WRITTEN.pop(path, None)
    if entry is None:
        return None
    data, written, row = entry
    try:
        with open(path, "rb") as fh:
            same = fh.read(len(data) + 1) == data
    except OSError:
        return None
    if not same or (schema is not None and _schema_problem(written, schema) is not None):
        return None
    return written, row


def _run_table(row: dict[str, Any]) -> pa.RecordBatch:
    """``row`` as a one-row record batch of its stored types (:func:`_column_type`). The
    schema depends only on the names and Python types of the values: inferred once per
    such signature (3 ms); then the row is converted in one call, as one value of the
    struct type of that schema (0.17 ms for a Table 2 row, against 0.33 ms for
    ``from_pylist``, which converts column by column)."""
    values = _missing_to_null(row)
    key = _signature(row)
    if key not in _SCHEMAS:
        table = pa.Table.from_pylist([values])
        schema = pa.schema([f.with_type(_column_type(f)) for f in table.schema])
        _SCHEMAS[key] = schema, pa.struct(list(schema))
    return pa.RecordBatch.from_struct_array(pa.array([values], type=_SCHEMAS[key][1]))


def read_run(out: Path, run_hash: str, schema: pa.Schema | None = None) -> dict[str, Any] | None:
    """One persisted run's row (missing values as None), or None if it cannot be read or is
    not what fcomp writes for that run (with ``schema``: of that schema)."""
    stored = _stored_row(run_path(out, run_hash), schema)
    return None if stored is None else stored[1]


def _stored_row(path: Path, schema: pa.Schema | None) -> tuple[pa.Schema, dict] | None:
    """(schema, row) of a run file: from memory if this process wrote it and the file is
    unchanged (:func:`_written_row`), else parsed; None (with a warning) if it is not what
    fcomp writes for its run: a run to redo, not a row."""
    written = _written_row(path, schema)
    if written is not None:
        return written
    table = _read_run_file(path, None, schema)
    return None if table is None else (table.schema, table.to_pylist()[0])


def write_response(out: Path, run_hash: str, response: dict[str, Any]) -> None:
    """The columns of a run's log that its metrics need, as ``responses/<hash>.parquet``:
    about 0.1 MB for 40 s at a 1 ms log. The floats are stored byte-stream-split (each
    byte of the doubles in a stream of its own, which a smooth signal makes compressible)
    and LZ4-compressed, without dictionaries or statistics: a third of the time and of the
    size of zstd with dictionaries, the format before (bench/sweep_speed.py). The file
    names its run in its metadata (:func:`read_response` checks it)."""
    table = pa.table({k: np.asarray(v, dtype=float) for k, v in response.items()})
    table = table.replace_schema_metadata({RESPONSE_KEY: run_hash.encode()})
    _small_write(table, response_dir(out) / f"{run_hash}.parquet", compression="lz4",
                  use_dictionary=False, write_statistics=False,
                  column_encoding="BYTE_STREAM_SPLIT")


def read_response(out: Path, run_hash: str) -> dict[str, np.ndarray] | None:
    """A stored response as arrays, or None if it is missing, unreadable or not proven to be
    the response of ``run_hash``: a file that names another run in its metadata (copied or
    swapped, a RunFileWarning says so), or none (written before files named their run),
    is never measured; its run is simulated again instead."""
    path = response_dir(out) / f"{run_hash}.parquet"
    table = _read(path)
    if table is None:
        return None
    owner = (table.schema.metadata or {}).get(RESPONSE_KEY)
    if owner != run_hash.encode():
        if owner is not None:
            warnings.warn(f"{path}: the response of run {owner.decode(errors='replace')}, not "
                          f"of {run_hash}; not measured (a sweep computes the run again)",
                          RunFileWarning, stacklevel=2)
        return None
    return {name: table.column(name).to_numpy() for name in table.column_names}


def read_timeseries(out: Path, run_hash: str) -> dict[str, np.ndarray] | None:
    """A stored time series (``fcomp sweep --timeseries``) as arrays, its run_hash column
    left out, or None if it is missing or unreadable."""
    table = _read(out / "timeseries" / f"{run_hash}.parquet")
    if table is None:
        return None
    return {name: table.column(name).to_numpy() for name in table.column_names
            if name != "run_hash"}


def write_timeseries(out: Path, run_hash: str, data: dict[str, Any],
                     meta: dict[str, Any] | None = None) -> None:
    """One run's time series as ``timeseries/<hash>.parquet``, with a run_hash column so
    that ``pd.read_parquet(out / "timeseries")`` reads them all as one dataset; ``meta``
    (the provenance) goes into its schema metadata."""
    df = pd.DataFrame(data).assign(run_hash=run_hash)
    _atomic_write(_to_table(df, meta), out / "timeseries" / f"{run_hash}.parquet")


#: The formats of a single time series (``fcomp run --timeseries``), by file suffix.
SERIES_SUFFIXES = (".parquet", ".csv", ".mat")


def check_series_path(path: Path) -> None:
    """Refuse a time-series file name whose suffix names no format fcomp writes, or that
    is not valid UTF-8."""
    check_utf8(path)
    if path.suffix.lower() not in SERIES_SUFFIXES:
        raise ParameterError(
            f"--timeseries {path}: unknown file type '{path.suffix}'; allowed: "
            f"{', '.join(SERIES_SUFFIXES)}"
        )


def write_series(path: Path, data: dict[str, Any], meta: dict[str, Any],
                 units: Mapping[str, str] | None = None) -> None:
    """One time series as the suffix of ``path`` says: Parquet (``meta`` in its schema
    metadata, each column's unit in its field metadata, key ``unit``), CSV (a header row,
    then one row per logged sample) or MATLAB (scipy.io.savemat, level 5: each column a
    column vector named as the column, and a struct ``fcomp`` with ``units`` (a struct of
    the columns' units) and ``meta`` (``meta`` as JSON text))."""
    check_series_path(path)
    units = dict(units or {})
    suffix = path.suffix.lower()
    if suffix == ".mat":
        from scipy.io import savemat

        arrays = {name: np.ascontiguousarray(values, dtype=float) for name, values in data.items()}
        info = {"units": {n: units.get(n, "") for n in arrays}, "meta": json.dumps(meta)}
        with atomic_file(path) as fh:
            savemat(fh, {**arrays, "fcomp": info}, oned_as="column", do_compression=True)
        return
    df = pd.DataFrame(data)
    if suffix == ".csv":
        with atomic_file(path) as fh:
            df.to_csv(fh, index=False)
    else:
        table = _to_table(df, meta)
        fields = [f.with_metadata({b"unit": units[f.name].encode()}) if f.name in units else f
                  for f in table.schema]
        _atomic_write(table.cast(pa.schema(fields, metadata=table.schema.metadata)), path)


def write_parquet(path: Path, data: dict[str, Any]) -> None:
    """Columns of equal length as one Parquet file at ``path``, written whole or not at all
    (``fcomp run --timeseries``)."""
    _atomic_write(pa.table({k: np.asarray(v) for k, v in data.items()}), Path(path))


def read_runs(out: Path, hashes: set[str] | None = None,
              expected: Mapping[str, pa.Schema] | None = None) -> pd.DataFrame:
    """All per-run rows under ``out`` (optionally only ``hashes``; with ``expected``, only
    those runs and only files of their schema), streamed file by file.

    Each file is read, turned into Python rows and dropped before the next: a thousand
    one-row Arrow tables held at once cost the driver about 100 MB, their rows about 20 MB
    (docs/performance.md, section 7). A missing number is NaN in its float column, and
    <NA> in the Int64 column of an integer parameter (INT_COLUMNS)."""
    files = sorted(run_dir(out).glob(f"*{RUN_SUFFIX}"))
    if hashes is not None:
        files = [f for f in files if f.stem in hashes]
    if expected is not None:
        files = [f for f in files if f.stem in expected]
    rows: list[dict[str, Any]] = []
    floats: set[str] = set()
    for f in files:
        stored = _stored_row(f, None if expected is None else expected[f.stem])
        if stored is not None:
            rows.append(stored[1])
            floats.update(fl.name for fl in stored[0] if pa.types.is_floating(fl.type))
    df = pd.DataFrame(rows).astype({name: float for name in floats})
    # a run file types a parameter that does not act (null) as float: back to integers
    return df.astype({name: "Int64" for name in INT_COLUMNS if name in df.columns})


def _plain(df: pd.DataFrame) -> pd.DataFrame:
    for col in df.columns:
        if isinstance(df[col].dtype, pd.CategoricalDtype):
            df[col] = df[col].astype(object)
    return df


def write_table(path: Path, df: pd.DataFrame, meta: dict[str, Any]) -> bool:
    """Write a merged table atomically, with fcomp's metadata in the schema; False (and
    nothing written) when the file on disk holds the same table and metadata, wall times
    (VOLATILE_COLUMNS) and the provenance record aside."""
    table = _to_table(df, meta)
    if _same_content(path, table, meta):
        return False
    _atomic_write(table, path)
    return True


def _same_content(path: Path, table: pa.Table, meta: dict[str, Any]) -> bool:
    old = _read(path)
    if old is None:
        return False
    raw = (old.schema.metadata or {}).get(META_KEY)
    if raw is None:
        return False
    drop = [c for c in VOLATILE_COLUMNS if c in table.column_names]
    if old.schema.remove_metadata() != table.schema.remove_metadata():
        return False
    same_rows = old.drop_columns(drop).equals(table.drop_columns(drop))
    lasting = {k: v for k, v in meta.items() if k != "provenance"}
    stored = {k: v for k, v in json.loads(raw).items() if k != "provenance"}
    return same_rows and stored == json.loads(json.dumps(lasting))


def read_table(path: Path) -> tuple[pd.DataFrame, dict[str, Any]]:
    """A merged table and its fcomp metadata; a file that is not a readable fcomp table is
    a ParameterError naming it."""
    check_utf8(path)
    try:
        table = pq.read_table(path)
    except (pa.ArrowInvalid, OSError) as exc:
        raise ParameterError(f"{path}: not a readable Parquet file ({exc})") from None
    raw = (table.schema.metadata or {}).get(META_KEY)
    if raw is None:
        raise ParameterError(f"{path}: not an fcomp result (no '{META_KEY.decode()}' metadata)")
    try:
        meta = json.loads(raw)
    except ValueError:  # not JSON, or not UTF-8
        meta = None
    if not isinstance(meta, dict):
        raise ParameterError(f"{path}: its '{META_KEY.decode()}' metadata is not what fcomp "
                             "writes (not a JSON object)")
    return _plain(table.to_pandas()), meta


def is_complete(path: Path) -> bool:
    """Whether a merged table holds a row for every run of its config (its ``complete``
    metadata, fcomp.sweep.runner.merge; tables that do not say are taken as whole). False after
    a sweep with --only, or one whose run files were lost."""
    try:
        raw = (pq.read_schema(path).metadata or {}).get(META_KEY)
        return json.loads(raw).get("complete", True) is not False
    except (pa.ArrowInvalid, OSError, ValueError, TypeError, AttributeError):
        return True  # not an fcomp table: reading it says so (read_table)


def unreferenced(out: Path, keep: set[str]) -> list[Path]:
    """The per-run files under ``out`` (fcomp.sweep.outdir.RUN_FOLDERS) of runs whose hash is
    not in ``keep``: runs of an older config or fcomp version, which no sweep would reuse;
    and every row file of the former format (runs/*.parquet), which no sweep reads."""
    found = {p for folder in RUN_FOLDERS for p in (out / folder).glob("*.parquet")
             if p.stem not in keep}
    found |= {p for p in run_dir(out).glob(f"*{RUN_SUFFIX}") if p.stem not in keep}
    found |= set(run_dir(out).glob(f"*{FORMER_RUN_SUFFIX}"))
    return sorted(found)


def referenced(out: Path) -> set[str]:
    """The run hashes of a sweep's merged metrics.parquet (every run of its last sweep, and
    the half-step runs of a step check, fcomp.experiment.stepcheck, and the perturbed runs of a
    conditioning check, fcomp.experiment.conditioning)."""
    df, _ = read_table(out / "metrics.parquet")
    hashes = set(df["run_hash"]) if "run_hash" in df else set()
    if CHECK_HASH in df:
        hashes |= {h for h in df[CHECK_HASH] if isinstance(h, str)}
    if CHECK_HASHES in df:
        hashes |= {h for hs in df[CHECK_HASHES] if isinstance(hs, str) for h in hs.split()}
    return hashes


def remove(paths: list[Path], within: Path) -> int:
    """Delete files of the results directory ``within`` (under its lock, fcomp.sweep.outdir.
    locked, and held alone, fcomp.sweep.outdir.Claims.alone); returns the bytes freed. A file
    whose folder leads out of ``within`` (a link) is an OutputError, before any is
    deleted."""
    root = Path(within).resolve()
    for path in paths:
        if not path.parent.resolve().is_relative_to(root):
            raise OutputError(f"{path.parent}: leads to {path.parent.resolve()}, outside the "
                              f"results directory {within}; fcomp deletes nothing there")
    freed = 0
    for path in paths:
        try:
            size = path.stat().st_size
            path.unlink()
        except FileNotFoundError:
            continue
        except OSError as exc:  # a folder not writable, say
            raise OutputError(f"{path}: cannot delete ({exc.strerror or exc})") from None
        freed += size
    return freed
