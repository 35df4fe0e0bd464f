"""The performance benchmark of issue 7: `python benchmarks/run.py` (docs/performance.md)."""
