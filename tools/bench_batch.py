"""Renders per second of `fsgl batch` for 1, 2, ... workers, local and on Ray, against a
shell loop of `fsgl render` processes, for small and medium renders; one run.

Every job is the default scene under the default map turned by another angle (a
relighting sweep), `mis` at M = 32. "renders/s" is a batch's jobs over its whole
run_batch call: worker start-up, GL contexts and shader compilation included. "steady"
leaves the start out: renders per second from the moment as many images as workers were
done to the last. Ray's own start (once, on 127.0.0.1, with as many CPU slots as the
cores) is in neither; its actors' start is in the first. The shell loop runs `python -m
fsgl render` once per image, one after the other, as `for r in ...; do fsgl render ...;
done` does. "CPU s" is the processor time per image of this process and its children
(the shell loop's processes, the local pool's workers; Ray's actors are not its children):
what a render costs whatever else the machine runs.

    python tools/bench_batch.py [--workers 1,2,4] [--small-jobs 96] [--medium-jobs 6]
                                [--shell-jobs 4] [--no-ray]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from fsgl.batch import BatchReport, BatchSummary, run_batch
from fsgl.batch.run import available_cores

SIZES = {"small": (64, 48), "medium": (512, 384)}


def spec(jobs: int, width: int, height: int) -> dict:
    return {"batch": {"scenes": [str(Path(__file__).resolve().parents[1] / "assets" / "scenes" / "default.toml")],
                      "env_rotations": [round(360 * k / jobs, 3) for k in range(jobs)],
                      "width": width, "height": height}}


def cpu_seconds() -> float:
    """User and system time of this process and its reaped children so far."""
    return sum(r.ru_utime + r.ru_stime for r in (resource.getrusage(resource.RUSAGE_SELF),
                                                   resource.getrusage(resource.RUSAGE_CHILDREN)))


def shell_loop(jobs: int, width: int, height: int, folder: Path) -> float:
    start = time.perf_counter()
    for k in range(jobs):
        subprocess.run([sys.executable, "-m", "fsgl", "render", "--quiet", "--width", str(width), "--height",
                        str(height), "--env-rotation", str(round(360 * k / jobs, 3)), "--out",
                        str(folder / f"{k}.exr")], check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


class Samples(BatchReport):
    """Records (time, images done) at every progress call of a batch instead of printing."""

    def __init__(self) -> None:
        super().__init__(None)
        self.samples: list[tuple[float, int]] = []

    def progress(self, summary: BatchSummary, force: bool = False) -> None:
        self.samples.append((time.perf_counter(), summary.rendered))

    def steady_rate(self, workers: int) -> float:
        (t0, n0), (t1, n1) = next(s for s in self.samples if s[1] >= workers), self.samples[-1]
        return (n1 - n0) / (t1 - t0) if n1 > n0 else float("nan")


def batch(jobs: int, width: int, height: int, folder: Path, workers: int, ray: bool) -> tuple[float, float]:
    """(renders/s of the whole call, steady renders/s)."""
    samples = Samples()
    start = time.perf_counter()
    summary = run_batch(spec(jobs, width, height), folder, workers=workers, ray=ray or None, report=samples)
    seconds = time.perf_counter() - start
    assert summary.rendered == jobs and not summary.failed, summary.describe()
    return jobs / seconds, samples.steady_rate(workers)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", default=",".join(str(n) for n in range(1, available_cores() + 1)),
                        help="worker counts to measure (default 1..the cores)")
    parser.add_argument("--small-jobs", type=int, default=96)
    parser.add_argument("--medium-jobs", type=int, default=6)
    parser.add_argument("--shell-jobs", type=int, default=4, help="images of the shell loop, per size")
    parser.add_argument("--no-ray", action="store_true")
    args = parser.parse_args()
    counts = [int(n) for n in args.workers.split(",")]
    if not args.no_ray:
        from fsgl.batch.ray_backend import start_local_ray
        start_local_ray()
    print(f"{available_cores()} cores; load average {os.getloadavg()[0]:.1f} at the start")
    for size, (width, height) in SIZES.items():
        jobs = args.small_jobs if size == "small" else args.medium_jobs
        with tempfile.TemporaryDirectory() as tmp:
            shell_jobs = min(args.shell_jobs, jobs)
            cpu = cpu_seconds()
            shell_rate = shell_jobs / shell_loop(shell_jobs, width, height, Path(tmp))
            shell_cpu = (cpu_seconds() - cpu) / shell_jobs
            print(f"\n{size} ({width}x{height}), {jobs} jobs a batch, shell loop {shell_jobs} images")
            print(f"{'':<20}{'renders/s':>10}{'x shell':>9}{'x 1 worker':>12}{'steady':>9}{'x 1 worker':>12}"
                  f"{'CPU s':>8}")
            print(f"{'shell loop':<20}{shell_rate:>10.3f}{1.0:>9.1f}{'':>33}{shell_cpu:>8.2f}", flush=True)
            for backend in ("local", "ray") if not args.no_ray else ("local",):
                first: tuple[float, float] | None = None
                for count in counts:
                    label = f"{backend}, {count} worker{'s' if count > 1 else ''}"
                    if backend == "ray" and count > available_cores():
                        print(f"{label:<20}  (more workers than Ray's CPU slots)")
                        continue
                    cpu = cpu_seconds()
                    rate, steady = batch(jobs, width, height, Path(tmp) / f"{backend}{count}", count, backend == "ray")
                    per_image = f"{(cpu_seconds() - cpu) / jobs:>8.2f}" if backend == "local" else f"{'-':>8}"
                    first = first or (rate, steady)
                    print(f"{label:<20}{rate:>10.3f}{rate / shell_rate:>9.1f}{rate / first[0]:>12.2f}"
                          f"{steady:>9.3f}{steady / first[1]:>12.2f}{per_image}", flush=True)
    print(f"\nload average {os.getloadavg()[0]:.1f} at the end")


if __name__ == "__main__":
    main()
