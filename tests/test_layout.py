"""docs/layout.md is the tree: one line per folder and module, nothing missing, nothing stale.

The lines of its code block start with a path (a folder ends in "/"). Every
Python module and folder of fsgl/, every folder of glsl/ and tests/ (the goldens' own
subfolders aside) and every top-level folder must have its line, and every line must
name something that exists.
"""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TOP_LEVEL = ("assets/", "docs/", "fsgl/", "glsl/", "tests/", "tools/")


def documented_paths() -> list[str]:
    page = (ROOT / "docs" / "layout.md").read_text()
    block = page.split("```text\n", 1)[1].split("```", 1)[0]  # the page's one listing
    return [line.split()[0] for line in block.splitlines() if line.strip()]


def tree_paths() -> set[str]:
    paths = set(TOP_LEVEL)
    for path in (ROOT / "fsgl").rglob("*"):
        if "__pycache__" in path.parts or path.name.startswith("."):
            continue
        if path.is_dir() or path.suffix == ".py":
            paths.add(path.relative_to(ROOT).as_posix() + ("/" if path.is_dir() else ""))
    for base in ("glsl", "tests"):
        for path in (ROOT / base).rglob("*"):
            parts = path.relative_to(ROOT).parts
            if path.is_dir() and "__pycache__" not in parts and not (parts[:2] == ("tests", "golden") and len(parts) > 2):
                paths.add("/".join(parts) + "/")
    return paths


def test_docs_layout_lists_every_folder_and_module():
    listed = documented_paths()
    assert len(listed) == len(set(listed)), "a path is listed twice"
    missing = sorted(tree_paths() - set(listed))
    stale = sorted(p for p in listed if not (ROOT / p.rstrip("/")).exists())
    assert not missing, f"docs/layout.md lacks: {missing}"
    assert not stale, f"docs/layout.md names what does not exist: {stale}"
