"""Every code block of README.md and docs/ that a reader would paste is run, so the docs
cannot drift from the code.

The classification is the block's fence language, and nothing else:

- ``bash``: commands to paste. Each command (a line; with its here-document, or its
  ``\\`` continuation lines) runs with bash in a temporary folder that holds links to the
  checkout's assets/ and tools/, so that the relative paths work as written, with
  ``fsgl`` and ``python`` on PATH meaning this checkout's fsgl and this interpreter. A
  command listed in EXCLUDED is not run (its reason is stated there); every other one must
  succeed. Commands that render run small (``small``, tested below): ``fsgl`` (not with
  ``--help`` or ``--version``), ``fsgl render`` and ``fsgl compare`` lose any ``--width``, ``--height``, ``--spp`` (and
  compare's ``--reference-spp``) and get SMALL appended (compare SMALL_COMPARE too); a
  here-document's ``width = N`` and ``height = N`` lines (a batch spec) become SMALL's
  width and height. Blocks run two at a time (JOBS).
- ``console``: a command (``$ ...``) and what it prints, run unchanged: its stdout and
  stderr together must be the block's other lines (for errors, which cost nothing).
- ``python``: code to paste, run as written with ``python`` in such a temporary folder.
  A render in it must be small as written (the examples pass ``width`` and ``height``).
- any other language (``text``, ``toml``, ...): not for pasting (synopses, outputs, file
  contents, formulas); not run.

A fence without a language, or an indented code block, fails (test_every_block_is_classified):
a new block must say what it is.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import pytest

# Under pytest-xdist (the README's test command) one worker runs this whole module:
# its tests share one run of every block (the `results` fixture).
pytestmark = pytest.mark.xdist_group("test_docs_examples")

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
LINKED = ("assets", "tools")
JOBS = 2  # blocks run at a time  # reachable from the temporary folder at the same relative paths

SMALL = {"--width": "32", "--height": "24", "--spp": "4"}
SMALL_COMPARE = ["--reference-spp", "16", "--no-warmup"]  # appended to fsgl compare too
RENDERING = ((), ("render",), ("compare",))  # fsgl's arguments before the options: commands that render
SPEC_SIZE = re.compile(r"^(width|height)\s*=\s*\d+\s*$")

# Commands of bash blocks that are not run, by how they start, with the reason.
EXCLUDED = {
    "bash tools/setup.sh": "installs system packages with apt-get (sudo) and pip-installs a .venv",
    "bash .ci/run": "the whole test suite and the docs build, of which this test is a part",
    "PYTHONPATH=tools .venv/bin/python -m pytest": "the whole test suite, of which this test is a part",
    "python tools/suite_cpu.py": "reports what the suite run above recorded",
    "fsgl view": "opens a window and waits for the user (tests/test_viewer.py drives the viewer "
                 "under Xvfb with --script)",
    "python tools/make_figures.py --only": "rewrites docs/figures/ in the checkout",
    "python tools/update_goldens.py --cases": "rewrites tests/golden/ in the checkout",
    "python tools/update_goldens.py --check": "renders every regression case, minutes",
    "python tools/make_figures.py  ": "renders every figure, hours on llvmpipe",  # the bare command
    "python tools/update_goldens.py  ": "re-renders every golden, about 8 minutes",  # the bare command
}


@dataclass
class Block:
    page: Path
    line: int        # the page's line of the block's first line (after the fence)
    language: str
    text: str

    @property
    def where(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"


FENCE = re.compile(r"^(\s*)(```+|~~~+)\s*([\w+-]*)")


def fenced_blocks(page: Path) -> tuple[list[Block], str]:
    """The page's fenced blocks, and the page with them blanked (for the indented-block check)."""
    blocks, rest = [], []
    lines = page.read_text(encoding="utf-8").split("\n")
    i = 0
    while i < len(lines):
        match = FENCE.match(lines[i])
        if not match:
            rest.append(lines[i])
            i += 1
            continue
        indent, fence, language = match.groups()
        j = i + 1
        while j < len(lines) and not lines[j].strip().startswith(fence):
            j += 1
        body = [line[len(indent):] if line.startswith(indent) else line.lstrip() for line in lines[i + 1:j]]
        blocks.append(Block(page, i + 2, language, "\n".join(body) + "\n"))
        rest.extend([""] * (j + 1 - i))
        i = j + 1
    return blocks, "\n".join(rest)


