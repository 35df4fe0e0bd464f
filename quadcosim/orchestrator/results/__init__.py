"""A run's result as data (no FMI code): Result, its outcome, checks, files, figures and summaries."""
