"""Progress (fsgl/progress.py): a bar with rate and time left on a terminal, one final line
elsewhere, nothing with --quiet; `fsgl render` and `fsgl compare` as a user runs them."""

from __future__ import annotations

import io
import os
import re
import subprocess
import sys

from fsgl.cli import main
from fsgl.compare.command import DEFAULT_ENVIRONMENTS
from fsgl.progress import Progress

from conftest import open_terminal, read_terminal

# `reference` at M = 128 renders two passes of 64.
TWO_PASSES = ["render", "--sampler", "reference", "--spp", "128", "--width", "24", "--height", "18", "--aa", "1"]


def run_render(tmp_path, *args: str, stderr=subprocess.PIPE) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "fsgl", *TWO_PASSES, "--out", str(tmp_path / "x.exr"), *args],
                          stdout=subprocess.PIPE, stderr=stderr, text=True, timeout=300)


def test_render_not_on_a_terminal_prints_one_final_line(tmp_path):
    result = run_render(tmp_path)
    assert result.returncode == 0, result.stderr
    assert re.fullmatch(r"reference: 2/2 passes in \d+\.\d\d s\n", result.stderr), result.stderr


def test_render_quiet_prints_no_progress(tmp_path):
    result = run_render(tmp_path, "--quiet")
    assert result.returncode == 0 and result.stderr == ""
    assert result.stdout.startswith("wrote ")


def test_render_on_a_terminal_shows_rate_and_time_left(tmp_path):
    controller, terminal = open_terminal()
    try:
        result = run_render(tmp_path, stderr=terminal)
        os.close(terminal)
        shown = read_terminal(controller).decode()
    finally:
        os.close(controller)
    assert result.returncode == 0
    assert "2/2" in shown and "pass/s" in shown  # the rate
    assert re.search(r"\[\d\d:\d\d<\d\d:\d\d", shown)  # elapsed < time left
    assert "Traceback" not in shown


def test_compare_not_on_a_terminal_prints_one_final_line_counting_every_render(tmp_path, capsys):
    args = ["compare", "--samplers", "brdf,env", "--env", str(DEFAULT_ENVIRONMENTS[0]), "--width", "16",
            "--height", "12", "--spp", "2", "--reference-spp", "8", "--convergence", "1,2",
            "--out-dir", str(tmp_path), "--no-warmup"]
    assert main(args) == 0
    # one reference + 2 samplers, then 2 samplers at 2 values of M: 7 renders
    assert re.fullmatch(r"compare: 7/7 renders in \d+\.\d\d s\n", capsys.readouterr().err)


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_notes_go_above_the_bar_on_a_terminal_only():
    terminal, log = Terminal(), io.StringIO()
    for stream in (terminal, log):
        with Progress("compare", "render", 2, stream=stream) as progress:
            progress.advance("overcast: brdf M=2 0.10 s")
            progress.advance("overcast: env M=2 0.10 s")
    assert "overcast: brdf M=2" in terminal.getvalue() and "2/2" in terminal.getvalue()
    assert re.fullmatch(r"compare: 2/2 renders in \d+\.\d\d s\n", log.getvalue())


def test_failed_work_ends_without_the_final_line():
    log = io.StringIO()
    try:
        with Progress("mis", "pass", stream=log) as progress:
            progress.update(1, 3)
            raise RuntimeError("the driver ran out of memory")
    except RuntimeError:
        pass
    assert log.getvalue() == ""