def all_blocks() -> list[Block]:
    return [block for page in PAGES for block in fenced_blocks(page)[0]]


def commands(block: Block) -> list[tuple[int, str]]:
    """(page line, command) of a bash block: a line, with its continuation lines and its
    here-document's body."""
    lines = block.text.rstrip("\n").split("\n")
    out, i = [], 0
    while i < len(lines):
        start, command = i, lines[i]
        while command.endswith("\\") and i + 1 < len(lines):
            i += 1
            command += "\n" + lines[i]
        heredoc = re.search(r"<<-?\s*'?\"?(\w+)", command)
        if heredoc:
            while i + 1 < len(lines):
                i += 1
                command += "\n" + lines[i]
                if lines[i].strip() == heredoc.group(1):
                    break
        if command.strip():
            out.append((block.line + start, command))
        i += 1
    return out


def excluded(command: str) -> str | None:
    """EXCLUDED's reason for this command, or None. A key ending in two spaces is the
    command alone (nothing after it but a comment)."""
    for start, reason in EXCLUDED.items():
        if start.endswith("  "):
            words = shlex.split(command, comments=True)
            if words == shlex.split(start):
                return reason
        elif command.startswith(start):
            return reason
    return None


def small(command: str) -> str:
    """The command as the test runs it: a render at SMALL's size, anything else as written."""
    first, *heredoc = command.split("\n")
    if heredoc and "<<" in first:
        return "\n".join([first] + [SPEC_SIZE.sub(lambda m: f"{m[1]} = {SMALL['--' + m[1]]}", line)
                                    for line in heredoc])
    words = shlex.split(command, comments=True)
    if not words or words[0] != "fsgl":
        return command
    subcommand = tuple(words[1:2]) if words[1:2] and not words[1].startswith("-") else ()
    if subcommand not in RENDERING or {"--version", "--help", "-h"} & set(words):
        return command
    if any(word in ("&&", "||", ";", "|") for word in words):
        raise ValueError(f"a render command in the docs must be a single command: {command!r}")
    kept, i = [], 1
    while i < len(words):
        name = words[i].split("=", 1)[0]
        if name in SMALL or name in SMALL_COMPARE[:1]:
            i += 1 if "=" in words[i] else 2
            continue
        kept.append(words[i])
        i += 1
    extra = [word for item in SMALL.items() for word in item]
    extra += SMALL_COMPARE if subcommand == ("compare",) else []
    return shlex.join(["fsgl", *kept, *extra])


def test_small_rewriting():
    assert small("fsgl render") == "fsgl render --width 32 --height 24 --spp 4"
    assert small("fsgl") == "fsgl --width 32 --height 24 --spp 4"
    assert small("fsgl render --sampler fs -o fs.png    # the paper's sampler") == \
        "fsgl render --sampler fs -o fs.png --width 32 --height 24 --spp 4"
    assert small("fsgl render x.toml --width 1024 --height=768 --spp 64 --aa 4") == \
        "fsgl render x.toml --aa 4 --width 32 --height 24 --spp 4"
    assert small("fsgl compare --samplers mis,fs --spp 32 --reference-spp 1024") == \
        "fsgl compare --samplers mis,fs --width 32 --height 24 --spp 4 --reference-spp 16 --no-warmup"
    for unchanged in ("fsgl info", "fsgl --version", "fsgl batch s.toml --out-dir o",
                      "fsgl export mitsuba s.toml o.xml --spp 64", "python tools/x.py --width 9"):
        assert small(unchanged) == unchanged
    assert small("cat > s.toml <<'TOML'\n[batch]\nwidth = 640\nheight = 48\nspp = [8]\nTOML") == \
        "cat > s.toml <<'TOML'\n[batch]\nwidth = 32\nheight = 24\nspp = [8]\nTOML"
    with pytest.raises(ValueError):
        small("fsgl render && fsgl render")
    assert excluded("python tools/make_figures.py             # every step") is not None
    assert excluded("python tools/make_figures.py --dry-run   # print") is None


def test_every_block_is_classified():
    import markdown  # the test extra installs it (pyproject.toml)
    problems = []
    for page in PAGES:
        blocks, rest = fenced_blocks(page)
        problems += [f"{b.where}: a fence without a language (bash, console, python, text, toml, ...)"
                     for b in blocks if not b.language]
        if "<pre>" in markdown.markdown(rest):
            problems.append(f"{page.relative_to(ROOT)}: an indented code block: fence it with a language")
    assert not problems, "\n".join(problems)


