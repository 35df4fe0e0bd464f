"""Verification: the monolithic reference solution, convergence studies and the reproduction report."""
