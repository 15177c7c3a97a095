"""The guides say how and why: no commit hash, no dated run (history goes to CHANGELOG.md),
the files they name exist, and the README stays a short guide."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
#: README.md and the guides of docs/ (docs/benchmark/ and docs/results/ are generated output)
GUIDES = [ROOT / 'README.md', *sorted((ROOT / 'docs').glob('*.md'))]
#: a commit hash (7 to 40 hex digits as a word) or an ISO date
HISTORY = re.compile(r'\b[0-9a-f]{7,40}\b|20[0-9]{2}-[0-9]{2}-[0-9]{2}')
README_MAX_LINES = 160


def test_the_guides_are_found():
    names = {p.name for p in GUIDES}
    assert {'README.md', 'architecture.md', 'training.md', 'foxglove.md'} <= names


@pytest.mark.parametrize('guide', GUIDES, ids=[p.name for p in GUIDES])
def test_a_guide_holds_no_commit_hash_and_no_dated_run(guide):
    hits = [f'{guide.relative_to(ROOT)}:{n}: {m.group(0)}'
            for n, line in enumerate(guide.read_text().splitlines(), 1)
            for m in HISTORY.finditer(line)]
    assert not hits, 'history belongs in CHANGELOG.md:\n' + '\n'.join(hits)


def test_the_pattern_finds_what_it_is_for():
    assert HISTORY.search('fixed in 07697d3') and HISTORY.search('measured 2026-12-17')
    assert not HISTORY.search('0.115 L at 7.59 deg, 1,659 steps/s')


def test_the_readme_is_a_short_guide():
    lines = (ROOT / 'README.md').read_text().splitlines()
    assert len(lines) <= README_MAX_LINES, f'README.md has {len(lines)} lines'


@pytest.mark.parametrize('guide', GUIDES, ids=[p.name for p in GUIDES])
def test_every_file_a_guide_names_exists(guide):
    """Paths in backticks or links; generated results may not exist yet (the README's table
    says so), and ``file::test`` names are pytest ids."""
    text = guide.read_text()
    roots = '(?:docs|ros2_ws|tools|training|requirements|tests|ros2_standin)'
    named = set(re.findall(rf'`({roots}/[^`\s*<>{{}}]+)`', text))
    named |= set(re.findall(r'\]\(((?:docs)/[^)\s]+)\)', text))
    named = {p.split('::')[0] for p in named if not p.startswith('docs/results/')}
    missing = sorted(p for p in named if not (ROOT / p.rstrip('/')).exists())
    assert not missing, f'{guide.name} names paths that do not exist: {missing}'
