"""The Ray pool: the same batch workers as Ray actors, on one machine or a cluster.

One GPU per actor where the cluster has GPUs (Ray sets CUDA_VISIBLE_DEVICES for each, and
create_headless_context takes its EGL device from it), CPU slots otherwise: each actor
then reserves its share of the CPUs and gives llvmpipe that many threads. Every node needs
fsgl installed (pip install 'fsgl[ray]') and the spec's scenes and maps at the same paths;
the outputs come back to this process, which writes them.

Without an address, Ray is started on this machine bound to the loopback only: every
process listens on 127.0.0.1 and talks to 127.0.0.1, with no dashboard and no usage
statistics sent anywhere.
"""

from __future__ import annotations

import logging
import os
import sys
from typing import Any

from fsgl.batch.jobs import Job, OutputOptions
from fsgl.batch.pool import EXIT_WAIT_S, START_TIMEOUT_S, Event, Finished, Lost
from fsgl.batch.worker import JobOutcome, RenderWorker
from fsgl.errors import FsglError

LOOPBACK = "127.0.0.1"
# Read when ray is first imported: the first keeps Ray from swapping 127.0.0.1 for the
# machine's network address (Ray treats a machine as a possible cluster node unless told
# otherwise), the second keeps its usage statistics at home.
LOOPBACK_ENVIRONMENT = {"RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0", "RAY_USAGE_STATS_ENABLED": "0"}


def import_ray() -> Any:
    try:
        import ray
    except ImportError:
        raise FsglError("--ray needs Ray: pip install 'fsgl[ray]'") from None
    return ray


def start_local_ray(num_cpus: int | None = None) -> None:
    """Start Ray on this machine, bound to 127.0.0.1 only (what `fsgl batch --ray` does
    without an address). FsglError if Ray was imported too early to be kept there."""
    os.environ.update(LOOPBACK_ENVIRONMENT)
    ray = import_ray()
    ray.init(_node_ip_address=LOOPBACK, include_dashboard=False, num_cpus=num_cpus,
             logging_level=logging.WARNING, log_to_driver=False)
    if ray.util.get_node_ip_address() != LOOPBACK:
        ray.shutdown()
        raise FsglError(f"Ray was imported before fsgl could keep it on {LOOPBACK}: set "
                        f"RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0 before importing ray, or give --ray an address")


class BatchActor:
    """The body of each Ray actor: a RenderWorker, or why it could not start."""

    def __init__(self, outputs: OutputOptions, threads: int | None) -> None:
        try:
            self.worker: RenderWorker | None = RenderWorker(outputs, threads)
            self.problem = None
        except FsglError as exc:
            self.worker, self.problem = None, str(exc)

    def hello(self) -> tuple[str, str]:
        return ("ready", self.worker.device) if self.worker is not None else ("failed", str(self.problem))

    def run(self, job: Job) -> JobOutcome:
        assert self.worker is not None
        return self.worker.run(job)

    def close(self) -> None:
        """Release the worker's GL context and scratch folder: Ray ends an actor without
        running its finalizers."""
        if self.worker is not None:
            self.worker.close()
            self.worker = None


