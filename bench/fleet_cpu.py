#!/usr/bin/python3
"""Where the fleet job's CPU time goes: per process (the client with its scheduler, each
worker, each nanny) and per thread of each, against `lidarq scan` on the same inputs.

    PYTHONPATH=build/python /usr/bin/python3 bench/fleet_cpu.py [--frames 600]
        [--workers 1,2] [--threads 1] [--files-per-task N] [--repeats 1]

Links the KITTI frames N times into a temporary directory (as bench/fleet_bench.py), runs
`lidarq scan --readers T` pinned to T cores (taskset; T = --threads) and the fleet job on a
LocalCluster of each --workers count with T-thread scorers, --repeats times interleaved,
sampling every process of each run's tree and the records in its output every 0.1 s (psutil:
user+sys per process and per thread). Prints each run's CPU seconds by process (the client
with the scheduler and nannies, each worker) and its busiest threads, over the whole run and
over its steady span (from 20 % of the records to 90 %), and the frames per CPU second there,
which compare on a busy machine where wall-clock rates do not; then the medians and ratios.
Measures; asserts nothing.
"""

import argparse
import collections
import os
import pathlib
import re
import statistics
import subprocess
import sys
import tempfile
import threading
import time

import psutil

ROOT = pathlib.Path(__file__).resolve().parents[1]


def role(proc_cmd: str) -> str:
    """What a process of the fleet's tree is, from its command line."""
    if "lidarq.fleet" in proc_cmd:
        return "client+scheduler"  # the nannies live here too (LocalCluster)
    if "resource_tracker" in proc_cmd or "forkserver" in proc_cmd:
        return "helper"
    if "spawn_main" in proc_cmd or "multiprocessing" in proc_cmd:
        return "worker"
    return "other"


def snapshot(root: psutil.Process) -> dict:
    """{pid: {"cmd", "cpu": user+sys s, "threads": {tid: user+sys s}}} of the tree under root."""
    out = {}
    try:
        procs = [root] + root.children(recursive=True)
    except psutil.NoSuchProcess:
        return out
    for p in procs:
        try:
            with p.oneshot():
                t = p.cpu_times()
                out[p.pid] = {"cmd": " ".join(p.cmdline()), "cpu": t.user + t.system,
                              "threads": {th.id: th.user_time + th.system_time
                                          for th in p.threads()}}
        except (psutil.NoSuchProcess, psutil.AccessDenied, psutil.ZombieProcess):
            continue
    return out


def run(cmd, env, output):
    """Runs cmd, sampling its tree and the records in `output` every 0.1 s: (wall s, the
    samples [(t, records, snapshot)], stderr)."""
    samples = []
    pathlib.Path(output).unlink(missing_ok=True)
    t0 = time.monotonic()
    p = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    root = psutil.Process(p.pid)
    err = []
    reader = threading.Thread(target=lambda: err.append(p.stderr.read()))
    reader.start()
    while p.poll() is None:
        try:
            records = pathlib.Path(output).read_bytes().count(b"\n")
        except OSError:
            records = 0
        samples.append((time.monotonic() - t0, records, snapshot(root)))
        time.sleep(0.1)
    wall = time.monotonic() - t0
    reader.join()
    if p.returncode != 0:
        sys.exit(f"{' '.join(cmd)}: exit {p.returncode}\n{err[0]}")
    return wall, samples, err[0]


def cpu_between(a: dict, b: dict) -> dict:
    """Per process of b: its CPU s since a (all of it if it started after a), and per thread."""
    out = {}
    for pid, e in b.items():
        if not e["cmd"] and pid in a:
            e = dict(e, cmd=a[pid]["cmd"])
        before = a.get(pid, {"cpu": 0.0, "threads": {}})
        threads = {tid: c - before["threads"].get(tid, 0.0) for tid, c in e["threads"].items()}
        out[pid] = {"cmd": e["cmd"], "cpu": e["cpu"] - before["cpu"], "threads": threads}
    return out


def describe(title, frames, seconds, procs):
    """Lines of a span: frames/s, CPU by role, each process and its busiest threads."""
    by_role = collections.Counter()
    total = 0.0
    lines = []
    for pid, e in sorted(procs.items()):
        r = "scan" if "lidarq.fleet" not in e["cmd"] and " scan " in e["cmd"] else role(e["cmd"])
        by_role[r] += e["cpu"]
        total += e["cpu"]
        busy = sorted(((c, tid) for tid, c in e["threads"].items() if c >= 0.01), reverse=True)
        top = ", ".join(f"{'main' if tid == pid else tid} {c:.2f}" for c, tid in busy[:6])
        lines.append(f"    {r:<17} pid {pid:<7} {e['cpu']:7.2f} s  threads: {top}")
    roles = ", ".join(f"{r} {c:.2f}" for r, c in sorted(by_role.items()))
    rate = frames / seconds if seconds > 0 else 0.0
    per_cpu = frames / total if total > 0 else 0.0
    print(f"  {title}: {frames} frames in {seconds:.2f} s, {rate:.1f} frames/s; CPU {total:.2f} s "
          f"({roles}); {per_cpu:.1f} frames per CPU s, {1000 * total / max(frames, 1):.2f} CPU ms "
          "a frame")
    for line in lines:
        print(line)
    return rate, per_cpu


