"""Sweeps: many runs of one scenario over parameters, on local processes or a Dask cluster.

`run_sweep` (runner.py) plans the runs (params.py), runs them on a backend (backends.py) whose
workers keep the FMUs loaded (worker.py), collects one row per run (table.py) and draws the
figure (figures.py). `quadcosim sweep` (quadcosim/cli/sweep.py) is its command; docs/sweeps.md
is the user's page.
"""
