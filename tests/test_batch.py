"""`fsgl batch` on the local pool: specs, ids, the manifest, resuming, and the faults.

Renders are 32x24 (mis, M = 4, one compiled program), two worker processes. The fault
tests kill real processes: a worker with SIGKILL in mid-job, the whole batch with Ctrl-C
(SIGINT to its process group) and SIGTERM, and a write that fails because the batch's
file size limit (RLIMIT_FSIZE, as a full disk would) is lowered while it runs.
"""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from fsgl.atomic import remove_temporaries
from fsgl.batch import BatchReport, load_spec, run_batch
from fsgl.batch.jobs import Job, OutputOptions
from fsgl.batch.manifest import MANIFEST_NAME, Manifest, file_checksum, is_finished
from fsgl.batch.scheduler import JobQueue
from fsgl.cli import main
from fsgl.defaults import DEFAULT_SAMPLER
from fsgl.errors import FsglError
from fsgl.image_io import read_image
from fsgl.resources import ASSETS_DIR, DEFAULT_SCENE

ENV = ASSETS_DIR / "env"
MODEL = ASSETS_DIR / "meshes" / "torus_knot.ply"
SMALL = {"width": 32, "height": 24, "spp": 4}
# Jobs long enough (0.2 s and more each here) that a kill lands in mid-job; the same program as SMALL.
SLOW = {"width": 128, "height": 96, "spp": 4}


def toml_value(value: object) -> str:
    """TOML for a number, string, bool, path or list of them (JSON spells them alike)."""
    return json.dumps(value, default=str)


def write_spec(folder: Path, batch: dict | None = None, jobs: list[dict] = ()) -> Path:
    lines = ["[batch]"] + [f"{k} = {toml_value(v)}" for k, v in (batch or {}).items()]
    for job in jobs:
        lines += ["[[job]]"] + [f"{k} = {toml_value(v)}" for k, v in job.items()]
    path = folder / "spec.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def manifest_lines(folder: Path) -> list[dict]:
    path = folder / MANIFEST_NAME
    return [json.loads(line) for line in path.read_text().splitlines()] if path.exists() else []


def assert_consistent(folder: Path) -> None:
    """Every manifest line names whole files with the checksums it records; no temporaries."""
    for record in manifest_lines(folder):
        for name, checksum in record.get("outputs", {}).items():
            assert file_checksum(folder / name) == checksum, name
    assert not [p.name for p in folder.iterdir() if p.name.startswith(".")]


def run_cli(*args: str, **popen) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "fsgl", "batch", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **popen)


def wait_for_lines(folder: Path, count: int, process: subprocess.Popen | None = None, timeout: float = 240) -> list[dict]:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        lines = manifest_lines(folder)
        if len(lines) >= count:
            return lines
        assert process is None or process.poll() is None, process.communicate()
        time.sleep(0.02)
    raise AssertionError(f"fewer than {count} manifest lines after {timeout} s")


def worker_pid(record: dict) -> int:
    return int(record["worker"].rsplit(":", 1)[1])


# -- specs and ids ------------------------------------------------------------------------------
def test_lists_multiply_into_jobs_scenes_outermost(tmp_path):
    spec = load_spec(write_spec(tmp_path, {"scenes": [DEFAULT_SCENE], "envs": [ENV / "overcast.exr", ENV / "night.exr"],
                                           "env_rotations": [0, 90, 180], "samplers": ["mis", "brdf"],
                                           "spp": [4, 8], "seeds": [0, 1], **{"width": 32, "height": 24}},
                                jobs=[{"id": "hero", "scene": DEFAULT_SCENE, "sampler": "fs-mis"}]))
    assert len(spec.jobs) == 2 * 3 * 2 * 2 * 2 + 1
    first = spec.jobs[0]
    assert (first.env.name, first.env_rotation, first.sampler, first.spp, first.seed) == ("overcast.exr", 0.0, "mis", 4, 0)
    assert [job.env.name for job in spec.jobs[:48]] == ["overcast.exr"] * 24 + ["night.exr"] * 24
    assert first.id.startswith("default-overcast-r0-mis-m4-s0-32x24-")
    hero = spec.jobs[-1]
    assert (hero.id, hero.env, hero.env_rotation, hero.spp, hero.width) == ("hero", None, None, 32, None)
    assert len({job.id for job in spec.jobs}) == len(spec.jobs)
    # Stable: the same spec gives the same ids; paths count relative to the spec's folder.
    assert [job.id for job in load_spec(tmp_path / "spec.toml").jobs] == [job.id for job in spec.jobs]
    relative = load_spec({"batch": {"scenes": ["scenes/default.toml"], "envs": "env/night.exr"}}, base_dir=ASSETS_DIR)
    assert relative.jobs[0].settings() == {"scene": "scenes/default.toml", "env": "env/night.exr", "env_rotation": None,
                                           "sampler": DEFAULT_SAMPLER, "spp": 32, "seed": 0, "width": None, "height": None,
                                           "visibility": "exact", "grid": "16x64"}


