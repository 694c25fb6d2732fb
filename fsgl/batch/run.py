"""run_batch: the jobs of a spec on a pool of workers, resumable, nothing lost.

This process alone writes into the output folder: a worker hands back its job's encoded
files, they are written atomically (fsgl/atomic.py), and only then is the job's line
appended to the manifest. So at any interruption, a kill of any process included, every
file is whole or absent and every manifest line names whole files; a rerun skips what the
manifest and the checksums show done and renders the rest.
"""

from __future__ import annotations

import os
import time
from collections import Counter
from dataclasses import replace
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Mapping

from fsgl.atomic import create_folder, remove_temporaries, write_atomically
from fsgl.batch.jobs import Job, OutputOptions
from fsgl.batch.local import LocalPool
from fsgl.batch.manifest import Manifest, is_finished
from fsgl.batch.pool import Event, Finished, Lost, WorkerPool
from fsgl.batch.progress import BatchReport, BatchSummary
from fsgl.batch.scheduler import JobQueue
from fsgl.batch.spec import BatchSpec, load_spec
from fsgl.batch.worker import JobOutcome
from fsgl.dataset.write import write_dataset
from fsgl.errors import FsglError

DEFAULT_RETRY = 2
WAIT_S = 0.2  # how often the progress line moves while every worker is busy


def available_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def run_batch(spec: BatchSpec | str | Path | Mapping[str, Any], out_dir: str | Path, *, workers: int | None = None,
              ray: bool | str | None = None, retry: int = DEFAULT_RETRY, png: bool = False,
              report: BatchReport | None = None) -> BatchSummary:
    """Render every job of ``spec`` (a BatchSpec, a spec file or its dict) into ``out_dir``
    that an earlier run has not finished.

    ``workers``: processes (default: the cores) or, with ``ray``, actors (default: the
    cluster's GPUs, else its CPUs). ``ray``: None or False, local processes; True, Ray (the
    instance this process has, else one started on 127.0.0.1); a string, the address of a
    Ray cluster. A job that fails with an unexpected error or whose worker dies is tried up
    to ``retry`` more times; one refused for its input (fsgl's one-line errors) is not.
    ``png``: PNGs as well, whatever the spec says. A data set spec's files (fsgl.dataset.write)
    are written when every frame is done. Failed jobs are in the summary and the manifest; KeyboardInterrupt (and the CLI's SIGTERM) ends the workers and propagates.
    """
    batch = spec if isinstance(spec, BatchSpec) else load_spec(spec)
    outputs = replace(batch.outputs, png=batch.outputs.png or png)
    folder = create_folder(Path(out_dir))
    report = report or BatchReport(None)
    with Manifest(folder) as manifest:
        records = manifest.records()
        remove_temporaries(folder, {name for job in batch.jobs for name in job.file_names(outputs)})
        todo = [job for job in batch.jobs if not is_finished(records.get(job.id), job, outputs, folder)]
        run = _Run(todo, outputs, folder, manifest, retry, report,
                   BatchSummary(len(batch.jobs), len(batch.jobs) - len(todo), manifest=manifest.path))
        if todo:
            run.drive(_pool(workers, ray, outputs, len(todo)))
    if batch.dataset is not None and not run.summary.failed:
        run.summary.dataset_files = tuple(write_dataset(batch.dataset, folder))
    return run.summary


