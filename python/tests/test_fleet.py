"""python3 -m lidarq.fleet on real Dask processes: a LocalCluster, and one dask-scheduler with two
dask-worker processes started here on 127.0.0.1 that the other tests share. The output is
`lidarq scan`'s (frame files, a capture cut into frame ranges, a bag, verdicts); a worker killed
with SIGKILL mid-run loses no record and duplicates none; --resume finishes a cut job. Every wait
is bounded; the test that kills a worker comes last."""

import contextlib
import io
import json
import os
import pathlib
import signal
import subprocess
import sys
import threading
import time
import types

import pytest

from conftest import (OUSTER_META, OUSTER_PCAP, calibration_config, kitti_bag, read_jsonl,
                      run_cli)
from lidarq import fleet as fleet_job

FLEET = [sys.executable, "-m", "lidarq.fleet"]


def fleet(*args):
    """python3 -m lidarq.fleet ARGS, run in this process (Dask is imported once, not per run):
    its exit status and what it said on stderr."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = fleet_job.main([str(a) for a in args])
    return types.SimpleNamespace(returncode=code, stderr=err.getvalue())


def by_key(records):
    return sorted(records, key=lambda r: (r["index"], r.get("frame_index", 0)))


def scan(cli, tmp, *args):
    """`lidarq scan ARGS --output ...`'s records (whatever its exit status)."""
    out = tmp / "scan.jsonl"
    run_cli(cli, "scan", *args, "--output", out, check=False)
    return read_jsonl(out)


def drive(data, folder, frames):
    """`frames` links to the six KITTI frames, and a file that cannot be read, in `folder`."""
    folder.mkdir()
    kitti = sorted((data / "kitti_hdl64").glob("*.bin"))
    for i in range(frames):
        (folder / f"{i:04d}.bin").symlink_to(kitti[i % len(kitti)])
    (folder / "0001a.bin").write_bytes(b"\0" * 10)  # 10 bytes: not a whole point
    return folder


@pytest.fixture(scope="module")
def inputs(data, tmp_path_factory):
    """24 frames (a run long enough to interrupt) and a file that cannot be read."""
    return drive(data, tmp_path_factory.mktemp("in") / "drive", 24)


@pytest.fixture(scope="module")
def scanned(cli, inputs, tmp_path_factory):
    return scan(cli, tmp_path_factory.mktemp("scan"), inputs)


@pytest.fixture(scope="module", autouse=True)
def cluster_processes(tmp_path_factory):
    """A dask-scheduler and two dask-worker processes on 127.0.0.1, started before the first
    test (they start while it runs) and stopped afterwards: only these are ever signalled."""
    d = tmp_path_factory.mktemp("dask")
    info = d / "scheduler.json"
    procs = []

    # The workers import this lidarq, wherever they run from.
    import lidarq
    env = dict(os.environ, PYTHONPATH=str(pathlib.Path(lidarq.__file__).resolve().parents[1]))

    def start(*cmd):
        p = subprocess.Popen([*cmd], cwd=d, env=env, stdout=subprocess.DEVNULL,
                             stderr=open(d / "log", "a"))
        procs.append(p)
        return p

    # Debian's commands (/usr/bin/dask-scheduler, /usr/bin/dask-worker) are these modules
    # run by /usr/bin/python3; run by this interpreter, whatever python3 is on PATH.
    # --preload: each worker imports the fleet's task module while starting, not in its
    # first task.
    start(sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
          "--port", "0", "--no-dashboard", "--scheduler-file", info)
    workers = [start(sys.executable, "-m", "distributed.cli.dask_worker", "--scheduler-file",
                     info, "--host", "127.0.0.1", "--nthreads", "1", "--no-nanny",
                     "--no-dashboard", "--preload", "lidarq._fleet_tasks", "--name", f"w{i}")
               for i in range(2)]
    try:
        yield d, info, workers
    finally:
        for p in procs:
            if p.poll() is None:
                p.terminate()
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


@pytest.fixture(scope="module")
def cluster(cluster_processes):
    """The scheduler's address once both workers have joined, and the worker processes."""
    d, info, workers = cluster_processes
    from distributed import Client
    deadline = time.monotonic() + 60
    while not info.exists():
        assert time.monotonic() < deadline, (d / "log").read_text()
        time.sleep(0.05)
    address = json.loads(info.read_text())["address"]
    with Client(address, timeout="30s") as c:
        c.wait_for_workers(2, timeout=60)
    return address, workers


def test_local_cluster_output_equals_scan(cli, data, tmp_path):
    # The embedded default, a LocalCluster (of one worker: the cluster's start is most of this).
    small = drive(data, tmp_path / "small", 4)
    out = tmp_path / "fleet.jsonl"
    p = fleet(small, "--output", out, "--workers", "1", "--files-per-task", "2")
    assert p.returncode == 1, p.stderr  # the bad file, as scan
    want = scan(cli, tmp_path, small)
    assert by_key(read_jsonl(out)) == by_key(want)
    assert "frames/s on 1 workers" in p.stderr and "1 failed" in p.stderr
    # The bad file's error record, as scan's.
    errors = [r for r in read_jsonl(out) if r["status"] == "error"]
    assert [r["source"] for r in errors] == [str(small / "0001a.bin")]


