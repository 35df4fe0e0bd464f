"""The committed reproduction report: parts regenerated here must match it, and its figures exist."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

from quadcosim.verification.report import run_case, settling_section, trim_section
from quadcosim.verification.verify import markdown_table

pytestmark = pytest.mark.slow  # runs the report

ROOT = Path(__file__).resolve().parents[2]
REPORT = ROOT / "docs" / "reproduction.md"


@pytest.fixture(scope="module")
def committed() -> str:
    return REPORT.read_text()


def test_the_trim_table_is_the_one_committed(committed):
    section = trim_section()
    assert "| 6     | climb, pitch-rotation" in section  # hover and most phases land on model 6
    assert section in committed


def test_the_settling_times_are_the_ones_committed(committed):
    section = settling_section(run_case("hover-recovery"))
    assert "about 0.7 s" in section and "6 s" in section
    assert section in committed


def test_every_figure_is_linked_and_every_link_has_its_figure(committed):
    linked = set(re.findall(r"\]\(reproduction/([\w.-]+\.png)\)", committed))
    present = {p.name for p in (ROOT / "docs" / "reproduction").glob("*.png")}
    assert linked == present
    assert {
        "hover-recovery.png",
        "hover-recovery-verify.png",
        "gyroscopic.png",
        "phase-yaw-rotation.png",
    } <= linked
    assert all((ROOT / "docs" / "reproduction" / name).stat().st_size < 200_000 for name in present)


def test_the_readme_links_the_report_and_shows_hover_recovery():
    readme = (ROOT / "README.md").read_text()
    assert "(docs/reproduction.md)" in readme
    assert "(docs/reproduction/hover-recovery.png)" in readme


def test_markdown_tables_align_numbers_right():
    table = markdown_table(["name", "value"], [["a", "1.0"], ["bbb", "22.5"]])
    assert table.splitlines() == [
        "| name | value |",
        "|:-----|------:|",
        "| a    |   1.0 |",
        "| bbb  |  22.5 |",
    ]


def test_the_report_command_is_wired():
    done = subprocess.run(
        [sys.executable, "-m", "quadcosim", "report", "--help"], capture_output=True, text=True
    )
    assert done.returncode == 0 and "docs/reproduction" in done.stdout
