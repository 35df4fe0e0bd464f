"""Observers: they watch the slaves at every communication point and never change anything."""

from __future__ import annotations

import struct
import tempfile
from pathlib import Path

import numpy as np

from .slave import Slave

#: Digits written per value: enough for a float64 to read back exactly.
CSV_FORMAT = "%.17g"
_TIME = struct.Struct("=d")


class Observer:
    """Called by the execution: `start` once, `observe` at every communication point, `finish` once."""

    def start(self, slaves: list[Slave], t: float) -> None:
        pass

    def observe(self, t: float) -> None:
        pass

    def finish(self) -> None:
        pass


class Recorder(Observer):
    """Every output of every instance, named `instance.variable`, recorded to a CSV file.

    At each communication point the output buffers' bytes (float64 Reals, int32 Integers and
    Booleans, as the FMI calls left them) are copied, with the time, into one row of a
    preallocated block of `chunk_rows` rows: one slice assignment per buffer, about 1 us a row. A
    full block is appended to an unnamed spool file beside the CSV, so memory stays bounded on
    long runs and the stepping loop formats no text. `finish` (also after a failed run) writes
    the CSV from the spool, block by block, every value as a float64: formatting a row of 41
    values with 17 digits costs about 25 us, more than the rest of the master's work in a step.
    The first column is `time` [s].
    """

    def __init__(self, path: str | Path, chunk_rows: int = 4096):
        self.path = Path(path)
        self.chunk_rows = chunk_rows
        self.columns: list[str] = ["time"]
        self.rows_written = 0  # rows spooled so far
        self._file = None
        self._spool = None

    def start(self, slaves: list[Slave], t: float) -> None:
        fields, buffers = [("time", np.float64)], []
        for slave in slaves:
            for batch in slave.outputs:
                self.columns += [f"{slave.name}.{name}" for name in batch.names]
                fields.append((f"b{len(buffers)}", np.dtype(batch.values._type_), (batch.n,)))
                buffers.append(memoryview(batch.values).cast("B"))
        self._row_type = np.dtype(fields)  # packed: the fields' bytes follow one another
        offsets = [self._row_type.fields[name][1] for name, *_ in fields[1:]]
        self._parts = tuple((b, offset, offset + b.nbytes) for b, offset in zip(buffers, offsets))
        self._block = bytearray(self.chunk_rows * self._row_type.itemsize)
        self._rows = memoryview(self._block)
        self._row = 0
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "w", newline="")
        self._file.write(",".join(self.columns) + "\n")
        self._spool = tempfile.TemporaryFile(dir=self.path.parent, prefix=f".{self.path.name}-")

    def observe(self, t: float) -> None:
        rows, base = self._rows, self._row * self._row_type.itemsize
        _TIME.pack_into(rows, base, t)
        for values, start, end in self._parts:
            rows[base + start : base + end] = values
        self._row += 1
        if self._row == self.chunk_rows:
            self._spool.write(rows)
            self.rows_written += self._row
            self._row = 0

    def _write_csv(self, rows: np.ndarray) -> None:
        table = np.empty((len(rows), len(self.columns)))
        table[:, 0] = rows["time"]
        col = 1
        for name in self._row_type.names[1:]:
            n = self._row_type.fields[name][0].shape[0]
            table[:, col : col + n] = rows[name]
            col += n
        np.savetxt(self._file, table, fmt=CSV_FORMAT, delimiter=",")

    def finish(self) -> None:
        if self._file is None:  # never started (the run failed before its first point): header only
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.path.write_text(",".join(self.columns) + "\n")
            return
        try:
            self._spool.seek(0)
            for _ in range(self.rows_written // self.chunk_rows):
                self._write_csv(np.fromfile(self._spool, dtype=self._row_type, count=self.chunk_rows))
            self._write_csv(np.frombuffer(self._block, dtype=self._row_type, count=self._row))
            self.rows_written += self._row
            self._row = 0
        finally:
            self._spool.close()
            self._file.close()
            self._file = self._spool = None


class Progress(Observer):
    """Reports the fraction of simulated time done to `report(fraction)`, about `updates` times."""

    def __init__(self, report, start: float, stop: float, updates: int = 200):
        self.report = report
        self.start_time, self.span = start, max(stop - start, 1e-300)
        self.every = (stop - start) / updates
        self.next = start

    def observe(self, t: float) -> None:
        if t >= self.next:
            self.report(min(1.0, (t - self.start_time) / self.span))
            self.next = t + self.every
