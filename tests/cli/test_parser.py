"""The command line as a new user meets it: `--version`, bare `quadcosim`, help texts with their
defaults, and README.md's command table, which must name every command and option the parser has
(and no other)."""

from __future__ import annotations

import re
from importlib.metadata import version
from pathlib import Path

import pytest

from quadcosim.cli.cli_page import arguments, commands
from tests.cli.test_cli import quadcosim

ROOT = Path(__file__).resolve().parents[2]


def test_version_and_bare_quadcosim():
    done = quadcosim("--version")
    assert done.returncode == 0 and done.stdout.strip() == f"quadcosim {version('quadcosim')}"
    bare = quadcosim()
    assert bare.returncode == 0 and bare.stderr == ""
    listed = set(re.findall(r"^    (\S+)", bare.stdout, re.MULTILINE))
    assert set(commands()) <= listed, bare.stdout  # every command, with its one line


@pytest.mark.parametrize("name", sorted(commands()))
def test_every_argument_has_help_that_gives_its_default(name):
    for action in arguments(commands()[name]):
        what = f"{name} {'/'.join(action.option_strings) or action.metavar or action.dest}"
        assert action.help, f"{what}: no help text"
        takes_value = action.option_strings and action.nargs != 0
        if takes_value and not action.required:
            assert "default" in action.help, f"{what}: the help does not say the default: {action.help!r}"


def readme_rows() -> list[str]:
    """The first cells of README.md's command table, RUN OPTIONS spelt out."""
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## Command line") :]
    section = section[: section.index("\n## ", 3)]
    run_options = re.search(r"RUN OPTIONS are .*?:\n`([^`]+)`", section, re.DOTALL).group(1)
    cells = re.findall(r"^\| `(quadcosim [^`]*)` \|", section, re.MULTILINE)
    return [cell.replace("[RUN OPTIONS]", run_options).replace("\\|", "|") for cell in cells]


def test_the_readme_command_table_is_the_parser():
    rows = readme_rows()
    by_command: dict[str, set[str]] = {}
    for row in rows:
        words = row.split()
        by_command.setdefault(words[1], set()).update(re.findall(r"--[a-z0-9][a-z0-9-]*", row))
        by_command[words[1]] |= {w for w in words[2:] if not w.startswith(("[", "--")) and w != "..."}
    assert set(by_command) == set(commands()), "README.md's command table lists other commands"
    for name, parser in commands().items():
        options = {s for a in arguments(parser) for s in a.option_strings if s.startswith("--")}
        positionals = {a.metavar for a in arguments(parser) if not a.option_strings}
        named = by_command[name]
        assert {w for w in named if w.startswith("--")} == options, f"`{name}`'s options in README.md"
        assert positionals <= named, f"`{name}`'s {positionals - named} not in README.md"
