"""The README and docs/: every link resolves inside the repository (file and heading), none leaves it, and the
README stays short."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README_MAX_LINES = 150
LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
HTML_LINK = re.compile(r"""<(?:a|img)\s[^>]*(?:href|src)=["']([^"']+)["']""")
REFERENCE = re.compile(r"^\s{0,3}\[[^\]]+\]:\s+<?(\S+?)>?(?:\s|$)", re.M)


def documents() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


def _without_code(text: str) -> str:
    """The text with fenced code blocks and inline code removed (a command line is not a link)."""
    text = re.sub(r"^(```|~~~).*?^\1", "", text, flags=re.S | re.M)
    return re.sub(r"`[^`\n]*`", "", text)


def links(path: Path) -> list[str]:
    text = _without_code(path.read_text())
    return LINK.findall(text) + HTML_LINK.findall(text) + REFERENCE.findall(text)


def slug(heading: str) -> str:
    """The anchor a heading gets on the usual Markdown renderers: lower case, punctuation dropped, spaces to -."""
    text = re.sub(r"[`*_]|\[([^\]]*)\]\([^)]*\)", r"\1", heading.strip()).lower()
    return re.sub(r"\s", "-", re.sub(r"[^\w\s-]", "", text))


def anchors(path: Path) -> set[str]:
    found, seen = set(), {}
    for line in _without_code(path.read_text()).splitlines():
        match = re.match(r"#{1,6}\s+(.+?)\s*#*\s*$", line)
        if match:
            base = slug(match.group(1))
            count = seen.get(base, 0)
            found.add(base if count == 0 else f"{base}-{count}")
            seen[base] = count + 1
    return found | set(re.findall(r"""<a\s+(?:name|id)=["']([^"']+)["']""", path.read_text()))


def is_external(target: str) -> bool:
    return re.match(r"[a-z][a-z0-9+.-]*:", target, re.I) is not None


def test_no_link_leaves_the_repository():
    outside = [f"{doc.relative_to(ROOT)}: {t}" for doc in documents() for t in links(doc) if is_external(t)]
    assert not outside, "links leave the repository (name the project or tool in words instead):\n" + "\n".join(outside)


def test_every_link_resolves_inside_the_repository():
    broken = []
    for doc in documents():
        for target in links(doc):
            where = f"{doc.relative_to(ROOT)}: {target}"
            if is_external(target):
                continue
            file_part, _, anchor = target.partition("#")
            resolved = (doc.parent / file_part).resolve() if file_part else doc
            if not resolved.is_relative_to(ROOT):
                broken.append(f"{where} points outside the repository")
            elif not resolved.exists():
                broken.append(f"{where} does not exist")
            elif anchor and resolved.suffix == ".md" and anchor not in anchors(resolved):
                broken.append(f"{where} names no heading of {resolved.relative_to(ROOT)}")
    assert not broken, "\n".join(broken)


def test_the_check_sees_what_a_wrong_link_looks_like(tmp_path):
    doc = tmp_path / "a.md"
    doc.write_text("# Top part\n\nSee [b](b.md#two-words), ![pic](x.png), `[not](code.md)`, [ext](https://x.org).\n"
                   "```\n[also not](fenced.md)\n```\n[ref]: c.md\n")
    assert links(doc) == ["b.md#two-words", "x.png", "https://x.org", "c.md"]
    assert anchors(doc) == {"top-part"}
    assert slug("3. Timeouts and safety (arm side)") == "3-timeouts-and-safety-arm-side"


def test_the_docs_do_not_refer_to_files_a_clone_does_not_have():
    for doc in documents():
        assert "DESIGN.md" not in doc.read_text(), f"{doc.relative_to(ROOT)} refers to DESIGN.md; link docs/design.md"


def test_readme_is_short():
    lines = (ROOT / "README.md").read_text().count("\n")
    assert lines <= README_MAX_LINES, f"README.md has {lines} lines; move detail into docs/"
