"""python3 -m lidarq.fleet on real Dask processes: a LocalCluster, and a dask-scheduler with two
dask-worker processes started here on 127.0.0.1. The output is `lidarq scan`'s; a worker killed
with SIGKILL mid-run loses no record and duplicates none; --resume finishes a cut job."""

import json
import os
import pathlib
import signal
import subprocess
import sys
import time

import pytest

from conftest import read_jsonl, run_cli

FLEET = [sys.executable, "-m", "lidarq.fleet"]


def fleet(*args, timeout=120, check=True):
    p = subprocess.run([*FLEET, *map(str, args)], capture_output=True, text=True, timeout=timeout)
    if check and p.returncode != 0:
        raise AssertionError(f"lidarq.fleet exit {p.returncode}\n{p.stderr}")
    return p


def by_key(records):
    return sorted(records, key=lambda r: (r["index"], r.get("frame_index", 0)))


@pytest.fixture(scope="module")
def inputs(data, tmp_path_factory):
    """24 frames (links to the 6 KITTI ones, so that there is a run to interrupt) and a file
    that cannot be read, in one directory."""
    d = tmp_path_factory.mktemp("drive")
    kitti = sorted((data / "kitti_hdl64").glob("*.bin"))
    for i in range(24):
        (d / f"{i:04d}.bin").symlink_to(kitti[i % len(kitti)])
    (d / "0011a.bin").write_bytes(b"\0" * 10)  # 10 bytes: not a whole point
    return d


@pytest.fixture(scope="module")
def scanned(cli, inputs, tmp_path_factory):
    out = tmp_path_factory.mktemp("scan") / "scan.jsonl"
    p = run_cli(cli, "scan", inputs, "--output", out, check=False)
    assert p.returncode == 1  # the bad file
    return read_jsonl(out)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """A dask-scheduler and two dask-worker processes on 127.0.0.1, stopped afterwards."""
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
    start(sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
          "--port", "0", "--no-dashboard", "--scheduler-file", info)
    workers = [start(sys.executable, "-m", "distributed.cli.dask_worker", "--scheduler-file",
                     info, "--host", "127.0.0.1", "--nthreads", "1", "--no-nanny",
                     "--no-dashboard", "--name", f"w{i}") for i in range(2)]
    try:
        from distributed import Client
        deadline = time.monotonic() + 60
        while not info.exists():
            assert time.monotonic() < deadline, (d / "log").read_text()
            time.sleep(0.1)
        address = json.loads(info.read_text())["address"]
        with Client(address, timeout="30s") as c:
            c.wait_for_workers(2, timeout=60)
        yield address, workers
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


def test_local_cluster_output_equals_scan(inputs, scanned, tmp_path):
    out = tmp_path / "fleet.jsonl"
    p = fleet(inputs, "--output", out, "--workers", "2", "--files-per-task", "5", check=False)
    assert p.returncode == 1, p.stderr  # the bad file, as scan
    assert by_key(read_jsonl(out)) == by_key(scanned)
    assert "frames/s on 2 workers" in p.stderr and "1 failed" in p.stderr
    # The bad file's error record, as scan's.
    errors = [r for r in read_jsonl(out) if r["status"] == "error"]
    assert [r["source"] for r in errors] == [str(inputs / "0011a.bin")]


def test_scheduler_output_equals_scan_and_resume(cli, cluster, inputs, scanned, tmp_path):
    address, _ = cluster
    out = tmp_path / "fleet.jsonl"
    fleet(inputs, "--output", out, "--scheduler", address, check=False)
    assert by_key(read_jsonl(out)) == by_key(scanned)
    # Cut the file as a kill would (half the records and half a line), then resume.
    lines = out.read_text().splitlines(keepends=True)
    out.write_text("".join(lines[:10]) + lines[10][:30])
    p = fleet(inputs, "--output", out, "--scheduler", address, "--resume", check=False)
    assert "inputs done" in p.stderr
    assert by_key(read_jsonl(out)) == by_key(scanned)
    # lidarq merge puts it in scan's order, byte for byte.
    merged = tmp_path / "merged.jsonl"
    run_cli(cli, "merge", merged, out)
    assert [json.loads(l) for l in merged.read_text().splitlines()] == scanned
    # Other settings are refused, the file untouched.
    before = out.read_bytes()
    p = fleet(inputs, "--output", out, "--scheduler", address, "--resume", "--cell", "4x32",
              check=False)
    assert p.returncode == 2 and "made with other settings" in p.stderr
    assert out.read_bytes() == before


def test_killed_worker_loses_and_duplicates_nothing(cluster, inputs, scanned, tmp_path):
    address, workers = cluster
    out = tmp_path / "fleet.jsonl"
    job = subprocess.Popen([*FLEET, inputs, "--output", out, "--scheduler", address,
                            "--files-per-task", "1"], stdout=subprocess.DEVNULL,
                           stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while not (out.exists() and out.read_text().count("\n") >= 2):
            assert job.poll() is None and time.monotonic() < deadline, "no records came"
            time.sleep(0.01)
        os.kill(workers[0].pid, signal.SIGKILL)  # mid-run: most tasks are still to come
        _, err = job.communicate(timeout=90)
    finally:
        if job.poll() is None:
            job.kill()
    records = read_jsonl(out)
    keys = [(r["source"], r.get("frame_index", 0)) for r in records]
    assert len(keys) == len(set(keys)) == len(scanned), err
    assert by_key(records) == by_key(scanned)
    assert workers[0].wait(timeout=10) == -signal.SIGKILL


def test_bad_options_are_usage_errors(inputs, tmp_path):
    p = fleet(inputs, check=False)
    assert p.returncode == 2 and "--output" in p.stderr
    p = fleet(inputs, "--output", tmp_path / "o.jsonl", "--cell", "8x", check=False)
    assert p.returncode == 2 and "--cell" in p.stderr
    p = fleet("--help")
    assert "--scheduler" in p.stdout and "--sensor" in p.stdout and "--every" in p.stdout