def test_ids_of_jobs_without_the_newer_keys_stay_what_they_were():
    # Pinned before env_scale and up existed (and aovs): a rerun of an old spec skips its done jobs.
    spec = load_spec({"batch": {"scenes": ["scenes/default.toml", "meshes/torus_knot.ply"], "envs": "env/night.exr",
                                "env_rotations": [90], "samplers": "mis", "spp": 4, "width": 32, "height": 24},
                      "job": [{"scene": "meshes/torus_knot.ply", "sampler": "mis", "spp": 4, "aovs": ["depth"]}]},
                     base_dir=ASSETS_DIR)
    assert [job.id for job in spec.jobs] == ["default-night-r90-mis-m4-s0-32x24-9773b219",
                                             "torus_knot-night-r90-mis-m4-s0-32x24-fb6a5076",
                                             "torus_knot-mis-m4-s0-fe1f5623"]
    assert all("up" not in job.settings() and "env_scale" not in job.settings() for job in spec.jobs)
    turned = load_spec({"batch": {"scenes": ["scenes/default.toml", "meshes/torus_knot.ply"], "up": "+Z",
                                  "env_scales": [2]}}, base_dir=ASSETS_DIR).jobs
    assert [job.up for job in turned] == ["+y", "+z"]  # [batch] up turns its models only
    assert [job.settings().get("up") for job in turned] == [None, "+z"]
    assert [job.settings()["env_scale"] for job in turned] == [2.0, 2.0]
    assert turned[1].id.startswith("torus_knot-x2-up_z-")


def test_a_map_on_a_model_comes_at_scale_1_as_fsgl_render_gives_it(tmp_path):
    from fsgl.arguments import load_scene_argument
    from fsgl.batch.scenes import load_batch_scene
    from fsgl.batch.worker import job_environment
    from fsgl.cli import build_parser

    spec = load_spec(write_spec(tmp_path, {"scenes": [MODEL, DEFAULT_SCENE], "envs": [ENV / "night.exr"]},
                                [{"id": "scaled", "scene": MODEL, "env": ENV / "night.exr", "env_scale": 2.0,
                                  "env_rotation": 30}]))
    for job, options, scale in ((spec.jobs[0], [], 1.0), (spec.jobs[1], [], 0.3),
                                (spec.jobs[2], ["--env-scale", "2", "--env-rotation", "30"], 2.0)):
        environment = job_environment(load_batch_scene(job.scene, job.up).environment, job)
        args = build_parser().parse_args(["render", str(job.scene), "--env", str(ENV / "night.exr"), *options])
        assert environment == load_scene_argument(args, args.env).environment, job.id
        assert (environment.path, environment.scale) == (ENV / "night.exr", scale), job.id


def test_up_turns_a_model_as_fsgl_render_up_does(tmp_path, capsys):
    spec = write_spec(tmp_path, {}, [{"id": "standing", "scene": MODEL, "up": "+z", "env": ENV / "overcast.exr",
                                      **SMALL}])
    out = tmp_path / "out"
    assert main(["batch", str(spec), "--out-dir", str(out), "--workers", "1"]) == 0
    assert manifest_lines(out)[0]["settings"]["up"] == "+z"
    reference = tmp_path / "reference.exr"
    assert main(["render", str(MODEL), "--up", "+z", "--env", str(ENV / "overcast.exr"), "--quiet", "--width", "32",
                 "--height", "24", "--spp", "4", "-o", str(reference)]) == 0
    assert (out / "standing.exr").read_bytes() == reference.read_bytes()
    capsys.readouterr()


