"""Write the generated reference pages: `python -m quadcosim.cli.reference [ROOT]`.

docs/cli.md comes from the parser (quadcosim/cli/cli_page.py), docs/api.md from the docstrings
and signatures of `quadcosim.__all__` (quadcosim/cli/api_page.py). tests/docs/test_reference.py
regenerates both in memory and fails, naming this command, when a committed page differs.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

from . import api_page, cli_page

#: The command that rewrites the pages, as a failing test names it.
COMMAND = "python -m quadcosim.cli.reference"
#: Each generated page (relative to the repository) -> the function that makes its text.
PAGES: dict[str, Callable[[], str]] = {"docs/cli.md": cli_page.page, "docs/api.md": api_page.page}


def write(root: Path) -> list[Path]:
    """Write every generated page under `root`.

    Parameters:
        root: the repository's folder (the one holding docs/).

    Returns:
        The pages written, whether or not they changed.
    """
    written = []
    for name, make in PAGES.items():
        path = root / name
        path.write_text(make(), encoding="utf-8")
        written.append(path)
    return written


def stale(root: Path) -> list[str]:
    """The generated pages under `root` that differ from what the code makes now.

    Parameters:
        root: the repository's folder (the one holding docs/).

    Returns:
        One line per page that is missing or out of date, naming the command that rewrites it.
    """
    found = []
    for name, make in PAGES.items():
        path = root / name
        if not path.is_file() or path.read_text(encoding="utf-8") != make():
            found.append(f"{name} is not what the code makes now: run `{COMMAND}` and commit it")
    return found


def main(argv: list[str] | None = None) -> int:
    """The command: write the pages under the repository given (default: this checkout's).

    Parameters:
        argv: [ROOT] (default: the command line's arguments).

    Returns:
        The exit status, 0.
    """
    args = sys.argv[1:] if argv is None else argv
    root = Path(args[0]) if args else Path(__file__).resolve().parents[2]
    for path in write(root):
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
