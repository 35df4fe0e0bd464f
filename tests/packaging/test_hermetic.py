"""The test suite needs no network and changes nothing on the system: no file of tests/ runs a
package manager or a fetcher, downloads with pip, installs from an index, imports an HTTP client,
or calls the project's own downloader. Read from the source, so a test that would download is
caught before it runs, wherever it is run."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parents[1]
#: Programs that install into the system or fetch from the network.
PROGRAMS = {"apt", "apt-get", "apt-cache", "aptitude", "dpkg", "curl", "wget"}
#: Modules whose import means talking HTTP (or FTP) to some host.
CLIENTS = {"urllib.request", "urllib3", "requests", "httpx", "aiohttp", "http.client", "ftplib"}
#: The project's functions that download (quadcosim/fmus/shim/toolchain.py).
DOWNLOADERS = {"fetch_mingw"}


def offences(source: str, name: str) -> list[str]:
    """`name:line: what` for each way the Python `source` (the file `name`) reaches out."""
    found = []
    for node in ast.walk(ast.parse(source, name)):
        where = f"{name}:{getattr(node, 'lineno', '?')}"
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            words = node.value.split()
            if words and words[0] in PROGRAMS:  # an argv[0], or a command line for a shell
                found.append(f"{where}: runs {node.value!r}")
            elif node.value == "download" or words[:2] == ["pip", "download"]:
                found.append(f"{where}: downloads ({node.value!r})")
        elif isinstance(node, ast.List | ast.Tuple):
            words = [item.value for item in node.elts if isinstance(item, ast.Constant)]
            if "install" in words and "--no-index" not in words:
                found.append(f"{where}: installs without --no-index")
        elif isinstance(node, ast.Import):
            found += [f"{where}: imports {alias.name}" for alias in node.names if alias.name in CLIENTS]
        elif isinstance(node, ast.ImportFrom):
            modules = [node.module, *(f"{node.module}.{alias.name}" for alias in node.names)]
            found += [f"{where}: imports {module}" for module in modules if module in CLIENTS]
        named = {ast.Name: "id", ast.Attribute: "attr", ast.alias: "name"}.get(type(node))
        if named and getattr(node, named) in DOWNLOADERS:
            found.append(f"{where}: calls the project's downloader")
    return found


def test_no_test_reaches_the_network_or_changes_the_system():
    found = []
    for path in sorted(set(TESTS.rglob("*.py")) - {Path(__file__).resolve()}):  # this file names them
        found += offences(path.read_text(), str(path.relative_to(TESTS.parent)))
    assert found == [], "\n".join(found)


@pytest.mark.parametrize(
    "source",
    [
        'subprocess.run(["apt-get", "update"])',
        'command = ["apt-get", "download", "libtbb12"]',
        'os.system("apt-get install -y gcc-mingw-w64-x86-64")',
        'subprocess.run(["dpkg", "-x", deb, folder])',
        'subprocess.run([sys.executable, "-m", "pip", "download", "tbb"])',
        'subprocess.run([*pip, "install", "tbb"])',
        'subprocess.run("curl -O https://example.org/x.deb", shell=True)',
        "import urllib.request",
        "from urllib import request",
        "import requests",
        "from quadcosim.fmus.shim.toolchain import fetch_mingw",
        "toolchain.fetch_mingw(folder)",
    ],
)
def test_each_way_out_is_caught(source):
    assert len(offences(source, "t.py")) >= 1, source


def test_what_stays_here_is_not_caught():
    """Naming a command in a message, installing a built wheel offline, reading an http URI."""
    source = (
        'pytest.skip("no x86_64-w64-mingw32-gcc: apt-get install gcc-mingw-w64-x86-64")\n'
        'subprocess.run([*pip, "install", "--no-deps", "--no-index", str(wheel)])\n'
        "ssd = '<Component source=\"http://x.org/a.fmu\"/>'\n"
        "import urllib.parse\n"
    )
    assert offences(source, "t.py") == []
