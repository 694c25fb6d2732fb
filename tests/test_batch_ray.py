"""`fsgl batch --ray` on real Ray, on this machine and bound to the loopback only.

The module starts one Ray instance (fsgl's start_local_ray: what `fsgl batch --ray` does
without an address) and checks that every socket of every Ray process is on 127.0.0.1:
the tests send nothing to any other address. `ray` is imported only after it starts,
since Ray reads the loopback setting when it is first imported. The first test runs the
command line, which starts (and stops) a Ray instance of its own.
"""

from __future__ import annotations

import os
import signal
import threading
from pathlib import Path

import pytest

from fsgl.batch import BatchReport, run_batch
from fsgl.batch.ray_backend import start_local_ray
from fsgl.resources import ASSETS_DIR, DEFAULT_SCENE
from test_batch import SLOW, SMALL, assert_consistent, manifest_lines, run_cli, wait_for_lines, worker_pid, write_spec

# Under pytest-xdist (the README's test command) one worker runs this whole module:
# its tests share one local Ray instance.
pytestmark = pytest.mark.xdist_group("test_batch_ray")

# /proc/net addresses of 127.0.0.1 (IPv4, IPv4-mapped IPv6) and ::1, as the kernel prints them.
LOOPBACK = {"0100007F", "0000000000000000FFFF00000100007F", "00000000000000000000000001000000"}
LISTENING = "0A"


def descendants(pid: int) -> set[int]:
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            parent = int(stat.read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue
        children.setdefault(parent, []).append(int(stat.parent.name))
    found, todo = set(), [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            if child not in found:
                found.add(child)
                todo.append(child)
    return found


def internet_sockets(pids: set[int]) -> list[tuple[str, str, str, str]]:
    """(table, local address, remote address, state) of every IP socket the processes hold."""
    inodes = set()
    for pid in pids:
        try:
            for fd in Path(f"/proc/{pid}/fd").iterdir():
                target = os.readlink(fd)
                if target.startswith("socket:["):
                    inodes.add(target[8:-1])
        except OSError:  # gone meanwhile
            continue
    sockets = []
    for table in ("tcp", "tcp6", "udp", "udp6"):
        for line in Path(f"/proc/net/{table}").read_text().splitlines()[1:]:
            fields = line.split()
            if fields[9] in inodes:
                sockets.append((table, fields[1], fields[2], fields[3]))
    return sockets


def assert_loopback_only(pids: set[int]) -> int:
    sockets = internet_sockets(pids)
    for table, local, remote, state in sockets:
        assert local.split(":")[0] in LOOPBACK, (table, local, remote, state)
        remote_host = remote.split(":")[0]
        assert remote_host in LOOPBACK or (set(remote_host) == {"0"} and (state == LISTENING or table.startswith("udp"))), \
            (table, local, remote, state)
    return len(sockets)


def small_spec(folder: Path) -> Path:
    return write_spec(folder, {"scenes": [DEFAULT_SCENE], "envs": [ASSETS_DIR / "env" / "overcast.exr"],
                               "env_rotations": [0, 120], "seeds": [0, 1], **SMALL})


def test_the_command_line_starts_ray_on_the_loopback_and_renders_what_the_local_pool_does(tmp_path):
    spec = small_spec(tmp_path)
    process = run_cli(str(spec), "--ray", "--out-dir", str(tmp_path / "ray"), "--workers", "2")
    out, err = process.communicate(timeout=600)
    assert process.returncode == 0, err
    assert "batch: 4 jobs: 4 rendered" in out and "on 2 workers (llvmpipe" in out
    local = run_batch(spec, tmp_path / "local", workers=1)
    assert local.rendered == 4
    for record in manifest_lines(tmp_path / "ray"):
        name = f"{record['id']}.exr"
        assert (tmp_path / "ray" / name).read_bytes() == (tmp_path / "local" / name).read_bytes()


@pytest.fixture(scope="module")
def local_ray():
    start_local_ray(num_cpus=2)
    import ray

    assert ray.util.get_node_ip_address() == "127.0.0.1"
    assert assert_loopback_only(descendants(os.getpid())) > 0  # GCS, raylet and their agents listen
    yield ray
    ray.shutdown()


def test_ray_actors_render_the_jobs_on_the_instance_this_process_has(tmp_path, local_ray):
    summary = run_batch(small_spec(tmp_path), tmp_path / "out", ray=True)
    assert (summary.rendered, summary.failed, summary.workers) == (4, [], 2)
    records = manifest_lines(tmp_path / "out")
    assert {r["device"] for r in records} == {summary.devices[0]} and len({r["worker"] for r in records}) == 2
    assert os.getpid() not in {worker_pid(r) for r in records}
    assert_consistent(tmp_path / "out")
    assert local_ray.is_initialized()  # the instance was there before: it stays


def test_a_ray_actor_killed_in_mid_job_loses_that_job_only(tmp_path, local_ray):
    spec = write_spec(tmp_path, {"scenes": [DEFAULT_SCENE], "seeds": list(range(6)), **SLOW})
    out, seen = tmp_path / "out", {}

    def kill_the_first_actor_that_finishes() -> None:
        pid = worker_pid(wait_for_lines(out, 1)[0])
        seen["sockets"] = assert_loopback_only(descendants(os.getpid()))  # the actors' too
        os.kill(pid, signal.SIGKILL)
        seen["pid"] = pid
    killer = threading.Thread(target=kill_the_first_actor_that_finishes, daemon=True)
    killer.start()
    log = tmp_path / "log.txt"
    with log.open("w") as stream:
        summary = run_batch(spec, out, ray=True, workers=2, report=BatchReport(stream))
    killer.join()
    assert "(a Ray actor) died" in log.read_text(), log.read_text()
    assert (summary.rendered, summary.failed) == (6, [])
    records = manifest_lines(out)
    redone = [r for r in records if r["attempts"] == 2]
    assert len(records) == 6 and len(redone) == 1 and worker_pid(redone[0]) != seen["pid"]
    assert_consistent(out)
