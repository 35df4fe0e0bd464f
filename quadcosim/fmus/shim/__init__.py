"""The library our pythonfmu FMUs carry in front of pythonfmu 0.7.0's: input interpolation and output
derivatives (fmi2SetRealInputDerivatives, fmi2GetRealOutputDerivatives), which pythonfmu's answers
with fmi2Error, every call refused after an fmi2Fatal (pythonfmu has then released the slave), and
on Linux the Python runtime loaded when the host has none (a host that is not Python).

  shim.c        the library: every fmi2 function forwarded, the two derivative calls checked and
                turned into fmi2SetReal / fmi2GetReal of partner variables
                (quadcosim/fmus/runtime/derivatives.py); in a host without Python, the Python runtime
                loaded first
  build.py      its header from an interface table, compiled per platform, installed into an FMU
  python.py     this interpreter's libpython, home and site-packages: what the shim records and loads
  toolchain.py  the compilers: gcc for linux64, mingw-w64's gcc for win64 (fetched without installing)

Not shipped inside the FMUs (only its compiled library is); quadcosim/fmus/build.py uses it.
"""