def test_every_exclusion_is_used():
    used = {start for block in all_blocks() if block.language == "bash"
            for _, command in commands(block) for start in EXCLUDED
            if excluded(command) == EXCLUDED[start]}
    assert used == set(EXCLUDED), f"EXCLUDED entries no block has: {set(EXCLUDED) - used}"


def folder(base: Path) -> tuple[Path, dict]:
    """A folder under ``base`` with the checkout's assets/ and tools/ at the same relative
    paths, and an environment whose fsgl and python are this checkout's."""
    work, bin_dir = base / "work", base / "bin"
    work.mkdir()
    bin_dir.mkdir()
    for name in LINKED:
        (work / name).symlink_to(ROOT / name)
    for name, argv in (("fsgl", f'"{sys.executable}" -m fsgl'), ("python", f'"{sys.executable}"')):
        script = bin_dir / name
        script.write_text(f'#!/bin/sh\nexec {argv} "$@"\n')
        script.chmod(0o755)
    env = dict(os.environ, PATH=f"{bin_dir}{os.pathsep}{os.environ['PATH']}",
               PYTHONPATH=os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]))
    env.pop("CI", None)
    return work, env


def run_block(block: Block, base: Path) -> tuple[list[str], int]:
    """(failures, commands run) of one block, run in a fresh folder under ``base``."""
    work, env = folder(base)
    if block.language == "python":
        # Blank lines before the code: a traceback's line numbers are the page's.
        script = work / (str(block.page.relative_to(ROOT)).replace("/", "_") + ".py")
        script.write_text("\n" * (block.line - 1) + block.text)
        result = subprocess.run([sys.executable, script.name], cwd=work, env=env,
                                capture_output=True, text=True, timeout=120)
        return ([] if result.returncode == 0 else
                [f"{block.where}: the Python block failed (traceback lines are the page's)\n"
                 f"{result.stderr}"]), 1
    if block.language == "console":
        first, *expected = block.text.rstrip("\n").split("\n")
        if not first.startswith("$ "):
            return [f"{block.where}: a console block starts with '$ command'"], 0
        result = subprocess.run(["bash", "-c", first[2:]], cwd=work, env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, timeout=120)
        printed = result.stdout.rstrip("\n").split("\n")
        return ([] if printed == expected else
                [f"{block.where}: {first!r} printed\n{result.stdout}"]), 1
    failures, ran = [], 0
    for line, command in commands(block):
        if excluded(command):
            continue
        result = subprocess.run(["bash", "-c", small(command)], cwd=work, env=env,
                                capture_output=True, text=True, timeout=120)
        ran += 1
        if result.returncode != 0:
            failures.append(f"{block.page.relative_to(ROOT)}:{line}: {command.splitlines()[0]!r} "
                            f"exited {result.returncode} (run as {small(command)!r})\n"
                            f"{result.stdout}{result.stderr}")
            break  # the block's later commands may need this one's output
    return failures, ran


@pytest.fixture(scope="module")
def results(request, tmp_path_factory) -> dict[str, tuple[list[str], int]]:
    """Every selected block's result, JOBS blocks at a time (each is a few processes that
    mostly compile shaders on one core, so two at a time halve the test's time)."""
    blocks = [item.callspec.params["block"] for item in request.session.items
              if item.module.__name__ == __name__ and "block" in getattr(item, "callspec", item).__dict__.get("params", {})]
    # The folders are made here, not in the threads: tmp_path_factory is not thread-safe
    # (two threads creating its base folder at once fail with FileExistsError).
    folders = [tmp_path_factory.mktemp("block") for _ in blocks]
    with ThreadPoolExecutor(JOBS) as pool:
        done = pool.map(run_block, blocks, folders)
        return {block.where: result for block, result in zip(blocks, done)}


RUN = ("bash", "console", "python")


@pytest.mark.parametrize("block", [pytest.param(b, id=b.where) for b in all_blocks() if b.language in RUN])
def test_block(block, results):
    failures, ran = results[block.where]
    assert not failures, "\n".join(failures)
    if not ran:
        pytest.skip(f"{block.where}: every command is in EXCLUDED: " + "; ".join(
            excluded(command) for _, command in commands(block)))
