"""What the docs say of the tree and of the suite stays true: every path they name exists,
and the counts docs/guide/testing.md gives are the suite's."""

from __future__ import annotations

import re
from pathlib import Path

import regression as rg
from test_regression import EXPECTATIONS, PLANT_CASES

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", ROOT / "CONTRIBUTING.md", *sorted((ROOT / "docs").rglob("*.md"))]
# A path in the tree, as the docs write one: from a top-level folder to a word character
# (a placeholder such as <module> ends the match before it, and is not a path).
REPO_PATH = re.compile(r"(?<![\w/.-])((?:fsgl|glsl|tests|tools|assets|docs|\.ci)/[\w./-]*\w)")
TESTING = (ROOT / "docs" / "guide" / "testing.md").read_text(encoding="utf-8")


def test_every_path_the_docs_name_exists():
    stale = sorted({f"{page.relative_to(ROOT)}: {match.group(1)}" for page in PAGES
                    for match in REPO_PATH.finditer(page.read_text(encoding="utf-8"))
                    if not (ROOT / match.group(1)).exists()})
    assert not stale, f"the docs name paths that do not exist: {stale}"


def test_the_testing_guide_counts_the_regression_cases_and_plants():
    cases = re.search(r": (\d+) cases, at 64×48", TESTING)
    planted = re.search(r"plants (\d+) real regressions in the default scene's (\d+) `exact` cases", TESTING)
    assert cases and planted, "docs/guide/testing.md no longer states the counts this test reads"
    assert int(cases.group(1)) == len(rg.cases())
    assert (int(planted.group(1)), int(planted.group(2))) == (len(EXPECTATIONS), len(PLANT_CASES))
    rows = re.findall(r"^\| (?!planted|---)[^|]+\|", TESTING.split("| planted |", 1)[1].split("\n\n", 1)[0], re.M)
    assert len(rows) == len(EXPECTATIONS), "the plants' table has a row per planted regression"
