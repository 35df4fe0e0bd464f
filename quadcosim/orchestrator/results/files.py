"""A result's files: NAME.csv (every column), NAME.json (settings, figures, checks, units), NAME.png,
and NAME.parquet when asked.

The CSV's first column is `time` [s], then one column per output named `instance.variable`,
every number with 17 significant digits (a float64 reads back exactly; an integer beyond 2**53, of
an FMI 3.0 Int64 or UInt64, digit for digit), every String quoted ("" for a quote inside), and
so is a column name with a comma (an element of an FMI 3.0 matrix, `m[1,2]`).
`load_csv` reads one back.

The numbers are written as `"%.17g" % value` writes them, by quadcosim/orchestrator/results/csv_rows.c (a tenth of
the time), compiled on first use into the per-user cache like the stepping kernel; without a C
compiler, by Python's own formatting. Both give the same bytes as numpy.savetxt with "%.17g".
"""

from __future__ import annotations

import csv
import ctypes
import functools
import io
import json
import os
import platform
import sys
from pathlib import Path

import numpy as np

from ..errors import UserError
from .result import Result

#: Digits written per value: enough for a float64 to read back exactly.
CSV_FORMAT = "%.17g"
#: Rows formatted at a time.
_CHUNK = 4096
#: Characters of one value at most, its separator included ("-2.2250738585072014e-308,").
_WIDTH = 25


def versions() -> dict[str, str]:
    """Versions of the software a run used."""
    return dict(_versions())


@functools.cache
def _versions() -> dict[str, str]:
    """versions(), looked up once per process (importlib.metadata takes milliseconds)."""
    from importlib import metadata

    result = {"python": sys.version.split()[0], "platform": platform.platform()}
    for package in ("quadcosim", "fmpy", "pythonfmu", "numpy"):
        try:
            result[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            result[package] = "not installed"
    return result


def write_csv(result: Result, path: Path) -> Path:
    """The columns as CSV (`time` first), into a new file that then replaces `path` (a reader
    sees the old file or the new one; and on a file system that discards freed blocks, as here,
    truncating the old file in place cost more than writing a new one)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    new = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(new, "w", newline="") as f:
            _write_rows(result, f)
        os.replace(new, path)
    finally:
        new.unlink(missing_ok=True)
    return path


def _write_rows(result: Result, f: io.TextIOWrapper) -> None:
    """The header and the rows, block by block."""
    names = list(result.columns)
    texts = {k for k, name in enumerate(names, start=1) if result.columns[name].dtype == object}
    wide = {k for k, name in enumerate(names, start=1) if _wide(result.columns[name])}  # FMI 3.0's 64-bit
    f.write(",".join(_quoted(n) if "," in n or '"' in n else n for n in ["time", *names]) + "\n")
    buffer = np.empty(_WIDTH * min(len(result.time), _CHUNK) * (len(names) + 1) + 1, np.uint8)
    for start in range(0, len(result.time), _CHUNK):
        rows = slice(start, start + _CHUNK)
        if not texts and not wide:
            table = np.empty((len(result.time[rows]), len(names) + 1))
            table[:, 0] = result.time[rows]
            for k, name in enumerate(names, start=1):
                table[:, k] = result.columns[name][rows]
            f.flush()  # the header and earlier rows, before these bytes
            f.buffer.write(csv_rows(table, buffer))
            continue
        columns = [result.time[rows], *(result.columns[name][rows] for name in names)]
        for row in zip(*columns):
            cells = (
                _quoted(v) if k in texts else str(v) if k in wide else CSV_FORMAT % float(v)
                for k, v in enumerate(row)
            )
            f.write(",".join(cells) + "\n")


def csv_rows(table: np.ndarray, buffer: np.ndarray | None = None) -> bytes | memoryview:
    """The rows of a float64 table as CSV lines (ASCII), every value `"%.17g" % value`;
    `buffer`: bytes to format in, reused from table to table (_WIDTH per value, plus one)."""
    library = _csv_library()
    if library is None:
        return python_csv_rows(table)
    table = np.ascontiguousarray(table, dtype=np.float64)
    if buffer is None or len(buffer) <= _WIDTH * table.size:
        buffer = np.empty(_WIDTH * table.size + 1, np.uint8)
    written = library.qc_csv_rows(table.ctypes.data, table.shape[0], table.shape[1], buffer.ctypes.data)
    return buffer[:written].data


def python_csv_rows(table: np.ndarray) -> bytes:
    """`csv_rows` by Python's formatting (without a C compiler): the same bytes."""
    line = ",".join([CSV_FORMAT] * table.shape[1]) + "\n"
    return ((line * len(table)) % tuple(table.ravel().tolist())).encode("ascii")


@functools.cache
def _csv_library():
    """quadcosim/orchestrator/results/csv_rows.c loaded (compiled on first use), or None when it cannot be built."""
    from ..compiled import build_library

    try:
        library = ctypes.CDLL(str(build_library(Path(__file__).with_name("csv_rows.c"))))
    except OSError:
        return None
    function = library.qc_csv_rows
    function.argtypes = [ctypes.c_void_p, ctypes.c_int64, ctypes.c_int64, ctypes.c_void_p]
    function.restype = ctypes.c_int64
    return library


def _wide(values: np.ndarray) -> bool:
    """Integers a float64 does not hold exactly (beyond 2**53): written digit for digit."""
    if values.dtype.kind not in "iu" or not len(values):
        return False
    return float(np.abs(values.astype(float)).max()) > 2.0**53


def _quoted(text: str) -> str:
    return '"' + text.replace('"', '""') + '"'


def write_parquet(result: Result, path: Path) -> Path:
    """The columns as a Parquet table (`time` first), with each column's unit in its metadata."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise UserError("Parquet needs pyarrow: pip install 'quadcosim[parquet]'") from None
    fields = [pa.field("time", pa.float64(), metadata={"unit": "s"})]
    arrays = [pa.array(result.time)]
    for name, values in result.columns.items():
        array = pa.array(values.tolist() if values.dtype == object else values)
        unit = result.units.get(name)
        fields.append(pa.field(name, array.type, metadata={"unit": unit} if unit else None))
        arrays.append(array)
    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.Table.from_arrays(arrays, schema=pa.schema(fields)), path)
    return path


def write_json(result: Result, path: Path) -> Path:
    """`settings`, `figures`, the checks' results, the unit of every column and, when there are
    any, the run's warnings and, when asked, the error estimate."""
    document = {
        "settings": result.settings,
        "figures": result.figures,
        "checks": [c.as_dict() for c in result.checks],
        "units": result.units,
    }
    if result.warnings:
        document["warnings"] = result.warnings
    if result.error_estimate:
        document["error_estimate"] = result.error_estimate
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(document, indent=2, default=str) + "\n")
    return path


