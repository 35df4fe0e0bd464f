"""The stepping engine: master algorithms, the compiled kernel, observers, manipulators, the execution."""
