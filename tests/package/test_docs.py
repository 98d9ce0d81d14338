"""The README and docs cite only files that exist, and carry no internal notes."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]

# Markdown links [text](target) and `code` spans that look like repository paths.
_LINK = re.compile(r"\]\(([^)\s#]+)(?:#[^)]*)?\)")
_CODE = re.compile(r"`([^`\s]+)`")
_REPO_PREFIXES = ("src/", "tests/", "docs/", "examples/", "flexteleop/", "../", "./")
_FILE_SUFFIXES = (".md", ".py", ".toml", ".txt")
# Files that commands write (not in the repository) and placeholders.
_OUTPUTS = {"REPORT.md", "summary.json", "my_scenario.toml", "results/REPORT.md"}


def _candidates(doc: Path) -> list[str]:
    text = doc.read_text(encoding="utf-8")
    found = [m.group(1) for m in _LINK.finditer(text) if "://" not in m.group(1)]
    for m in _CODE.finditer(text):
        token = m.group(1).rstrip(".,;:")
        if any(ch in token for ch in "<>*{}=()$|") or token in _OUTPUTS:
            continue
        if token.startswith(_REPO_PREFIXES) or (
            "/" in token and token.endswith(_FILE_SUFFIXES)
        ):
            found.append(token)
    return found


def _exists(doc: Path, cited: str) -> bool:
    cited = cited.split("::")[0]
    bases = [doc.parent, ROOT, ROOT / "src", ROOT / "src" / "flexteleop"]
    return any((base / cited).exists() for base in bases)


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_every_cited_file_exists(doc):
    missing = [c for c in _candidates(doc) if not _exists(doc, c)]
    assert not missing, f"{doc.name} cites files that are not in the repository: {missing}"


_INTERNAL = re.compile(
    r"READING-NOTES|shared/paper|\.\./shared|For the lead|\bI could not\b|"
    r"\bissue (target|#?\d)|\bTODO\b|\bFIXME\b",
)


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_no_internal_notes(doc):
    hits = [line.strip() for line in doc.read_text(encoding="utf-8").splitlines()
            if _INTERNAL.search(line)]
    assert not hits, f"{doc.name} holds internal notes: {hits}"


def test_reading_notes_cover_every_item_of_the_paper_notes():
    text = (ROOT / "docs" / "reading-notes.md").read_text(encoding="utf-8")
    for n in range(1, 10):
        section = text.split(f"\n## {n}. ", 1)[1].split("\n## ", 1)[0]
        assert "**Resolved:**" in section, f"reading note {n} says nothing about its resolution"
    for doc in DOCS:
        if doc.name != "reading-notes.md":
            for m in re.finditer(r"reading note (\d)", doc.read_text(encoding="utf-8")):
                assert 1 <= int(m.group(1)) <= 9


def test_outputs_doc_quotes_the_limits_of_the_code():
    from flexteleop._validation import MAX_ALLOCATION_BYTES, MAX_SEED, PHYSICAL_RANGE
    from flexteleop.cli.main import EXIT_ERROR, EXIT_SIGINT, EXIT_SIGTERM

    text = (ROOT / "docs" / "outputs.md").read_text(encoding="utf-8")
    assert f"({MAX_ALLOCATION_BYTES / 2**30:g} GiB;" in text
    assert PHYSICAL_RANGE == (1e-9, 1e9)
    assert "`[1e-9, 1e9]` SI" in text and "`[0, 1e9]`" in text
    assert MAX_SEED == 2**32 - 1 and "`[0, 2**32 − 1]`" in text
    for status in (EXIT_ERROR, EXIT_SIGINT, EXIT_SIGTERM):
        assert f"\n| {status} |" in text
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert f"status {EXIT_ERROR}" in readme and f"{EXIT_SIGINT}" in readme
