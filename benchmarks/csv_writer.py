"""The hover recovery's CSV (10 s at 1 ms: 10,001 rows, `time` and the 33 outputs it records)
written by the writer before shortest round-trip floats and by today's, in one invocation.

    python benchmarks/csv_writer.py [--rounds 7] [--out benchmarks/csv_results.json]

- `before`: quadcosim/orchestrator/results/files.py and csv_rows.c as they were at commit BEFORE
  (exact `%.17g` by C, compiled into the cache), read out of git and loaded beside today's package;
- `now`: today's `write_csv` (pyarrow's CSV writer, the shortest text that reads back exactly);
- `python repr`: the same shortest text by Python's `repr` of each float, what a writer without
  pyarrow would cost (rows joined in Python; no file layout of its own, for the time only).

Each writer writes the same Result into a temporary folder, the three taking turns for `rounds`
rounds; the best round of each counts. Also measured: `import pyarrow.csv` in a fresh process
after numpy (what the first CSV of a process pays on top), best of `rounds`, and the file sizes.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import quadcosim
from quadcosim.orchestrator.results import files
from quadcosim.orchestrator.results.result import Result

#: The last commit with the %.17g writer.
BEFORE = "7c8c87a"
REPO = Path(__file__).resolve().parent.parent


def writer_before(folder: Path):
    """`write_csv` of commit BEFORE, loaded as a module of today's results package."""
    for name in ("files.py", "csv_rows.c"):
        source = f"{BEFORE}:quadcosim/orchestrator/results/{name}"
        text = subprocess.run(
            ["git", "-C", str(REPO), "show", source], capture_output=True, check=True
        ).stdout
        (folder / name).write_bytes(text)
    spec = importlib.util.spec_from_file_location(
        "quadcosim.orchestrator.results.files_before", folder / "files.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module._csv_library() is not None, "csv_rows.c did not build"
    return module.write_csv


def write_repr(result: Result, path: Path) -> Path:
    """Every value by Python's repr, rows joined in Python."""
    columns = [result.time.tolist(), *(v.tolist() for v in result.columns.values())]
    with open(path, "w") as f:
        f.write(",".join(["time", *result.columns]) + "\n")
        f.writelines(",".join(map(repr, row)) + "\n" for row in zip(*columns))
    return path


def import_seconds(rounds: int) -> float:
    """`import pyarrow.csv` after numpy, in a fresh process [s], best of `rounds`."""
    code = "import time, numpy; t = time.perf_counter(); import pyarrow.csv; print(time.perf_counter() - t)"
    command = [sys.executable, "-c", code]
    runs = (subprocess.run(command, capture_output=True, text=True, check=True) for _ in range(rounds))
    return min(float(done.stdout) for done in runs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--out", default=str(Path(__file__).with_name("csv_results.json")))
    args = parser.parse_args()
    result = quadcosim.run("hover-recovery")
    with tempfile.TemporaryDirectory() as scratch:
        scratch = Path(scratch)
        (scratch / "before").mkdir()
        writers = {
            "before": writer_before(scratch / "before"),
            "now": files.write_csv,
            "python repr": write_repr,
        }
        seconds = {name: [] for name in writers}
        sizes = {}
        for _ in range(args.rounds):
            for name, write in writers.items():
                path = scratch / f"{name}.csv"
                began = time.perf_counter()
                write(result, path)
                seconds[name].append(time.perf_counter() - began)
                sizes[name] = path.stat().st_size
        same = all(
            (files.load_csv(scratch / "before.csv")[k] == files.load_csv(scratch / "now.csv")[k]).all()
            for k in ["time", *result.columns]
        )
    best = {name: min(s) for name, s in seconds.items()}
    document = {
        "what": f"the hover recovery's CSV: {len(result.time)} rows, {len(result.columns) + 1} columns",
        "before_commit": BEFORE,
        "best_s": best,
        "now_over_before": best["now"] / best["before"],
        "python_repr_over_before": best["python repr"] / best["before"],
        "import_pyarrow_csv_s": import_seconds(args.rounds),
        "bytes": sizes,
        "same_values_read_back": bool(same),
        "rounds_s": seconds,
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "versions": files.versions() | {"pyarrow": __import__("pyarrow").__version__},
    }
    Path(args.out).write_text(json.dumps(document, indent=2) + "\n")
    for name, s in best.items():
        print(f"{name:12s} {s * 1e3:7.1f} ms  {sizes[name] / 1e6:5.2f} MB  {s / best['before']:5.2f}x before")
    print(f"import pyarrow.csv {document['import_pyarrow_csv_s'] * 1e3:.1f} ms; same values: {same}")


if __name__ == "__main__":
    main()