@pytest.mark.parametrize("batch, jobs, message", [
    ({}, [], "no jobs"),
    ({"scenes": [str(DEFAULT_SCENE)], "sampler": ["mis"]}, [], "unknown key 'sampler'"),
    ({"scenes": [str(DEFAULT_SCENE)], "samplers": ["mis", "nope"]}, [], "unknown sampler 'nope'"),
    ({"scenes": ["missing.toml"]}, [], "scene file not found"),
    ({"scenes": [str(ASSETS_DIR / "README.md")]}, [], "neither a scene file nor a model; fsgl batch renders"),
    ({"scenes": [str(DEFAULT_SCENE)], "envs": ["missing.exr"]}, [], "environment map not found"),
    ({"scenes": [str(DEFAULT_SCENE)], "spp": []}, [], r"\[batch\] spp is empty"),
    ({"scenes": [str(DEFAULT_SCENE)], "spp": [0]}, [], "spp: expected a whole number from 1"),
    ({"scenes": [str(DEFAULT_SCENE)], "width": [True]}, [], "width: expected a whole number"),
    ({"scenes": [str(DEFAULT_SCENE)], "env_rotations": ["90"]}, [], "expected a finite number"),
    ({"scenes": [str(DEFAULT_SCENE)], "samplers": "fs", "spp": 2000}, [], "more than the 1024 cells"),
    ({"scenes": [str(DEFAULT_SCENE)], "grid": "1x1"}, [], "at least 2 cells"),
    ({"scenes": [str(DEFAULT_SCENE)], "png": "yes"}, [], "png: expected true or false"),
    ({"png": True}, [{"scene": str(DEFAULT_SCENE), "id": "a b"}], "id 'a b' must be letters"),
    ({}, [{"scene": str(DEFAULT_SCENE), "envs": "x"}], "job 1: unknown key 'envs'"),
    ({}, [{"sampler": "mis"}], "job 1: needs scene"),
    ({}, [{"scene": str(DEFAULT_SCENE)}] * 2, "is listed twice"),
    ({"scenes": [str(MODEL)], "up": "z"}, [],
     r"\[batch\] up: unknown up axis 'z': expected one of \+y, -y, \+z, -z, \+x, -x$"),
    ({}, [{"scene": str(MODEL), "up": 3}], "job 1: up: unknown up axis 3"),
    ({}, [{"scene": str(DEFAULT_SCENE), "up": "+z"}], r"job 1: up \+z is for a model file"),
    ({"scenes": [str(DEFAULT_SCENE)], "env_scales": [True]}, [], "env_scales: expected a finite number"),
])
def test_bad_specs_are_one_line_errors(tmp_path, batch, jobs, message):
    with pytest.raises(FsglError, match=message) as info:
        load_spec(write_spec(tmp_path, batch, jobs))
    assert "\n" not in str(info.value) and str(info.value).startswith(str(tmp_path / "spec.toml"))


def test_jobs_of_a_scene_go_to_the_workers_on_it():
    a, b = Path("a.toml"), Path("b.toml")
    jobs = [Job(scene, "mis", 4, seed, (16, 64)) for scene in (a, b) for seed in range(3)]
    queue = JobQueue(jobs)
    first = queue.take(None, Counter())
    second = queue.take(None, Counter({a: 1}))  # another worker starts: on the scene nobody is on
    assert (first.scene, second.scene) == (a, b)
    assert queue.take(a, Counter({a: 1, b: 1})).scene == a
    queue.put_back(first)
    assert queue.take(b, Counter()) == jobs[4] and queue.take(a, Counter()) == first and len(queue) == 2


