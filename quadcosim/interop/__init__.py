"""Interoperability: what other FMI hosts need to run our FMUs, and the closed loop as one FMU."""
