"""Sweeps: many runs of one scenario over parameters, on local processes or a Dask cluster.

`quadcosim sweep` (sweep/cli.py) plans the runs (params.py), runs them on a backend (backends.py)
whose workers keep the FMUs loaded (worker.py), collects one row per run (table.py) and draws the
figure (figures.py); runner.py ties these together. docs/sweeps.md is the user's page.
"""
