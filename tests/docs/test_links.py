"""The docs cite only what the repository has.

Read: README.md and docs/*.md (all their text), the .toml files, and the docstrings and comments
of every .py file of the repository's folders. A citation is

- a path that begins with one of the repository's top-level folders (`orchestrator/run.py`,
  `quadrotor/scenarios/*.toml`, `fmus/interface/<fmu>.py`): it must exist (a wildcard must match
  something, a `<placeholder>` needs the folder before it);
- in a page, a backticked file name (`execution.py`, `model.md`): some file of that name must exist;
  and a link target, relative to the page;
- a dotted name `quadcosim.sub.module[.name]`: the module must exist, and the name after it must
  be defined in it (or be a module below it).

And nothing may cite the steering folder `shared/` or the design files kept there, which are not
in the repository: the repository's own pages say it (docs/model.md, docs/fmu-variables.md,
docs/orchestrator.md, ...).
"""

from __future__ import annotations

import ast
import io
import re
import tokenize
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
#: The repository's top-level folders that hold what a doc may cite.
TOP = ("benchmarks", "docs", "quadcosim", "tests", ".ci")

_TOPS = "|".join(map(re.escape, TOP))
_PATH = re.compile(r"(?<![\w./$<>{}-])((?:" + _TOPS + r")/[\w./*<>{}-]*)")
_BARE = re.compile(r"`([\w-]+\.(?:py|md|toml))`")
_LINK = re.compile(r"\]\(([^)#\s]+)")
_DOTTED = re.compile(r"(?<![\w.])quadcosim(?:\.\w+)+")
_FORBIDDEN = re.compile(r"(?<![\w.-])shared/|\b(?:INTERFACES|MODEL|ARCHITECTURE|DEVELOPERS)\.md\b")
_DOCSTRING = re.compile(r"^[rbuRBUfF]*('''|\"\"\")")


def pages() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def sources() -> list[Path]:
    """The .py and .toml files of the repository's folders (and pyproject.toml), but this one."""
    found = [ROOT / "pyproject.toml"]
    for top in TOP:
        found += [
            p
            for p in sorted((ROOT / top).rglob("*"))
            if p.suffix in (".py", ".toml") and "__pycache__" not in p.parts and p != Path(__file__).resolve()
        ]
    return found


def prose(path: Path) -> str:
    """What a file says to a reader: a page's or a .toml's text, a .py file's docstrings and comments."""
    text = path.read_text(encoding="utf-8")
    if path.suffix != ".py":
        return text
    kept = []
    for token in tokenize.generate_tokens(io.StringIO(text).readline):
        docstring = token.type == tokenize.STRING and _DOCSTRING.match(token.string)
        if token.type == tokenize.COMMENT or docstring:
            kept.append(token.string)
    return "\n".join(kept)


def _path_exists(cited: str) -> bool:
    if "<" in cited or "{" in cited:
        return (ROOT / re.split(r"[<{]", cited)[0].rpartition("/")[0]).is_dir()
    if "*" in cited:
        return any(ROOT.glob(cited))
    return (ROOT / cited).exists()


def _module_file(module: str) -> Path | None:
    """The source (or folder) of a dotted module of ours (`quadcosim.orchestrator.runs.run`), or None."""
    base = ROOT.joinpath(*module.split("."))
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return base if base.is_dir() else None  # a folder of data files (components/data)


def _defined(name: str, module: Path) -> bool:
    """`name` is defined at the top of `module` (def, class, assignment, import)."""
    for node in ast.parse(module.read_text(encoding="utf-8")).body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) and node.name == name:
            return True
        targets = node.targets if isinstance(node, ast.Assign) else [getattr(node, "target", None)]
        if any(isinstance(t, ast.Name) and t.id == name for t in targets):
            return True
        if isinstance(node, (ast.Import, ast.ImportFrom)) and any(
            (a.asname or a.name).split(".")[0] == name for a in node.names
        ):
            return True
        if any(isinstance(t, ast.Name) and t.id == "_API" for t in targets):
            if name in ast.literal_eval(node.value):  # quadcosim/__init__.py: names imported on first use
                return True
    return False


def _dotted_exists(dotted: str) -> bool:
    parts = dotted.split(".")
    for size in range(len(parts), 0, -1):
        module = _module_file(".".join(parts[:size]))
        if module is not None:
            return size == len(parts) or module.is_file() and _defined(parts[size], module)
    return False


def problems(path: Path, names: set[str]) -> list[str]:
    """Every citation in `path` of something the repository does not have."""
    text = prose(path)
    found = [f"cites {m.group(0)!r}, which is not in the repository" for m in _FORBIDDEN.finditer(text)]
    for match in _PATH.finditer(text):
        cited = match.group(1).rstrip(".,:;")
        if not _path_exists(cited):
            found.append(f"cites {cited}, which does not exist")
    for match in _DOTTED.finditer(text):
        if not _dotted_exists(match.group(0).rstrip(".")):
            found.append(f"names {match.group(0)}, which does not exist")
    if path.suffix == ".md":
        found += [f"names `{m}`: no such file" for m in _BARE.findall(text) if m not in names]
        for target in _LINK.findall(text):
            elsewhere = "://" in target or target.startswith("mailto:")
            if not elsewhere and not (path.parent / target).exists():
                found.append(f"links {target}, which does not exist")
    return found


@pytest.fixture(scope="module")
def names() -> set[str]:
    """The name of every file and folder of the repository (for backticked bare names)."""
    skip = {".git", ".venv", "__pycache__", "node_modules"}
    return {p.name for p in ROOT.rglob("*") if not skip & set(p.relative_to(ROOT).parts)}


@pytest.mark.parametrize("page", [p.relative_to(ROOT).as_posix() for p in pages()])
def test_a_page_cites_only_what_the_repository_has(page, names):
    found = problems(ROOT / page, names)
    assert not found, f"{page}: " + "; ".join(found)


def test_docstrings_comments_and_toml_files_cite_only_what_the_repository_has(names):
    found = [f"{p.relative_to(ROOT)}: {line}" for p in sources() for line in problems(p, names)]
    assert not found, "\n".join(found)


def test_the_checker_sees_a_stale_citation(tmp_path, names):
    page = tmp_path / "page.md"
    stale = "see " + "quadcosim/orchestrator/cli.py, `sweep_cli.py`, quadcosim.orchestrator.cli, "
    stale += "[x](nowhere.md), "
    design = "shared" + "/design/" + "INTERFACES" + ".md"
    fine = "`quadcosim/orchestrator/runs/run.py`, docs/*.md, quadcosim.run"
    page.write_text(f"{stale}{design}; fine: {fine}\n")
    assert len(problems(page, names)) == 6, problems(page, names)