# -- the manifest and leftovers -------------------------------------------------------------------
def test_a_torn_last_line_is_cut_and_checksums_decide_what_is_done(tmp_path):
    job = Job(DEFAULT_SCENE, "mis", 4, 0, (16, 64))
    (tmp_path / f"{job.id}.exr").write_bytes(b"image")
    done = {"id": job.id, "status": "done", "outputs": {f"{job.id}.exr": file_checksum(tmp_path / f"{job.id}.exr")}}
    (tmp_path / MANIFEST_NAME).write_text(json.dumps(done) + "\n" + '{"id": "x", "sta')
    with pytest.warns(UserWarning, match="last line was cut short"), Manifest(tmp_path) as manifest:
        manifest.append({"id": "y", "status": "failed"})
        records = manifest.records()
    assert set(records) == {job.id, "y"} and len((tmp_path / MANIFEST_NAME).read_text().splitlines()) == 2
    assert is_finished(records[job.id], job, OutputOptions(), tmp_path)
    assert not is_finished(records[job.id], job, OutputOptions(png=True), tmp_path)  # a PNG is asked now
    (tmp_path / f"{job.id}.exr").write_bytes(b"changed")
    assert not is_finished(records[job.id], job, OutputOptions(), tmp_path)


def test_leftover_temporaries_of_the_named_outputs_are_removed(tmp_path):
    for name in [".a.b.exr.x1y_z9.exr", ".a.b.exr.q.exr", "a.b.exr", ".other.exr.q1.exr", ".a.b.png.zz.png"]:
        (tmp_path / name).write_bytes(b"")
    assert remove_temporaries(tmp_path, {"a.b.exr", "a.b.png"}) == 3
    assert sorted(p.name for p in tmp_path.iterdir()) == [".other.exr.q1.exr", "a.b.exr"]


# -- rendering ----------------------------------------------------------------------------------
def test_batch_outputs_are_what_fsgl_render_writes_and_a_rerun_skips_them(tmp_path, capsys):
    maps, rotations = [ENV / "overcast.exr", ENV / "clear_sky.exr"], [0, 37.5]
    spec = write_spec(tmp_path, {"scenes": [DEFAULT_SCENE], "envs": maps, "env_rotations": rotations, "png": True,
                                 "exposure": 1.0, **SMALL})
    out = tmp_path / "out"
    assert main(["batch", str(spec), "--out-dir", str(out), "--workers", "2"]) == 0
    summary = capsys.readouterr()
    assert "batch: 4 jobs: 4 rendered, 0 already done, 0 failed" in summary.out and "renders/s" in summary.out
    assert "batch: 4/4 jobs" in summary.err
    records = manifest_lines(out)
    assert len(records) == 4 and {r["status"] for r in records} == {"done"}
    assert_consistent(out)
    # Each worker served several maps and rotations from one Renderer; every file is
    # still byte for byte what `fsgl render` writes for those settings.
    for record in records:
        s = record["settings"]
        assert record["device"].startswith("llvmpipe") and record["exposure"] == 1.0
        reference = tmp_path / "ref.exr", tmp_path / "ref.png"
        assert main(["render", "--quiet", "--width", "32", "--height", "24", "--spp", "4", "--env",
                     str(tmp_path / s["env"]), "--env-rotation", str(s["env_rotation"]), "--exposure", "1",
                     "--out", str(reference[0]), "--out", str(reference[1])]) == 0
        for ref, suffix in zip(reference, (".exr", ".png")):
            assert (out / f"{record['id']}{suffix}").read_bytes() == ref.read_bytes(), (record["id"], suffix)
    capsys.readouterr()
    assert main(["batch", str(spec), "--out-dir", str(out)]) == 0
    assert "batch: 4 jobs: 0 rendered, 4 already done, 0 failed" in capsys.readouterr().out
    # A missing and a changed output are rendered again, and only they.
    ids = [r["id"] for r in records]
    (out / f"{ids[0]}.png").unlink()
    (out / f"{ids[1]}.exr").write_bytes(b"not the render")
    summary = run_batch(spec, out, workers=1)
    assert (summary.rendered, summary.skipped, summary.failed) == (2, 2, [])
    assert sorted(r["id"] for r in manifest_lines(out)[4:]) == sorted(ids[:2])
    assert_consistent(out)