def report(name, frames, wall, samples, stderr):
    """A run's whole span and its steady one (from 20 % of the records to 90 %); the steady
    frames per CPU s."""
    print(f"{name}: wall {wall:.2f} s")
    last = {}  # each process's latest CPU s, each thread's latest, its first command line
    for _, _, snap in samples:
        for pid, e in snap.items():
            kept = last.setdefault(pid, {"cmd": e["cmd"], "threads": {}})
            kept["cpu"] = e["cpu"]
            kept["threads"].update(e["threads"])
            if not kept["cmd"]:
                kept["cmd"] = e["cmd"]
    describe("whole run", frames, wall, last)
    lo = next((s for s in samples if s[1] >= 0.2 * frames), None)
    hi = next((s for s in samples if s[1] >= 0.9 * frames), None)
    if lo is None or hi is None or hi[1] <= lo[1]:
        return None, None
    return describe("steady (20 %..90 % of the records)", hi[1] - lo[1], hi[0] - lo[0],
                    cpu_between(lo[2], hi[2]))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=600)
    ap.add_argument("--workers", default="1,2")
    ap.add_argument("--threads", type=int, default=1, help="threads of each worker's scorer")
    ap.add_argument("--files-per-task", type=int, default=None,
                    help="the fleet's --files-per-task (default: the fleet's own default)")
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--cli", default=str(ROOT / "build" / "lidarq"))
    a = ap.parse_args()
    data = pathlib.Path(os.environ.get("LIDARQ_DATA_DIR", ROOT.parent / "shared" / "data"))
    kitti = sorted((data / "kitti_hdl64").glob("*.bin"))
    env = dict(os.environ, PYTHONPATH=os.environ.get("PYTHONPATH", str(ROOT / "build" / "python")))
    with tempfile.TemporaryDirectory() as tmp:
        d = pathlib.Path(tmp) / "drive"
        d.mkdir()
        for i in range(a.frames):
            (d / f"{i:06d}.bin").symlink_to(kitti[i % len(kitti)])
        print(f"{a.frames} KITTI frames, load average {os.getloadavg()[0]:.1f} at the start")
        out = str(pathlib.Path(tmp) / "out.jsonl")
        cores = ",".join(str(c) for c in sorted(os.sched_getaffinity(0))[:a.threads])
        # scan on as many cores as a worker has threads, with as many readers.
        runs = {"scan": ["taskset", "-c", cores, a.cli, "scan", str(d), "--readers",
                         str(a.threads), "--output", out, "--force"]}
        for w in [int(x) for x in a.workers.split(",") if x]:
            runs[w] = [sys.executable, "-m", "lidarq.fleet", str(d), "--workers", str(w),
                       "--threads-per-worker", str(a.threads), "--no-progress", "--output", out,
                       "--force"] + (["--files-per-task", str(a.files_per_task)]
                                     if a.files_per_task else [])
        rates = collections.defaultdict(list)
        per_cpu = collections.defaultdict(list)
        for r in range(a.repeats):  # interleaved, so that a change of load hits every kind
            for k, cmd in runs.items():
                name = (f"lidarq scan (taskset -c {cores})" if k == "scan"
                        else f"fleet {k} worker(s) x {a.threads} thread(s)")
                rate, cpu = report(f"{name}, round {r + 1}", a.frames, *run(cmd, env, out))
                if rate:
                    rates[k].append(rate)
                    per_cpu[k].append(cpu)
        print(f"medians of {a.repeats} (steady span):")
        med = {k: (statistics.median(rates[k]), statistics.median(per_cpu[k])) for k in rates}
        for k, (rate, cpu) in med.items():
            vs = (f"; fleet / scan: {rate / med['scan'][0]:.3f}x frames/s, CPU overhead a "
                  f"frame {100 * (med['scan'][1] / cpu - 1):.1f} %") if k != "scan" else ""
            print(f"  {k}: {rate:.1f} frames/s, {cpu:.1f} frames per CPU s{vs}")
        ws = [k for k in med if k != "scan"]
        for k in ws[1:]:
            print(f"  {k} workers / {ws[0]}: {med[k][0] / med[ws[0]][0]:.3f}x frames/s, "
                  f"{med[k][1] / med[ws[0]][1]:.3f}x frames per CPU s")
        print(f"load average {os.getloadavg()[0]:.1f} at the end")


if __name__ == "__main__":
    main()