def save(result: Result, folder: Path, plot: bool = True, parquet: bool = False) -> dict[str, Path]:
    """NAME.csv, NAME.json, with `parquet` NAME.parquet and (with `plot`, when anything was
    recorded) NAME.png in `folder`."""
    files = {
        "csv": write_csv(result, folder / f"{result.name}.csv"),
        "json": write_json(result, folder / f"{result.name}.json"),
    }
    if parquet:
        files["parquet"] = write_parquet(result, folder / f"{result.name}.parquet")
    if plot and len(result.time):
        result.plot(folder / f"{result.name}.png")
        files["png"] = folder / f"{result.name}.png"
    return files


def load_csv(path: str | Path) -> dict[str, np.ndarray]:
    """The columns of a result CSV by name (`time` first): numbers as float64, Strings as str."""
    path = Path(path)
    with open(path, newline="") as f:
        header = next(csv.reader([f.readline().strip()]))
        body = f.read()
    if not body:  # the header alone: the run failed before its first point
        return {name: np.zeros(0) for name in header}
    if '"' not in body:
        data = np.loadtxt(io.StringIO(body), delimiter=",", ndmin=2)
        return {name: data[:, k] for k, name in enumerate(header)}
    rows = list(csv.reader(io.StringIO(body)))
    quoted = {k for k, cell in enumerate(body.splitlines()[0].split(",")) if cell.startswith('"')}
    return {
        name: np.array([row[k] for row in rows], object)
        if k in quoted
        else np.array([float(row[k]) for row in rows])
        for k, name in enumerate(header)
    }