def test_a_model_renders_as_fsgl_render_frames_it_at_each_size(tmp_path, capsys):
    # The framing depends on the aspect: a 24x32 job is framed again, not the 32x24 camera resized.
    model = ASSETS_DIR / "meshes" / "torus_knot.ply"
    spec = write_spec(tmp_path, {"scenes": [model], "envs": [ENV / "overcast.exr"], "spp": 4},
                      [{"scene": model, "width": 32, "height": 24, "spp": 4, "id": "wide"},
                       {"scene": model, "width": 24, "height": 32, "spp": 4, "id": "tall"}])
    out = tmp_path / "out"
    assert main(["batch", str(spec), "--out-dir", str(out), "--workers", "1"]) == 0
    for job, (width, height) in (("wide", (32, 24)), ("tall", (24, 32))):
        reference = tmp_path / f"{job}.exr"
        assert main(["render", str(model), "--quiet", "--width", str(width), "--height", str(height), "--spp", "4",
                     "-o", str(reference)]) == 0
        assert (out / f"{job}.exr").read_bytes() == reference.read_bytes(), job
    capsys.readouterr()


def test_failing_jobs_are_recorded_and_the_batch_goes_on(tmp_path, capsys):
    (tmp_path / "broken.ply").write_text("ply\nformat binary_little_endian 1.0\nelement vertex 9\nend_header\n\x01")
    (tmp_path / "broken.toml").write_text('[environment]\nconstant = [1, 1, 1]\n[[object]]\nmesh = "broken.ply"\n')
    (tmp_path / "broken.exr").write_bytes(b"\x76\x2f\x31\x01garbage")
    spec = write_spec(tmp_path, {"png": True}, [
        {"id": "good", "scene": DEFAULT_SCENE, **SMALL},
        {"id": "bad-mesh", "scene": tmp_path / "broken.toml", **SMALL},
        {"id": "bad-map", "scene": DEFAULT_SCENE, "env": tmp_path / "broken.exr", **SMALL},
        {"id": "good-too", "scene": DEFAULT_SCENE, "env_rotation": 90, **SMALL}])
    assert main(["batch", str(spec), "--out-dir", str(tmp_path / "out"), "--workers", "2"]) == 1
    err = capsys.readouterr().err
    records = {r["id"]: r for r in manifest_lines(tmp_path / "out")}
    assert {i: r["status"] for i, r in records.items()} == {"good": "done", "bad-mesh": "failed",
                                                             "bad-map": "failed", "good-too": "done"}
    for name in ("bad-mesh", "bad-map"):
        error = records[name]["error"]
        assert "\n" not in error and f"fsgl: job {name} failed: {error}" in err
        assert records[name]["attempts"] == 1  # bad input is not retried
        assert not list((tmp_path / "out").glob(f"{name}.*"))
    assert "cannot read mesh" in records["bad-mesh"]["error"] and "broken.exr" in records["bad-map"]["error"]
    assert err.rstrip().endswith("fsgl: 2 of 4 jobs failed; their errors are in "
                                 f"{tmp_path / 'out' / MANIFEST_NAME}; run the batch again to retry them")
    assert "Traceback" not in err


@pytest.mark.parametrize("retry", [2, 0])
def test_a_worker_killed_in_mid_job_loses_that_job_only(tmp_path, retry, monkeypatch):
    temporary = tmp_path / "tmp"  # where the pool's scratch folders go; none may be left
    temporary.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(temporary))
    monkeypatch.setenv("TMPDIR", str(temporary))  # the workers' too
    spec = write_spec(tmp_path, {"scenes": [DEFAULT_SCENE], "seeds": list(range(6)), **SLOW})
    out, killed = tmp_path / "out", {}

    def kill_the_first_worker_that_finishes() -> None:
        # A worker gets its next job before its last one's line is written: it is busy now.
        killed["pid"] = worker_pid(wait_for_lines(out, 1)[0])
        os.kill(killed["pid"], signal.SIGKILL)
    killer = threading.Thread(target=kill_the_first_worker_that_finishes, daemon=True)
    killer.start()
    log = tmp_path / "log.txt"
    with log.open("w") as stream:
        summary = run_batch(spec, out, workers=2, retry=retry, report=BatchReport(stream))
    killer.join()
    notices = log.read_text()
    assert "was killed by SIGKILL" in notices, notices
    records = manifest_lines(out)
    assert_consistent(out)
    lost = [r for r in records if r["attempts"] > 1 or r["status"] == "failed"]
    assert len(lost) == 1, records
    if retry:  # redone by another worker; nothing else was lost
        assert summary.rendered == 6 and not summary.failed and len(records) == 6
        assert lost[0]["status"] == "done" and worker_pid(lost[0]) != killed["pid"]
    else:
        assert summary.rendered == 5 and summary.failed == [lost[0]["id"]]
        assert lost[0]["error"] == "its worker was killed by SIGKILL" and lost[0]["attempts"] == 1
        again = run_batch(spec, out, workers=1)
        assert (again.rendered, again.skipped) == (1, 5)
    assert len({p.name for p in out.glob("*.exr")}) == 6
    assert not list(temporary.iterdir())  # the killed worker's scratch folder too


