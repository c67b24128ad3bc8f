"""Code says what it does; the docs say what was measured: ecode/ and conf/ cite no results, commits or machines."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FILES = sorted(p for p in (ROOT / "ecode").rglob("*") if p.suffix in (".py", ".yaml"))
# a commit hash: 7 to 40 hex digits with at least one letter and one digit, standing alone
COMMIT = re.compile(r"(?<![\w.])(?=[0-9a-f]*[a-f])(?=[0-9a-f]*[0-9])[0-9a-f]{7,40}(?![\w.])")
PHRASES = ("benchmarks/results", "this VM", "this machine")


def test_the_scan_sees_the_package_and_its_config():
    names = {p.name for p in FILES}
    assert {"trainer.py", "config.yaml", "hopper.yaml"} <= names


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_file_cites_a_result_a_commit_or_a_machine(path):
    text = path.read_text()
    found = [phrase for phrase in PHRASES if phrase in text] + COMMIT.findall(text)
    assert not found, f"{path.relative_to(ROOT)} cites {found}: move measurements to the docs' performance page"


def test_the_commit_pattern_finds_hashes_and_nothing_else():
    assert COMMIT.findall("at 3cd1d69 and eb14c54f0a") == ["3cd1d69", "eb14c54f0a"]
    assert COMMIT.findall("1000003 deadbeef1cafe? ecode.upn 0x1f2e3d4c 7919 facade") == ["deadbeef1cafe"]
