"""The propulsion as a native FMI 2.0 co-simulation FMU in C (PropulsionNative.fmu); see build.py."""