def worker_processes(batch_pid: int) -> list[int]:
    """The pids of a batch's worker processes (multiprocessing's spawned children; not its
    resource tracker)."""
    children = Path(f"/proc/{batch_pid}/task/{batch_pid}/children").read_text().split()
    return [int(pid) for pid in children
            if b"spawn_main" in Path(f"/proc/{pid}/cmdline").read_bytes()]


def terminated_or_gone(pid: int) -> bool:
    """Whether process ``pid`` has SIGTERM waiting (a stopped process keeps it pending) or is
    gone already (the kernel may end a process that a fatal signal reaches mid-stop)."""
    try:
        status = dict(line.split(":", 1) for line in Path(f"/proc/{pid}/status").read_text().splitlines())
    except FileNotFoundError:
        return True
    if status["State"].strip().startswith(("Z", "X")):
        return True
    pending = int(status["SigPnd"], 16) | int(status["ShdPnd"], 16)
    return bool(pending & (1 << (signal.SIGTERM - 1)))


def is_a_batch_worker(pid: int) -> bool:
    """Whether ``pid`` is still a batch worker (not a pid the system has given another process)."""
    try:
        return b"spawn_main" in Path(f"/proc/{pid}/cmdline").read_bytes()
    except FileNotFoundError:
        return False


def kill_quietly(pid: int, signum: int) -> None:
    try:
        os.kill(pid, signum)
    except ProcessLookupError:
        pass


def wait_until(condition, what: str, timeout: float = 120) -> None:
    """Poll ``condition`` until it holds; ``timeout`` only guards against a hang."""
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, f"{what} after {timeout} s"
        time.sleep(0.02)


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_an_interrupted_batch_keeps_what_it_finished_and_a_rerun_completes_it(tmp_path, signum, code):
    """By state, not by the clock: once two jobs are done the workers are stopped (SIGSTOP),
    so that no job can finish however slow or fast the machine; the interrupt must then end
    the batch while its jobs are under way. A worker is let go only once the batch has sent
    it SIGTERM (pending in /proc), so that it dies before it runs on."""
    jobs = 16
    spec = write_spec(tmp_path, {"scenes": [DEFAULT_SCENE], "seeds": list(range(jobs)), **SLOW})
    out = tmp_path / "out"
    # Its own session: SIGINT goes to the whole process group, as Ctrl-C at a terminal does.
    process = run_cli(str(spec), "--out-dir", str(out), "--workers", "2", start_new_session=True)
    workers: list[int] = []
    try:
        done = wait_for_lines(out, 2, process)
        workers = worker_processes(process.pid)
        assert len(workers) == 2
        for pid in workers:
            os.kill(pid, signal.SIGSTOP)
        kept = len(manifest_lines(out))  # from here on only a result already sent can be written
        assert kept < jobs
        if signum == signal.SIGINT:
            os.killpg(process.pid, signum)  # the workers ignore SIGINT (fsgl/batch/local.py)
        else:
            process.send_signal(signum)
        for pid in workers:
            wait_until(lambda: terminated_or_gone(pid), f"no SIGTERM for worker {pid}")
            kill_quietly(pid, signal.SIGCONT)
        _, err = process.communicate(timeout=120)
    finally:
        for pid in workers:  # never left stopped, holding the batch's pipes
            if is_a_batch_worker(pid):
                kill_quietly(pid, signal.SIGKILL)
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert process.returncode == code, err
    assert err.rstrip().endswith("fsgl: interrupted") and "Traceback" not in err
    assert_consistent(out)
    for record in done:  # the workers are gone with the batch
        assert not Path(f"/proc/{worker_pid(record)}").exists()
    finished = len(manifest_lines(out))
    # A stopped worker may have sent two results that the batch had not written yet (it is
    # given its next job before its last one is written).
    assert kept <= finished <= kept + 2 * len(workers)
    summary = run_batch(spec, out, workers=2)
    assert (summary.skipped, summary.rendered, summary.failed) == (finished, jobs - finished, [])
    assert len(manifest_lines(out)) == jobs
    assert_consistent(out)


