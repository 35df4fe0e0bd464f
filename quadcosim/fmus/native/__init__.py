"""The three blocks as native FMI 2.0 co-simulation FMUs in C (PropulsionNative.fmu,
RigidBodyNative.fmu, ControllerNative.fmu), generated from their interface tables; see build.py."""
