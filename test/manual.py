"""
The manual's text for the tests that keep its tables true to the code.

The manual is README.md (install, the two commands, layout) and the pages of
doc/ (MyST Markdown, built by Sphinx and rosdoc2). Tests name a section by
its heading title, never by the file that holds it, so a section can move
between pages without touching the tests. Every title is documented once:
a title found on two pages, or on none, fails the test that asks for it.
"""

from pathlib import Path
import re

TOP = Path(__file__).resolve().parents[1]
PAGES = (TOP / 'README.md', *sorted((TOP / 'doc').glob('*.md')))

_HEADING = re.compile(r'^(#{1,6}) (.*?)\s*$')
_FENCE = re.compile(r'^(```|~~~)')


def _headings(lines: list[str]) -> list[tuple[int, int, str]]:
    """Return (line index, level, title) of every heading outside fenced code."""
    found, fence = [], None
    for index, line in enumerate(lines):
        opened = _FENCE.match(line)
        if fence is not None:
            if opened and line.startswith(fence):
                fence = None
            continue
        if opened:
            fence = opened.group(1)
            continue
        match = _HEADING.match(line)
        if match:
            found.append((index, len(match.group(1)), match.group(2)))
    return found


def section(title: str) -> str:
    """
    Return a section's text, from below its heading to the next heading of its level or above.

    The heading is looked up in README.md and every doc/*.md page; it must be
    there exactly once. Lines of fenced code that start with ``#`` are not
    headings.
    """
    hits = []
    for page in PAGES:
        lines = page.read_text(encoding='utf-8').splitlines()
        headings = _headings(lines)
        for number, (index, level, name) in enumerate(headings):
            if name != title:
                continue
            end = next((i for i, lv, _ in headings[number + 1:] if lv <= level), len(lines))
            hits.append((page, '\n'.join(lines[index + 1:end]) + '\n'))
    where = ', '.join(str(page.relative_to(TOP)) for page, _ in hits)
    assert hits, f'the manual (README.md, doc/*.md) has no section {title!r}'
    assert len(hits) == 1, f'section {title!r} is documented {len(hits)} times: {where}'
    return hits[0][1]
