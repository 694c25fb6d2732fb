"""Where the test suite's CPU time goes: a pytest plugin, and its report by file.

    PYTHONPATH=tools .venv/bin/python -m pytest -p suite_cpu -n 2 --dist loadgroup tests
    python tools/suite_cpu.py                  # the table, from $FSGL_SUITE_CPU_DIR

Per test, the plugin records the wall time and the CPU time of the process running it (its
GL threads included) and of the child processes it waited for (`fsgl` commands, batch
workers, the viewer), one JSON per pytest-xdist worker in FSGL_SUITE_CPU_DIR (default
/tmp/fsgl-suite-cpu). On two cores the suite is CPU-bound, so the CPU seconds, not the
wall seconds of --durations, say what a change saved. Children that outlive their test
(Ray's daemons) are not counted.
"""

from __future__ import annotations

import json
import os
import resource
import sys
import time
from collections import defaultdict
from pathlib import Path

import pytest

FOLDER = Path(os.environ.get("FSGL_SUITE_CPU_DIR", "/tmp/fsgl-suite-cpu"))
_rows: list[tuple[str, float, float, float]] = []  # (test id, wall, own CPU, children's CPU)


def _cpu(who: int) -> float:
    usage = resource.getrusage(who)
    return usage.ru_utime + usage.ru_stime


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    own, children, start = _cpu(resource.RUSAGE_SELF), _cpu(resource.RUSAGE_CHILDREN), time.perf_counter()
    yield
    _rows.append((item.nodeid, time.perf_counter() - start, _cpu(resource.RUSAGE_SELF) - own,
                  _cpu(resource.RUSAGE_CHILDREN) - children))


def pytest_sessionfinish(session):
    worker = os.environ.get("PYTEST_XDIST_WORKER")
    if worker is None and hasattr(session.config, "workerinput"):
        worker = session.config.workerinput.get("workerid")
    if _rows:  # the xdist controller runs no tests
        FOLDER.mkdir(parents=True, exist_ok=True)
        (FOLDER / f"cpu-{worker or 'main'}.json").write_text(json.dumps(_rows))


def report(folder: Path = FOLDER) -> str:
    """The CPU seconds by test file, most first, and each worker's wall and CPU."""
    files = sorted(folder.glob("cpu-*.json"))
    if not files:
        raise SystemExit(f"suite_cpu: no cpu-*.json in {folder}: run pytest with -p suite_cpu first")
    by_file: dict[str, list[float]] = defaultdict(lambda: [0, 0.0, 0.0, 0.0])
    lines = [f"{'file':30s} {'tests':>5s} {'wall':>7s} {'cpu':>7s} {'children':>8s}"]
    workers = []
    for path in files:
        rows = json.loads(path.read_text())
        for nodeid, wall, own, children in rows:
            entry = by_file[nodeid.split("::")[0].removeprefix("tests/")]
            entry[0] += 1
            entry[1] += wall
            entry[2] += own
            entry[3] += children
        workers.append(f"{path.stem[4:]}: wall {sum(r[1] for r in rows):.0f} s, "
                       f"CPU {sum(r[2] + r[3] for r in rows):.0f} s")
    for name, (count, wall, own, children) in sorted(by_file.items(), key=lambda kv: -kv[1][2] - kv[1][3]):
        lines.append(f"{name:30s} {count:5d} {wall:7.1f} {own:7.1f} {children:8.1f}")
    totals = [sum(entry[k] for entry in by_file.values()) for k in range(4)]
    lines.append(f"{'total':30s} {int(totals[0]):5d} {totals[1]:7.1f} {totals[2]:7.1f} {totals[3]:8.1f}")
    return "\n".join(lines + workers)


if __name__ == "__main__":
    print(report(Path(sys.argv[1]) if len(sys.argv) > 1 else FOLDER))
