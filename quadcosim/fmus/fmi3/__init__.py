"""Our blocks as FMI 3.0 co-simulation FMUs (pythonfmu3): the FMI 2.0 slave behind an FMI 3.0 face.

  block.py        Block: a pythonfmu3 slave that holds one instance of an FMU's FMI 2.0 slave class
                  (quadcosim/fmus/slaves/) and answers every FMI 3.0 call with that slave's own method, so
                  the physics, the checks, the state and the messages are those of the FMI 2.0
                  FMU, value for value
  description.py  the FMI 3.0 modelDescription, written from the FMI 2.0 slave's complete one

The slave classes are written against pythonfmu 0.7.0's Fmi2Slave, so an FMI 3.0 FMU carries
pythonfmu 0.7.0's Python sources beside pythonfmu3's (quadcosim/fmus/build.py). Shipped inside the FMI 3.0
FMUs only, as `_quadcosim_<fmu>3_<hash>.fmus.fmi3`; docs/fmus.md lists pythonfmu3's pitfalls.
"""