def test_a_write_that_fails_fails_its_job_with_a_clear_error(tmp_path):
    """The batch's file size limit drops below the big jobs' EXRs while it runs (what a full
    disk does to a write: the workers, already started, keep theirs)."""
    small = [{"id": f"small-{n}", "scene": DEFAULT_SCENE, "seed": n, **SMALL} for n in range(4)]
    big = [{"id": f"big-{n}", "scene": DEFAULT_SCENE, "seed": n, "width": 256, "height": 192, "spp": 4}
           for n in range(2)]
    spec = write_spec(tmp_path, {}, small + big)
    out = tmp_path / "out"
    process = run_cli(str(spec), "--out-dir", str(out), "--workers", "2", "--quiet")
    try:
        wait_for_lines(out, 1, process)
        limit = 100_000  # the 32x24 EXRs have 9 kB, the 256x192 ones 500 kB
        resource.prlimit(process.pid, resource.RLIMIT_FSIZE, (limit, limit))
        _, err = process.communicate(timeout=240)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert process.returncode == 1, err
    records = {r["id"]: r for r in manifest_lines(out)}
    assert {i for i, r in records.items() if r["status"] == "done"} == {f"small-{n}" for n in range(4)}
    for name in ("big-0", "big-1"):
        assert records[name]["error"] == f"cannot write {out / name}.exr: File too large"
        assert f"fsgl: job {name} failed: cannot write {out / name}.exr: File too large" in err
    assert not list(out.glob("big-*")) and "Traceback" not in err
    assert_consistent(out)
    summary = run_batch(spec, out, workers=1)  # with room again
    assert (summary.rendered, summary.skipped) == (2, 4)
    assert read_image(out / "big-1.exr").shape == (192, 256, 3)


def test_cli_errors_are_one_line(tmp_path, capsys):
    assert main(["batch", str(tmp_path / "missing.toml"), "--out-dir", str(tmp_path / "out")]) == 1
    assert capsys.readouterr().err == f"fsgl: batch spec not found: {tmp_path / 'missing.toml'}\n"
    with pytest.raises(SystemExit) as info:
        main(["batch", str(tmp_path / "missing.toml")])
    assert info.value.code == 2
    assert capsys.readouterr().err.startswith("fsgl: the following arguments are required: --out-dir")
    assert not (tmp_path / "out").exists()


def test_ray_without_ray_installed_says_what_to_install(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # what `import ray` meets where it is not installed
    spec = write_spec(tmp_path, {"scenes": [DEFAULT_SCENE], **SMALL})
    assert main(["batch", str(spec), "--out-dir", str(tmp_path / "out"), "--ray"]) == 1
    assert capsys.readouterr().err == "fsgl: --ray needs Ray: pip install 'fsgl[ray]'\n"


def test_a_renderer_turned_or_given_another_map_renders_as_a_new_one(gl_ctx):
    """What lets a worker keep one Renderer per scene (Renderer.set_environment)."""
    from dataclasses import replace

    from fsgl.renderer import Renderer
    from fsgl.scene import load_scene
    scene = load_scene(DEFAULT_SCENE).with_overrides(width=32, height=24)
    kept = Renderer(scene, gl_ctx)
    try:
        for environment in (replace(scene.environment, rotation_deg=77.0),
                            replace(scene.environment, path=ENV / "overcast.exr", rotation_deg=-30.0),
                            replace(scene.environment, path=ENV / "overcast.exr", rotation_deg=200.0, scale=2.0)):
            kept.set_environment(environment)
            fresh = Renderer(scene.with_overrides(environment=environment), gl_ctx)
            try:
                assert np.array_equal(kept.render("mis", 4, seed=3), fresh.render("mis", 4, seed=3))
            finally:
                fresh.release()
    finally:
        kept.release()
