"""docs/own-fmus.md runs: in an empty folder with the page's FMUs and files, its ```bash commands and
```python cells, in order, print what the page shows (numbers and spacing aside)."""

from __future__ import annotations

import contextlib
import io
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import quadcosim.quadrotor
from tests.docs.test_python_api import shape
from tests.support import c_fmus

pytestmark = pytest.mark.slow  # runs the page's commands and cells

PAGE = Path(__file__).resolve().parents[2] / "docs" / "own-fmus.md"
#: The built-in scenarios' folder, which a warning about one names: `...` on the page.
SCENARIOS = Path(quadcosim.quadrotor.__file__).parent / "scenarios"
_FENCE = re.compile(r"^```(\w*)\n(.*?)^```\n", re.MULTILINE | re.DOTALL)


def blocks() -> list[tuple[str, str, str | None]]:
    """(language, code, the ```text block right after it or None), in page order."""
    text = PAGE.read_text()
    found = list(_FENCE.finditer(text))
    result = []
    for k, block in enumerate(found):
        after = found[k + 1] if k + 1 < len(found) else None
        shown = None
        if after is not None and after.group(1) == "text" and not text[block.end() : after.start()].strip():
            shown = after.group(2)
        result.append((block.group(1), block.group(2), shown))
    return result


@pytest.fixture()
def folder(tmp_path, monkeypatch):
    """The example's folder: the three FMUs in my-fmus/, pair.toml and pair-run.toml from the page."""
    for build in (c_fmus.build_terminator, c_fmus.build_types, c_fmus.build_motors):
        build(tmp_path / "my-fmus")
    tomls = [code for language, code, _ in blocks() if language == "toml"]
    (tmp_path / "pair.toml").write_text(next(code for code in tomls if 'name = "pair"' in code))
    (tmp_path / "pair-run.toml").write_text(next(code for code in tomls if 'system = "pair.toml"' in code))
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_the_commands_and_cells_print_what_the_page_shows(folder):
    namespace: dict = {"__name__": "own_fmus_page"}
    ran = 0
    for language, code, shown in blocks():
        if language == "bash":
            env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
            done = subprocess.run(["bash", "-ec", code], capture_output=True, text=True, env=env)
            assert done.returncode == 0, f"{code}\n{done.stdout}\n{done.stderr}"
            printed = done.stdout.replace(str(SCENARIOS), "...")
        elif language == "python":
            out = io.StringIO()
            with contextlib.redirect_stdout(out):
                exec(compile(code, PAGE.name, "exec"), namespace)
            printed = out.getvalue()
        else:
            continue
        ran += 1
        if shown is not None:
            assert shape(printed) == shape(shown), f"docs/own-fmus.md: {code}\nnow prints\n{printed}"
    assert ran >= 7
    assert (folder / "pair-again-fmus" / "Types.fmu").is_file()
