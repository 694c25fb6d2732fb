"""The local pool: batch workers as processes on this machine, one pipe each.

Each process creates its own GL context (fsgl/batch/worker.py) and ignores SIGINT: Ctrl-C
at a terminal reaches the whole process group, and the batch, not each worker, decides
what an interrupt ends. A worker that dies (SIGKILL, a driver crash) shows as its pipe's
end and its exit status; the batch then gives its job to another worker.
"""

from __future__ import annotations

import itertools
import multiprocessing
import shutil
import signal
import sys
import tempfile
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait as wait_for
from pathlib import Path
from typing import Any

from fsgl.batch.jobs import Job, OutputOptions
from fsgl.batch.pool import EXIT_WAIT_S, START_TIMEOUT_S, Event, Finished, Lost
from fsgl.batch.worker import RenderWorker
from fsgl.errors import FsglError


@dataclass
class _Process:
    process: Any  # multiprocessing's SpawnProcess
    conn: Connection
    scratch: Path  # the worker's folder for encoding files, removed when it has ended


class LocalPool:
    def __init__(self, workers: int, outputs: OutputOptions, threads: int | None) -> None:
        """``workers`` processes started at once (imports and GL contexts in parallel);
        FsglError with the first one's reason if none starts."""
        self._context = multiprocessing.get_context("spawn")  # no GL state is inherited
        self._outputs, self._threads = outputs, threads
        # The workers' scratch folders live here and are removed by this process, so that a
        # worker killed in mid job (SIGKILL, a driver crash, an interrupt) leaves none behind.
        self._scratch = Path(tempfile.mkdtemp(prefix="fsgl-batch-"))
        self._spawned = itertools.count()  # numbers the scratch folders
        self._workers: dict[int, _Process] = {}
        self.devices: dict[int, str] = {}
        for slot in range(workers):
            self._spawn(slot)
        problems = [self._handshake(slot) for slot in range(workers)]
        if not self.devices:
            self.close()
            raise FsglError(f"no batch worker started: {next(p for p in problems if p)}{_main_module_hint()}")

    def _spawn(self, slot: int) -> None:
        conn, child = self._context.Pipe()
        scratch = self._scratch / f"worker-{next(self._spawned)}"
        process = self._context.Process(target=_worker_main, args=(child, self._outputs, self._threads, scratch),
                                        name=f"fsgl-batch-{slot}", daemon=True)
        process.start()
        child.close()  # so that the worker's death ends the pipe here
        self._workers[slot] = _Process(process, conn, scratch)

    def _handshake(self, slot: int) -> str | None:
        worker = self._workers[slot]
        problem = None
        if not wait_for([worker.conn, worker.process.sentinel], START_TIMEOUT_S):
            problem = f"it did not start within {START_TIMEOUT_S:.0f} s"
        else:
            try:
                kind, payload = worker.conn.recv()
                if kind == "ready":
                    self.devices[slot] = payload
                    return None
                problem = payload
            except (EOFError, OSError):
                worker.process.join()
                problem = f"it {exit_reason(worker.process.exitcode)} while starting"
        self._end(slot, wait=False)
        return problem

    def submit(self, slot: int, job: Job) -> None:
        try:
            self._workers[slot].conn.send(job)
        except OSError:  # dying: its end shows in wait()
            pass

    def wait(self, timeout: float) -> list[Event]:
        workers = list(self._workers.items())
        ready = set(wait_for([w.conn for _, w in workers] + [w.process.sentinel for _, w in workers], timeout))
        events: list[Event] = []
        for slot, worker in workers:
            if worker.conn not in ready and worker.process.sentinel not in ready:
                continue
            try:
                if worker.conn.poll():
                    events.append(Finished(slot, worker.conn.recv()))
                    continue
            except (EOFError, OSError):
                pass
            if not worker.process.is_alive():
                worker.process.join()
                events.append(Lost(slot, exit_reason(worker.process.exitcode)))
                self._end(slot, wait=False)
        return events

    def restart(self, slot: int) -> str | None:
        self._spawn(slot)
        return self._handshake(slot)

    def close(self, wait: bool = True) -> None:
        for slot in list(self._workers):
            self._end(slot, wait)
        shutil.rmtree(self._scratch, ignore_errors=True)

    def _end(self, slot: int, wait: bool) -> None:
        worker = self._workers.pop(slot)
        self.devices.pop(slot, None)
        if wait and worker.process.is_alive():
            try:
                worker.conn.send(None)
            except OSError:
                pass
            worker.process.join(EXIT_WAIT_S)
        if worker.process.is_alive():
            worker.process.terminate()  # SIGTERM: the worker writes nothing, so nothing is cut short
            worker.process.join(EXIT_WAIT_S)
        if worker.process.is_alive():
            worker.process.kill()
            worker.process.join()
        shutil.rmtree(worker.scratch, ignore_errors=True)
        worker.conn.close()


def exit_reason(code: int | None) -> str:
    """How a process ended, to follow "the worker": "was killed by SIGKILL", "exited with status 3"."""
    if code is not None and code < 0:
        try:
            return f"was killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"was killed by signal {-code}"
    return f"exited with status {code}"


def _main_module_hint() -> str:
    """Why workers of a script die at once: each imports the script again (spawn), and an
    unguarded run_batch there starts workers of its own, which multiprocessing refuses."""
    main = sys.modules.get("__main__")
    if main is not None and getattr(main, "__spec__", None) is None and getattr(main, "__file__", None):
        return f" (if {main.__file__} calls run_batch, it must do so under `if __name__ == \"__main__\":`)"
    return ""


def _worker_main(conn: Connection, outputs: OutputOptions, threads: int | None, scratch: Path) -> None:
    """A worker process: a RenderWorker, then jobs from the pipe until None or its end."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        worker = RenderWorker(outputs, threads, scratch)
    except FsglError as exc:
        conn.send(("failed", str(exc)))
        return
    conn.send(("ready", worker.device))
    try:
        while (job := conn.recv()) is not None:
            conn.send(worker.run(job))
    except (EOFError, OSError):
        pass  # the batch has gone
    finally:
        worker.close()
