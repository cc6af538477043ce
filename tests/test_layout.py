"""The indexes of the house (issue 25 item 1) name every entry they index: runs/README.md
each entry of runs/, bench/README.md each benchmark in bench/, bench/studies/README.md each
study, and each docs section a study index cites exists."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _named(index: Path) -> set[str]:
    """Every `name` in backticks of an index (with any trailing slash dropped)."""
    return {n.rstrip("/") for n in re.findall(r"`([^`\s]+)`", index.read_text())}


def test_runs_index_names_every_entry():
    named = _named(ROOT / "runs" / "README.md")
    missing = []
    for entry in sorted((ROOT / "runs").iterdir()):
        if entry.name in ("README.md", "RUNS.md"):
            continue
        if entry.suffix == ".log":  # `*.log`: each run's console log, one row for all
            assert (ROOT / "runs" / entry.stem).is_dir(), f"{entry.name}: a log of no run folder"
            continue
        if entry.name not in named:
            missing.append(entry.name)
    assert missing == [], f"runs/README.md does not say what these are: {missing}"


def test_bench_indexes_name_every_script():
    for folder in (ROOT / "bench", ROOT / "bench" / "studies"):
        named = _named(folder / "README.md")
        missing = [p.name for p in sorted(folder.glob("*.py")) if p.name not in named]
        assert missing == [], f"{folder.relative_to(ROOT)}/README.md does not list {missing}"


def test_the_sections_a_study_backs_exist():
    """Every 'docs/X.md "Section"' of the studies' index is a heading of that file (the start
    of its title), so a renamed section shows here."""
    text = (ROOT / "bench" / "studies" / "README.md").read_text()
    checked = 0
    for row in (line for line in text.splitlines() if line.startswith("| `")):
        for doc, titles in re.findall(r"(docs/\w+\.md|runs/RUNS\.md) ((?:\"[^\"]+\"(?:, )?)+)", row):
            headings = [h.lstrip("#").strip() for h in (ROOT / doc).read_text().splitlines() if h.startswith("#")]
            for title in re.findall(r"\"([^\"]+)\"", titles):
                assert any(h.startswith(title) for h in headings), f"{doc} has no section {title!r}"
                checked += 1
    assert checked >= 15
