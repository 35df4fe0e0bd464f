"""The generic co-simulation master: it knows no model.

Its sub-packages are layers, each importing only those before it (tests/quadcosim/test_layers.py):

    errors, text, compiled   one-line errors and our warning, aligned text, C sources compiled
    results                  a run's result as data: Result, checks, files, figures, summaries
    fmi                      what an FMU declares, and its instances (FMI 2.0 and 3.0)
    systems                  systems (TOML, SSP), checked against their FMUs, bound to instances
    engine                   algorithms, the compiled kernel, observers, manipulators, execution
    runs                     scenarios, the application library, prepare, Simulation and run
"""
