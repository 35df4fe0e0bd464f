"""The quadrotor of Norouzi Ghazbi et al. in plain Python: no FMI, floats and `math`.

Modules use relative imports only, so the package can be shipped inside an FMU under a
unique name (see quadcosim/fmus/build.py).
"""
