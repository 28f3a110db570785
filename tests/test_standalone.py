"""The repository stands alone: nothing it tracks points outside it.

A clone has no sibling folders and no issue tracker of its own, so no tracked text file
may name a path outside the repository (the papers are cited in ``docs/references.md``,
the design notes are ``docs/design-notes.md``), cite a ``DESIGN.md`` the repository does
not contain, or cite an issue by number ("issue 9") instead of saying what is meant.
Issues of *other* projects are citations and stay (``python-control issue #344``, or a
URL such as ``github.com/python-control/python-control/issues/344``).
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys

import pytest
from conftest import ROOT

# What a path outside the repository looks like.  Each pattern is anchored so that it
# does not fire inside ordinary words or URLs ("framework/", "example.org/home/x").
OUTSIDE_PATHS = {
    "an absolute /work/ path": re.compile(r"(?<![\w.~-])/work/"),
    "a ../shared path": re.compile(r"\.\./shared\b"),
    "the seed folder": re.compile(r"\bshared/seeds\b"),
    "a seed file name": re.compile(r"\b00\d_[0-9a-f]{16}\.txt\b"),
    "a home directory": re.compile(r"(?<![\w.~-])/(?:home|Users)/\w"),
    "a Windows drive path": re.compile(r"(?<![\w\\])[A-Z]:\\{1,2}[A-Za-z]"),
}
DESIGN_MD = re.compile(r"\bDESIGN\.md\b")
ISSUE_NUMBER = re.compile(r"\bissues?\s*#?\s*\d+", re.I)
#: An issue number right after one of these names cites that project's tracker: allowed.
EXTERNAL_PROJECTS = ("python-control", "cvxpy", "cvxpylayers", "scipy", "numpy", "numba",
                     "matplotlib", "clarabel", "scs", "osqp", "nbformat", "nbclient")



def _tracked_files() -> list[str]:
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    proc = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True)
    if proc.returncode != 0:
        pytest.skip(f"git ls-files failed: {proc.stderr.decode(errors='replace').strip()}")
    return [p for p in proc.stdout.decode().split("\0") if p]


def _text_lines(rel: str):
    """``(line number, line)`` of a tracked text file; nothing for binary or missing files."""
    path = ROOT / rel
    if not path.is_file():
        return
    data = path.read_bytes()
    if b"\0" in data:
        return
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        return
    yield from enumerate(text.splitlines(), start=1)


def _issue_citations(line: str) -> list[str]:
    out = []
    for m in ISSUE_NUMBER.finditer(line):
        before = line[: m.start()].rstrip().lower()
        if before.endswith(EXTERNAL_PROJECTS):
            continue
        out.append(m.group(0))
    return out


def find_outside_paths(files) -> list[str]:
    hits = []
    for rel in files:
        if rel == "tests/test_standalone.py":  # the patterns themselves
            continue
        for n, line in _text_lines(rel):
            for what, pat in OUTSIDE_PATHS.items():
                if pat.search(line):
                    hits.append(f"{rel}:{n}: {what}: {line.strip()[:120]}")
    return hits


def find_dangling_citations(files) -> list[str]:
    has_design_md = "DESIGN.md" in files
    hits = []
    for rel in files:
        if rel == "tests/test_standalone.py":
            continue
        for n, line in _text_lines(rel):
            if not has_design_md and DESIGN_MD.search(line):
                hits.append(f"{rel}:{n}: DESIGN.md (docs/design-notes.md): {line.strip()[:120]}")
            for cite in _issue_citations(line):
                hits.append(f"{rel}:{n}: {cite!r} (say what is meant): {line.strip()[:120]}")
    return hits


def test_no_tracked_file_names_a_path_outside_the_repository():
    hits = find_outside_paths(_tracked_files())
    assert not hits, "paths outside the repository:\n" + "\n".join(hits)


def test_no_tracked_file_cites_design_md_or_an_issue_number():
    hits = find_dangling_citations(_tracked_files())
    assert not hits, "citations of things the repository does not contain:\n" + "\n".join(hits)


def test_the_linked_docs_exist():
    for rel in ("docs/references.md", "docs/design-notes.md"):
        assert (ROOT / rel).is_file(), rel


@pytest.mark.parametrize("line, flagged", [
    ("see /work/shared/seeds/000_c35434631976fc44.txt", True),
    ("Seeds are in `../shared/seeds/`", True),
    ("(seed 000, 000_c35434631976fc44.txt)", True),
    ("cd /home/alice/synth", True),
    ("open /Users/bob/synth", True),
    (r"C:\Users\carol\synth", True),
    ("a framework/ folder, https://example.org/home/page, docs/references.md", False),
    ("print(f'ratio:\\n')", False),
])
def test_outside_path_patterns(line, flagged):
    assert any(p.search(line) for p in OUTSIDE_PATHS.values()) is flagged


@pytest.mark.parametrize("line, flagged", [
    ("Task compose (issue 9): parts of every seed", True),
    ("the acceptance tolerance of Issue 6", True),
    ("see issue #12", True),
    ("python-control issue #344: long delays hang", False),
    ("cvxpy issue #1666 (complex parameters)", False),
    ("https://github.com/python-control/python-control/issues/344", False),
    ("no issue here, 9 taps", False),
])
def test_issue_number_pattern(line, flagged):
    assert bool(_issue_citations(line)) is flagged


def test_an_added_outside_path_is_caught(tmp_path, monkeypatch):
    # the scan reads files relative to ROOT: point it at a scratch tree
    mod = sys.modules[__name__]
    (tmp_path / "README.md").write_text("Seeds are in ../shared/seeds/.\n")
    (tmp_path / "synth.py").write_text('"""Task compose (issue 9)."""\n')
    monkeypatch.setattr(mod, "ROOT", tmp_path)
    assert len(mod.find_outside_paths(["README.md"])) == 2  # ../shared and shared/seeds
    assert len(mod.find_dangling_citations(["synth.py"])) == 1