def test_scheduler_output_equals_scan_and_resume(cli, cluster, inputs, scanned, tmp_path):
    address, _ = cluster
    out = tmp_path / "fleet.jsonl"
    fleet(inputs, "--output", out, "--scheduler", address)
    assert by_key(read_jsonl(out)) == by_key(scanned)
    # Cut the file as a kill would (half the records and half a line), then resume.
    lines = out.read_text().splitlines(keepends=True)
    out.write_text("".join(lines[:10]) + lines[10][:30])
    p = fleet(inputs, "--output", out, "--scheduler", address, "--resume")
    assert "inputs done" in p.stderr
    assert by_key(read_jsonl(out)) == by_key(scanned)
    # lidarq merge puts it in scan's order, byte for byte.
    merged = tmp_path / "merged.jsonl"
    run_cli(cli, "merge", merged, out)
    assert [json.loads(l) for l in merged.read_text().splitlines()] == scanned
    # Other settings are refused, the file untouched.
    before = out.read_bytes()
    p = fleet(inputs, "--output", out, "--scheduler", address, "--resume", "--cell", "4x32")
    assert p.returncode == 2 and "made with other settings" in p.stderr
    assert out.read_bytes() == before


def test_frame_options_and_verdicts_equal_scan(cli, cluster, data, tmp_path):
    # A capture of three frames cut into ranges of one frame (read from frame 1 and 2 on by
    # skip_to), a bag whose topic --topic picks, frame files (one unreadable), --meta, and the
    # verdicts of a calibration in --config: every record as scan's.
    address, _ = cluster
    files = drive(data, tmp_path / "files", 6)
    bag = kitti_bag(data, tmp_path / "drive.bag")
    config = calibration_config(cli, data, tmp_path / "calibrated.toml")
    args = [data / OUSTER_PCAP, bag, files, "--meta", data / OUSTER_META, "--topic", "/points",
            "--config", config]
    want = scan(cli, tmp_path, *args)
    assert len(want) == 3 + 3 + 7
    out = tmp_path / "fleet.jsonl"
    p = fleet(*args, "--output", out, "--scheduler", address, "--frames-per-task", "1")
    assert p.returncode == 1, p.stderr
    got = read_jsonl(out)
    assert by_key(got) == by_key(want)
    assert {r.get("topic") for r in got if r["source"] == str(bag)} == {"/points"}
    assert all("level" in r and "threshold" in r for r in got)
    anomalous = sum(r.get("anomalous") is True for r in want)
    assert 0 < anomalous and f", {anomalous} anomalous," in p.stderr


def test_bad_options_are_usage_errors(inputs, tmp_path):
    p = fleet(inputs)
    assert p.returncode == 2 and "--output" in p.stderr
    p = fleet(inputs, "--output", tmp_path / "o.jsonl", "--cell", "8x")
    assert p.returncode == 2 and "--cell" in p.stderr
    p = fleet(inputs, "--output", tmp_path / "o.jsonl", "--return", "first")
    assert p.returncode == 2 and "--return: 'first'" in p.stderr
    # The command itself, as users run it.
    p = subprocess.run([*FLEET, "--help"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0
    for flag in ("--scheduler", "--sensor", "--every", "--topic", "--meta", "--frames-per-task"):
        assert flag in p.stdout
    p = subprocess.run([*FLEET, inputs, "--output", tmp_path / "o.jsonl", "--frames-per-task",
                        "0"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "--frames-per-task 0" in p.stderr


def test_killed_worker_loses_and_duplicates_nothing(cluster, inputs, scanned, tmp_path):
    # Last: it leaves the cluster one worker short.
    address, workers = cluster
    out = tmp_path / "fleet.jsonl"
    done = {}
    job = threading.Thread(target=lambda: done.update(run=fleet(
        inputs, "--output", out, "--scheduler", address, "--files-per-task", "1")), daemon=True)
    job.start()
    deadline = time.monotonic() + 60
    while not (out.exists() and out.read_text().count("\n") >= 2):
        assert job.is_alive() and time.monotonic() < deadline, "no records came"
        time.sleep(0.01)
    os.kill(workers[0].pid, signal.SIGKILL)  # mid-run: most tasks are still to come
    at_kill = out.read_text().count("\n")
    job.join(timeout=90)
    assert not job.is_alive(), "the job did not finish after the kill"
    assert at_kill < len(scanned), "the job was over before the kill: nothing was tested"
    records = read_jsonl(out)
    keys = [(r["source"], r.get("frame_index", 0)) for r in records]
    assert len(keys) == len(set(keys)) == len(scanned), done["run"].stderr
    assert by_key(records) == by_key(scanned)
    assert workers[0].wait(timeout=10) == -signal.SIGKILL
