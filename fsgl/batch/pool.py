"""What a pool of batch workers offers the batch: numbered slots, jobs in, events out.

A slot holds one worker and at most one job; the batch (fsgl/batch/run.py) knows which
job each slot holds, so a worker that dies loses that job and nothing else.
fsgl/batch/local.py (processes) and fsgl/batch/ray_backend.py (Ray actors) implement it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, Union

from fsgl.batch.jobs import Job
from fsgl.batch.worker import JobOutcome

# A worker that does not start within this long (GL context, imports) counts as failed.
START_TIMEOUT_S = 300.0
EXIT_WAIT_S = 5.0  # an idle worker releases its GL context and exits well within this


@dataclass(frozen=True)
class Finished:
    slot: int
    outcome: JobOutcome


@dataclass(frozen=True)
class Lost:
    """The slot's worker died (its job, if any, is lost); ``reason`` completes "the worker ..."."""

    slot: int
    reason: str


Event = Union[Finished, Lost]


class WorkerPool(Protocol):
    devices: dict[int, str]  # the slots whose workers are up -> their GL renderer

    def submit(self, slot: int, job: Job) -> None: ...

    def wait(self, timeout: float) -> list[Event]:
        """The events of the slots that hold jobs, waiting up to ``timeout`` s for the first."""
        ...

    def restart(self, slot: int) -> str | None:
        """A new worker in a lost slot; None, or why it did not start."""
        ...

    def close(self, wait: bool = True) -> None:
        """End every worker; ``wait`` False: at once, abandoning jobs under way."""
        ...