class RayPool:
    def __init__(self, address: str | None, workers: int | None, outputs: OutputOptions, jobs: int) -> None:
        """Actors on the Ray instance this process already has, else on the cluster at
        ``address``, else on a loopback instance started here (and shut down in close)."""
        # Not imported here before it is needed: start_local_ray must set Ray's environment first.
        imported = sys.modules.get("ray")
        self._started = not (imported is not None and imported.is_initialized())
        if self._started and address is None:
            start_local_ray()
        elif self._started:
            try:
                import_ray().init(address=address, logging_level=logging.WARNING, log_to_driver=False)
            except Exception as exc:  # ConnectionError and others: say where it failed
                raise FsglError(f"cannot reach the Ray cluster at {address}: {' '.join(str(exc).split())}") from None
        self._ray = ray = import_ray()
        self._options, self._threads, slots = self._placement(workers)
        self._actor_class = ray.remote(max_restarts=0)(BatchActor)
        self._outputs = outputs
        self._actors: dict[int, Any] = {}
        self._pending: dict[int, Any] = {}  # slot -> the ObjectRef of its job
        self.devices: dict[int, str] = {}
        count = min(workers or slots, jobs)
        for slot in range(count):
            self._actors[slot] = self._actor_class.options(**self._options).remote(outputs, self._threads)
        problems = [self._handshake(slot) for slot in range(count)]
        if not self.devices:
            self.close()
            raise FsglError(f"no batch worker started on Ray: {next(p for p in problems if p)}")

    def _placement(self, workers: int | None) -> tuple[dict[str, Any], int | None, int]:
        """Each actor's resources, llvmpipe's threads, and the slots the cluster has."""
        resources = self._ray.cluster_resources()
        gpus, cpus = int(resources.get("GPU", 0)), int(resources.get("CPU", 0))
        slots = gpus or cpus
        if slots < 1:
            raise FsglError("the Ray cluster has neither GPUs nor CPUs to run batch workers on")
        if workers is not None and workers > slots:
            raise FsglError(f"--workers {workers} is more than the Ray cluster's {slots} "
                            f"{'GPUs' if gpus else 'CPUs'}")
        if gpus:
            return {"num_gpus": 1, "num_cpus": 1}, None, slots
        largest_node = max((int(node["Resources"].get("CPU", 0)) for node in self._ray.nodes() if node["Alive"]),
                           default=1)
        threads = max(1, min(largest_node, cpus // (workers or slots)))
        return {"num_cpus": threads}, threads, slots

    def _handshake(self, slot: int) -> str | None:
        ray = self._ray
        try:
            kind, payload = ray.get(self._actors[slot].hello.remote(), timeout=START_TIMEOUT_S)
        except ray.exceptions.GetTimeoutError:
            kind, payload = "failed", f"it did not start within {START_TIMEOUT_S:.0f} s"
        except ray.exceptions.RayActorError as exc:
            kind, payload = "failed", f"its actor died while starting: {_first_line(exc)}"
        if kind == "ready":
            self.devices[slot] = payload
            return None
        ray.kill(self._actors.pop(slot))
        return payload

    def submit(self, slot: int, job: Job) -> None:
        self._pending[slot] = self._actors[slot].run.remote(job)

    def wait(self, timeout: float) -> list[Event]:
        ray = self._ray
        slots = {ref: slot for slot, ref in self._pending.items()}
        if not slots:
            return []
        done, rest = ray.wait(list(slots), num_returns=1, timeout=timeout)
        if done and rest:
            done += ray.wait(rest, num_returns=len(rest), timeout=0)[0]
        events: list[Event] = []
        for ref in done:
            slot = slots[ref]
            del self._pending[slot]
            try:
                events.append(Finished(slot, ray.get(ref)))
            except ray.exceptions.RayActorError as exc:
                events.append(Lost(slot, f"(a Ray actor) died: {_first_line(exc)}"))
                self.devices.pop(slot, None)
                ray.kill(self._actors.pop(slot))
        return events

    def restart(self, slot: int) -> str | None:
        self._actors[slot] = self._actor_class.options(**self._options).remote(self._outputs, self._threads)
        return self._handshake(slot)

    def close(self, wait: bool = True) -> None:
        if wait and self._actors:  # each actor cleans up first; one that cannot is killed all the same
            try:
                self._ray.get([actor.close.remote() for actor in self._actors.values()], timeout=EXIT_WAIT_S)
            except Exception:  # noqa: BLE001 - Ray's errors for dead or stuck actors have many types
                pass
        for actor in self._actors.values():
            self._ray.kill(actor)
        self._actors.clear()
        self._pending.clear()
        self.devices.clear()
        if self._started:
            self._ray.shutdown()


def _first_line(exc: BaseException) -> str:
    return next((line.strip() for line in str(exc).splitlines() if line.strip()), type(exc).__name__)
