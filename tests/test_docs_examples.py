"""Every Python and shell example in the README and the docs runs, or is marked as not runnable with a reason.

An example runs in the test's process, in a namespace of its own and from an empty directory, as a script would
(``__name__ == "__main__"``): the interpreter and its imports are the test's, which saves a start per example.
"""

import re
from pathlib import Path

import pytest
import torch

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BLOCK = re.compile(r"(?:<!-- not run: (?P<reason>[^>]+?) -->\n)?```(?P<lang>python|bash)\n(?P<code>.*?)```", re.S)


def examples():
    for page in PAGES:
        for match in BLOCK.finditer(page.read_text()):
            line = page.read_text()[: match.start()].count("\n") + 1
            yield pytest.param(match["lang"], match["code"], match["reason"], id=f"{page.relative_to(ROOT)}:{line}")


def test_the_pages_have_examples():
    assert len(list(examples())) >= 10


@pytest.mark.parametrize(("lang", "code", "reason"), list(examples()))
def test_example_runs_or_says_why_not(lang, code, reason, tmp_path, monkeypatch):
    if reason is not None:
        assert len(reason.split()) >= 2, f"'not run' needs a reason, got {reason!r}"
        return
    assert lang == "python", "a shell example must run here or say why not: <!-- not run: reason -->"
    monkeypatch.chdir(tmp_path)
    threads = torch.get_num_threads()
    try:
        exec(compile(code, "<example>", "exec"), {"__name__": "__main__"})  # noqa: S102 - the docs' own code
    finally:
        torch.set_num_threads(threads)  # an example may set its own


def test_the_readme_links_to_pages_that_exist():
    links = re.findall(r"\]\(((?!http|#)[^)#]+)", (ROOT / "README.md").read_text())
    assert links and all((ROOT / link).exists() for link in links), [
        link for link in links if not (ROOT / link).exists()
    ]


def test_the_readme_is_a_short_front_door():
    text = (ROOT / "README.md").read_text()
    assert len(text.encode()) <= 12 * 1024
    # no issue numbers, dates, machines or commits: those belong on the docs' results and performance pages
    patterns = (r"\bissue \d+", r"\b20\d\d-\d\d-\d\d\b", r"\bthis (VM|machine)\b", r"(?<![\w.])[0-9a-f]{7,40}(?![\w.])")
    for pattern in patterns:
        assert not re.search(pattern, text, re.I), pattern
