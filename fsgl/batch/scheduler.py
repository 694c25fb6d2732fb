"""The jobs waiting for a worker, handed out so that each worker stays on its scene.

A worker keeps a Renderer per scene (geometry, BVH, compiled programs), so it is given
more jobs of the scene it rendered last while any are left, and otherwise jobs of the
scene that the fewest workers are on. Within a scene the spec's order holds: jobs under
one map are neighbours, and a worker changes its map textures rarely.
"""

from __future__ import annotations

from collections import Counter, deque
from pathlib import Path
from typing import Iterable

from fsgl.batch.jobs import Job


class JobQueue:
    def __init__(self, jobs: Iterable[Job]) -> None:
        self._by_scene: dict[Path, deque[Job]] = {}
        self._count = 0
        for job in jobs:
            self._by_scene.setdefault(job.scene, deque()).append(job)
            self._count += 1

    def __len__(self) -> int:
        return self._count

    def put_back(self, job: Job) -> None:
        """A job to try again: first in its scene's line."""
        self._by_scene.setdefault(job.scene, deque()).appendleft(job)
        self._count += 1

    def take(self, last_scene: Path | None, busy: Counter[Path]) -> Job | None:
        """The next job for a worker whose last job was of ``last_scene``; ``busy`` counts the
        workers on each scene now. None when no job is left."""
        line = self._by_scene.get(last_scene) if last_scene is not None else None
        if not line:
            waiting = [scene for scene, jobs in self._by_scene.items() if jobs]
            if not waiting:
                return None
            line = self._by_scene[min(waiting, key=lambda scene: busy[scene])]  # first of the least busy
        self._count -= 1
        return line.popleft()
