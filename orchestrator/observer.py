"""Observers: they watch the slaves at every communication point and never change anything."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from .slave import Slave

#: Digits written per value: enough for a float64 to read back exactly.
CSV_FORMAT = "%.17g"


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

    At each communication point the values go into a preallocated numpy block of `chunk_rows`
    rows; a full block is appended, as raw float64, to an unnamed spool file beside the CSV, so
    memory stays bounded on long runs and the stepping loop formats no text. `finish` (also after
    a failed run) writes the CSV from the spool, block by block: formatting a row of 41 values
    with 17 digits costs about 25 us, more than the rest of the master's work in a step. The first
    column is `time` [s].
    """

    def __init__(self, path: str | Path, chunk_rows: int = 4096):
        self.path = Path(path)
        self.chunk_rows = chunk_rows
        self.columns: list[str] = ["time"]
        self.rows_written = 0  # rows spooled so far
        self._file = None
        self._spool = None

    def start(self, slaves: list[Slave], t: float) -> None:
        spans, col = [], 1
        for slave in slaves:
            for batch in slave.outputs:
                self.columns += [f"{slave.name}.{name}" for name in batch.names]
                spans.append((slice(col, col + batch.n), np.ctypeslib.as_array(batch.values)))
                col += batch.n
        self._spans = tuple(spans)
        self._block = np.empty((self.chunk_rows, col))
        self._row = 0
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "w", newline="")
        self._file.write(",".join(self.columns) + "\n")
        self._spool = tempfile.TemporaryFile(dir=self.path.parent, prefix=f".{self.path.name}-")

    def observe(self, t: float) -> None:
        row = self._block[self._row]
        row[0] = t
        for span, values in self._spans:
            row[span] = values
        self._row += 1
        if self._row == self.chunk_rows:
            self._spool_block()

    def _spool_block(self) -> None:
        self._block[: self._row].tofile(self._spool)
        self.rows_written += self._row
        self._row = 0

    def finish(self) -> None:
        if self._file is None:  # never started (the run failed before its first point): header only
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.path.write_text(",".join(self.columns) + "\n")
            return
        try:
            last = self._block[: self._row]
            self._spool.seek(0)
            for _ in range(self.rows_written // self.chunk_rows):
                block = np.fromfile(self._spool, count=self._block.size).reshape(self._block.shape)
                np.savetxt(self._file, block, fmt=CSV_FORMAT, delimiter=",")
            np.savetxt(self._file, last, fmt=CSV_FORMAT, delimiter=",")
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
