"""Runs: scenarios, the application library, run() and the Simulation you step yourself."""
