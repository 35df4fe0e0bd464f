"""The two kinds of failure the orchestrator reports, each as one line that names what is wrong."""


class UserError(ValueError):
    """A mistake in what the user gave (file, name, value, wiring): the CLI exits 2 with the message."""


class RunError(RuntimeError):
    """A run that failed after it started (an FMU answered Discard, Error or Fatal): exit 1."""