def _pool(workers: int | None, ray: bool | str | None, outputs: OutputOptions, jobs: int) -> WorkerPool:
    if ray is None or ray is False:
        count = min(workers or available_cores(), jobs)
        return LocalPool(count, outputs, threads=max(1, available_cores() // count))
    from fsgl.batch.ray_backend import RayPool  # Ray is an optional extra

    return RayPool(None if ray is True else str(ray), workers, outputs, jobs)


class _Run:
    """One run of a batch: which slot holds which job, the attempts, the summary."""

    def __init__(self, todo: list[Job], outputs: OutputOptions, folder: Path, manifest: Manifest, retry: int,
                 report: BatchReport, summary: BatchSummary) -> None:
        self.queue, self.outputs, self.folder, self.manifest = JobQueue(todo), outputs, folder, manifest
        self.retry, self.report, self.summary = retry, report, summary
        self.held: dict[int, Job] = {}          # slot -> its job
        self.last_scene: dict[int, Path] = {}   # slot -> the scene of its last job
        self.attempts: Counter[str] = Counter()  # job id -> its tries that have ended
        self.device_of: dict[int, str] = {}      # slot -> the GL renderer of its worker
        self.warned: set[str] = set()
        self.start = time.perf_counter()

    def drive(self, pool: WorkerPool) -> None:
        try:
            self.summary.workers = len(pool.devices)
            self.summary.devices = tuple(sorted(set(pool.devices.values())))
            while len(self.queue) or self.held:
                self._dispatch(pool)
                if not self.held:
                    raise FsglError("no batch worker is left to render the remaining jobs")
                for event in pool.wait(WAIT_S):
                    self._handle(event, pool)
                self._tick()
        except BaseException:
            pool.close(wait=False)  # an interrupt or an error: jobs under way are abandoned
            self._tick(force=True)
            self.report.end()
            raise
        pool.close()
        self._tick(force=True)
        self.report.end()

    def _tick(self, force: bool = False) -> None:
        self.summary.seconds = time.perf_counter() - self.start
        self.report.progress(self.summary, force)

    def _dispatch(self, pool: WorkerPool) -> None:
        busy = Counter(job.scene for job in self.held.values())
        for slot in sorted(set(pool.devices) - set(self.held)):
            job = self.queue.take(self.last_scene.get(slot), busy)
            if job is None:
                return
            pool.submit(slot, job)
            self.held[slot], self.device_of[slot] = job, pool.devices[slot]
            busy[job.scene] += 1

    def _handle(self, event: Event, pool: WorkerPool) -> None:
        job = self.held.pop(event.slot, None)
        if job is not None:
            self.attempts[job.id] += 1
        if isinstance(event, Finished):
            assert job is not None and job.id == event.outcome.job_id
            self.last_scene[event.slot] = job.scene
            self._dispatch(pool)  # the worker renders on while its files are written
            self._finish(job, event.outcome)
            return
        assert isinstance(event, Lost)
        self.last_scene.pop(event.slot, None)
        if job is not None:
            self._retry_or_fail(job, f"its worker {event.reason}", retryable=True,
                                device=self.device_of.get(event.slot))
        problem = pool.restart(event.slot)
        if problem:
            self.report.notice(f"fsgl: a batch worker could not be restarted: {problem}")

    def _finish(self, job: Job, outcome: JobOutcome) -> None:
        for message in outcome.warnings:
            if message not in self.warned:
                self.warned.add(message)
                self.report.notice(f"fsgl: warning: {message} (job {job.id})")
        if outcome.error is not None:
            self._retry_or_fail(job, outcome.error, outcome.retryable, outcome)
            return
        try:
            for suffix, data in outcome.files.items():
                write_atomically(self.folder / (job.id + suffix), lambda tmp, data=data: tmp.write_bytes(data))
        except FsglError as exc:  # a full disk: this job fails; the batch goes on
            self._fail(job, str(exc), outcome)
            return
        checksums = {job.id + suffix: checksum for suffix, checksum in outcome.checksums.items()}
        self.manifest.append(self._record(job, "done", outcome, outputs=checksums))
        self.summary.rendered += 1

    def _retry_or_fail(self, job: Job, error: str, retryable: bool, outcome: JobOutcome | None = None,
                       device: str | None = None) -> None:
        if retryable and self.attempts[job.id] <= self.retry:
            self.report.notice(f"fsgl: job {job.id}: {error}; trying again "
                               f"({self.attempts[job.id]} of {self.retry} retries)")
            self.queue.put_back(job)
        else:
            self._fail(job, error, outcome, device)

    def _fail(self, job: Job, error: str, outcome: JobOutcome | None = None, device: str | None = None) -> None:
        self.report.notice(f"fsgl: job {job.id} failed: {error}")
        self.manifest.append(self._record(job, "failed", outcome, error=error, device=device))
        self.summary.failed.append(job.id)

    def _record(self, job: Job, status: str, outcome: JobOutcome | None, device: str | None = None,
                **extra: Any) -> dict[str, Any]:
        record: dict[str, Any] = {
            "id": job.id, "status": status, "settings": job.settings(),
            "attempts": self.attempts[job.id],
            "seconds": round(outcome.seconds, 4) if outcome else None,
            "device": outcome.device if outcome else device, "worker": outcome.worker if outcome else None,
            "finished": datetime.now(timezone.utc).isoformat(timespec="seconds"), **extra}
        if self.outputs.png:
            record["exposure"] = self.outputs.exposure
        if outcome and outcome.warnings:
            record["warnings"] = list(outcome.warnings)
        return record
