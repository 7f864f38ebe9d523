"""The project's documents stand alone: nothing cites a file outside the repository, every link resolves (files
and headings), the README stays a short front page whose commands are the ones CI runs, and its first animation
and Python example work as written."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from servotween.controller.cli.main import main

ROOT = Path(__file__).resolve().parents[1]
SKIP = {".git", ".venv", "build", "dist", "__pycache__", ".pytest_cache", ".hypothesis", ".mypy_cache",
        ".ruff_cache"}
TEXT = {".py", ".md", ".toml", ".yaml", ".json", ".xml", ".txt", ".cfg", ""}
OUTSIDE = re.compile("|".join(["SPEC" + r"\.md", r"\.\./" + "shared", "shared/" + "reference"]))
README = ROOT / "README.md"
DOCS = [README, ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").glob("*.md"))]
README_MAX_LINES = 250

PENDING: set[Path] = set()
"""Pages written on other branches at the same time as the README that links them: a link to one of them may
point nowhere until it is merged (its headings are checked once it exists). Empty this set once it exists."""


def project_files() -> list[Path]:
    out = []
    for path in ROOT.rglob("*"):
        rel = path.relative_to(ROOT)
        if any(part in SKIP or part.endswith(".egg-info") for part in rel.parts) or not path.is_file():
            continue
        if path.suffix in TEXT:
            out.append(path)
    return out


def test_no_file_cites_documents_outside_the_repository():
    cited = [f"{p.relative_to(ROOT)}:{n}" for p in project_files()
             for n, line in enumerate(p.read_text(errors="replace").splitlines(), 1) if OUTSIDE.search(line)]
    assert cited == []


# -- links ---------------------------------------------------------------------------------------------------

FENCE = re.compile(r"^ *(```|~~~).*?^ *\1[^\n]*$", re.MULTILINE | re.DOTALL)
CODE = re.compile(r"`[^`\n]*`")
LINK = re.compile(r"\]\(([^)\s]+)\)")


def prose(text: str) -> str:
    """The text without its fenced code blocks and inline code (neither holds links or headings)."""
    return FENCE.sub("", text)


def slug(heading: str) -> str:
    """A heading's anchor as GitHub makes it: lower case, punctuation dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def anchors(page: Path) -> set[str]:
    """Every heading anchor of a page (a repeated heading's later anchors numbered -1, -2, ... as on GitHub)."""
    seen: dict[str, int] = {}
    out = set()
    for heading in re.findall(r"^#{1,6} +(.+?) *#*$", prose(page.read_text()), re.MULTILINE):
        base = slug(heading)
        n = seen.get(base, 0)
        seen[base] = n + 1
        out.add(base if n == 0 else f"{base}-{n}")
    return out


def links(page: Path) -> list[tuple[str, str]]:
    """(target path or '', anchor or '') of every relative link of a page, outside code."""
    out = []
    for target in LINK.findall(CODE.sub("", prose(page.read_text()))):
        if re.match(r"[a-z][a-z0-9+.-]*:", target):         # https://, mailto:, ...
            continue
        path, _, anchor = target.partition("#")
        out.append((path, anchor))
    return out


def test_slug_is_githubs():
    assert slug("On time: lag compensation") == "on-time-lag-compensation"
    assert slug("Choosing the robot: `--robot`") == "choosing-the-robot---robot"
    assert slug("Slow-in / slow-out (`ease`)") == "slow-in--slow-out-ease"
    assert slug("The bundled robots' servos") == "the-bundled-robots-servos"


@pytest.mark.parametrize("page", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_resolve_to_files_and_headings(page):
    broken = []
    for path, anchor in links(page):
        target = (page.parent / path).resolve() if path else page
        if not target.exists():
            if target not in PENDING:
                broken.append(f"{path}: no such file")
            continue
        if anchor and target.suffix == ".md" and anchor not in anchors(target):
            broken.append(f"{path}#{anchor}: no such heading in {target.relative_to(ROOT)}")
    assert broken == [], f"{page.relative_to(ROOT)} links to missing targets"


def test_every_docs_page_links_back_to_the_readme_index():
    for page in sorted((ROOT / "docs").glob("*.md")):
        if page in PENDING:
            continue
        assert ("../README.md", "documentation") in links(page), page.name
    assert "documentation" in anchors(README)


# -- the README ----------------------------------------------------------------------------------------------

def test_readme_is_a_short_front_page():
    assert len(README.read_text().splitlines()) <= README_MAX_LINES


def test_readme_links_every_docs_page():
    linked = {(ROOT / path).resolve() for path, _ in links(README) if path}
    assert [p.name for p in sorted((ROOT / "docs").glob("*.md")) if p not in linked] == []
    assert PENDING <= linked


def test_readme_starts_with_the_two_commands_ci_runs():
    text = README.read_text()
    first = re.search(r"```sh\n(.*?)```", text, re.DOTALL)
    assert first is not None and text.index(first.group(0)) < text.index("\n## ")
    install_and_demo, tests = first.group(1).strip().splitlines()
    assert install_and_demo == "python3 -m venv .venv && .venv/bin/pip install '.[test]' && .venv/bin/servotween demo"
    assert tests == ".venv/bin/python -m pytest"
    ci = [shlex.split(line) for line in (ROOT / ".ci" / "run").read_text().splitlines()
          if line.strip() and not line.startswith("#")]
    venv, install, demo = (shlex.split(step) for step in install_and_demo.split("&&"))
    assert venv in ci
    assert any(step[:2] == install[:2] and install[2] in step for step in ci)    # the same install, + mypy ruff
    assert ci.index(demo) < ci.index(shlex.split(tests))                         # the demo plays, then the tests
    assert ["mypy"] == [step[0].rsplit("/", 1)[-1] for step in ci if step[0].endswith("mypy")]
    assert any(step[0].endswith("ruff") and step[1] == "check" for step in ci)


def _block(text: str, lang: str, after: str) -> str:
    """The first fenced block in ``lang`` after the heading ``after``."""
    start = text.index(f"\n## {after}\n")
    found = re.search(rf"```{lang}\n(.*?)```", text[start:], re.DOTALL)
    assert found is not None
    return found.group(1)


def test_readme_first_animation_and_python_example_work_as_written(tmp_path, monkeypatch, capsys):
    text = README.read_text()
    animation = _block(text, "yaml", "A first animation")
    assert len(animation.splitlines()) <= 10
    monkeypatch.chdir(tmp_path)
    (tmp_path / "wave.yaml").write_text(animation)
    assert main(["config", "arm", "-o", "my_arm.yaml"]) == 0
    capsys.readouterr()
    assert main(["check", "wave.yaml"]) == 0
    assert capsys.readouterr().out.startswith("wave.yaml: ok on arm (")
    code = _block(text, "python", "From Python")
    assert len(code.splitlines()) <= 6
    exec(compile(code, "README.md", "exec"), {})
    assert capsys.readouterr().out == "True done\n"
