"""Observers: they watch the slaves at every communication point and never change anything."""

from __future__ import annotations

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
    """Every output of every instance, named `instance.variable`, streamed to a CSV file.

    Rows go into a preallocated numpy block of `chunk_rows` rows; a full block is appended to the
    file, so memory stays bounded on long runs. The first column is `time` [s].
    """

    def __init__(self, path: str | Path, chunk_rows: int = 4096):
        self.path = Path(path)
        self.chunk_rows = chunk_rows
        self.columns: list[str] = ["time"]
        self.rows_written = 0
        self._file = None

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

    def observe(self, t: float) -> None:
        row = self._block[self._row]
        row[0] = t
        for span, values in self._spans:
            row[span] = values
        self._row += 1
        if self._row == self.chunk_rows:
            self._flush()

    def _flush(self) -> None:
        if self._row:
            np.savetxt(self._file, self._block[: self._row], fmt=CSV_FORMAT, delimiter=",")
            self.rows_written += self._row
            self._row = 0

    def finish(self) -> None:
        if self._file is None:  # never started (the run failed before its first point): header only
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.path.write_text(",".join(self.columns) + "\n")
            return
        self._flush()
        self._file.close()
        self._file = None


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
