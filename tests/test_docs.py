"""The documentation in docs/: links resolve, the generated references are current, and nothing in
the repository refers to documents outside it."""

from __future__ import annotations

import re
import subprocess
import unicodedata
from pathlib import Path

import pytest

from studies import refdocs

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
PAGES = sorted(DOCS.glob("*.md")) + [ROOT / "README.md"]

# Spelled in pieces so that this file does not match itself.
OUTSIDE = ("DESIGN" + ".md", "DESIGN" + " §", ".." + "/shared", "/work" + "/shared")
SCANNED = (".py", ".md", ".toml", ".j2", ".cfg", ".txt", ".html", ".sh", ".ini", ".yml", ".yaml")

LINK = re.compile(r"(?<!!)\[(?:[^\]\[]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
REF_DEF = re.compile(r"^\s{0,3}\[[^\]]+\]:\s*<?(\S+?)>?(?:\s+.*)?$", re.M)
HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$", re.M)
FENCE = re.compile(r"^(```|~~~).*?^\1[^\n]*$", re.M | re.S)
CODE = re.compile(r"(`+)(?:(?!\1).)+?\1", re.S)


def _prose(text: str) -> str:
    """The text without fenced blocks and inline code, where links are not links."""
    return CODE.sub("", FENCE.sub("", text))


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # a link in a heading: its text
    text = text.replace("`", "").strip().lower()
    out = []
    for ch in text:
        if ch in " -_" or ch.isalnum() or unicodedata.category(ch).startswith("M"):
            out.append("-" if ch == " " else ch)
    return "".join(out)


def anchors(path: Path) -> set[str]:
    seen: dict[str, int] = {}
    out = set()
    for _, title in HEADING.findall(FENCE.sub("", path.read_text())):
        base = slug(title)
        n = seen.get(base, 0)
        seen[base] = n + 1
        out.add(base if n == 0 else f"{base}-{n}")
    return out


def links(path: Path) -> list[str]:
    text = _prose(path.read_text())
    return LINK.findall(text) + REF_DEF.findall(text)


def _relative(target: str) -> bool:
    return not re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I) and not target.startswith("//")


def broken_links(path: Path, root: Path = ROOT) -> list[str]:
    """Every relative link of a Markdown page whose file or #anchor does not exist."""
    bad = []
    for target in links(path):
        if not _relative(target):
            continue
        file_part, _, anchor = target.partition("#")
        dest = (path.parent / file_part).resolve() if file_part else path.resolve()
        rel = dest.relative_to(root).as_posix() if dest.is_relative_to(root) else str(dest)
        if not dest.is_relative_to(root):
            bad.append(f"{target}: points outside the repository")
        elif not dest.exists():
            bad.append(f"{target}: no such file {rel}")
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
            bad.append(f"{target}: no heading with anchor #{anchor} in {rel}")
    return bad


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_links_resolve(page):
    assert page.exists()
    assert broken_links(page) == []


def test_link_checker_finds_broken_links(tmp_path):
    """The checker itself: a missing file, a missing anchor and a link to outside are reported."""
    root = tmp_path / "repo"
    root.mkdir()
    (root / "a.md").write_text("# Title here\n\n## Two `words`, one page\n\nText.\n")
    page = root / "b.md"
    page.write_text("[ok](a.md) [ok](a.md#title-here) [ok](a.md#two-words-one-page) [ok](#local)\n"
                    "## Local\n[gone](missing.md) [no anchor](a.md#nowhere) [out](../x.md)\n"
                    "`[in code](missing.md)` [web](https://example.org/x.md)\n"
                    "```\n[fenced](missing.md)\n```\n")
    bad = broken_links(page, root)
    assert len(bad) == 3, bad
    assert any("missing.md" in b for b in bad)
    assert any("#nowhere" in b for b in bad)
    assert any("outside" in b for b in bad)


def test_every_page_is_linked_from_the_index():
    linked = {(DOCS / t.partition("#")[0]).resolve() for t in links(DOCS / "index.md") if _relative(t)}
    missing = [p.name for p in DOCS.glob("*.md") if p.name != "index.md" and p.resolve() not in linked]
    assert missing == []


def test_readme_points_to_docs():
    assert "docs/index.md" in (ROOT / "README.md").read_text()


@pytest.mark.parametrize("name", sorted(refdocs.PAGES))
def test_generated_references_are_current(name):
    """docs/scene-keys.md and docs/spec-keys.md equal what the schemas give now."""
    assert (DOCS / name).read_text() == refdocs.PAGES[name](), \
        f"docs/{name} is stale: run `python -m studies.refdocs`"


def _repository_files() -> list[str]:
    try:
        out = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                             capture_output=True, text=True, check=True).stdout.split()
    except (OSError, subprocess.CalledProcessError):
        skip = {".venv", ".git", "reports", "runs", "__pycache__", ".pytest_cache", ".hypothesis"}
        out = [p.relative_to(ROOT).as_posix() for p in ROOT.rglob("*")
               if p.is_file() and not skip & set(p.relative_to(ROOT).parts)]
    return sorted(f for f in out if f.endswith(SCANNED) or f in ("Makefile", ".ci/run"))


def _outside_references(rel: str) -> list[str]:
    path = ROOT / rel
    if not path.is_file():
        return []
    text = path.read_text(errors="replace")
    return [f"{rel}:{n}: {line.strip()}" for n, line in enumerate(text.splitlines(), 1)
            if any(s in line for s in OUTSIDE)]


def test_nothing_refers_outside_the_repository():
    found = [hit for rel in _repository_files() for hit in _outside_references(rel)]
    assert found == [], "cite a page of docs/ instead:\n" + "\n".join(found)


# Spelled in pieces so that this file does not match itself.
ISSUE_NUMBER = re.compile(r"\b[Ii]ssues?" + r" #?\d+")


def test_no_file_cites_an_issue_number():
    """A tracker number means nothing to a clone; the code and docs say what and why instead."""
    found = [f"{rel}:{n}: {line.strip()}" for rel in _repository_files() if (ROOT / rel).is_file()
             for n, line in enumerate((ROOT / rel).read_text(errors="replace").splitlines(), 1)
             if ISSUE_NUMBER.search(line)]
    assert found == [], "\n".join(found)
    assert ISSUE_NUMBER.search("see iss" + "ue 3") and ISSUE_NUMBER.search("(iss" + "ues #12)")
