#!/usr/bin/python3
"""The fleet job against `lidarq scan` on the same inputs (bench/RESULTS.md, "Fleet job").

    PYTHONPATH=build/python /usr/bin/python3 bench/fleet_bench.py [--frames 600] [--repeats 1]
        [--workers 1,2]

Links the real KITTI frames (../shared/data or $LIDARQ_DATA_DIR) N times into a temporary
directory (links, not copies) and runs, best of --repeats: `lidarq scan`, and `python3 -m
lidarq.fleet` on a LocalCluster of each --workers count, every worker with a 1-thread cpu
scorer (so that the counts compare processes, not threads). For each it prints the wall time
and frames/s end to end, and the fleet's own rates: from task submission to the last record
(without the LocalCluster's start-up) and from the first record to the last (once every worker
runs: what a long job approaches, without the workers' imports and first task). The ratios
printed at the end are of the steady rates, beside the machine's own ceiling: two `lidarq scan`
processes pinned to two cores at once against one pinned to one (taskset), which on a shared
machine bounds what 2 workers can show against 1. Measures; asserts nothing.
"""

import argparse
import os
import pathlib
import re
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]


def timed(cmd, env):
    """(wall s, the job's rate after start-up, its rate from first record to last)."""
    t0 = time.monotonic()
    p = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.monotonic() - t0
    if p.returncode != 0:
        sys.exit(f"{' '.join(cmd)}: exit {p.returncode}\n{p.stderr}")
    job = re.search(r"([0-9.]+) frames/s on", p.stderr)
    steady = re.search(r"([0-9.]+) frames/s from the first record to the last", p.stderr)
    return wall, float(job.group(1)) if job else None, float(steady.group(1)) if steady else None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=600)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--workers", default="1,2", help="LocalCluster sizes, comma-separated")
    ap.add_argument("--files-per-task", type=int, default=None,
                    help="the fleet's --files-per-task (default: the fleet's own default)")
    ap.add_argument("--cli", default=str(ROOT / "build" / "lidarq"))
    a = ap.parse_args()
    counts = [int(w) for w in a.workers.split(",") if w]
    data = pathlib.Path(os.environ.get("LIDARQ_DATA_DIR", ROOT.parent / "shared" / "data"))
    kitti = sorted((data / "kitti_hdl64").glob("*.bin"))
    env = dict(os.environ, PYTHONPATH=str(ROOT / "build" / "python"))
    with tempfile.TemporaryDirectory() as tmp:
        d = pathlib.Path(tmp) / "drive"
        d.mkdir()
        for i in range(a.frames):
            (d / f"{i:06d}.bin").symlink_to(kitti[i % len(kitti)])
        runs = {"lidarq scan": [a.cli, "scan", str(d)]}
        for w in counts:
            runs[f"fleet {w} worker{'s' if w > 1 else ''} x1"] = [
                sys.executable, "-m", "lidarq.fleet", str(d), "--workers", str(w),
                "--threads-per-worker", "1", "--no-progress"] + (
                    ["--files-per-task", str(a.files_per_task)] if a.files_per_task else [])
        print(f"{a.frames} KITTI frames (hdl64 setup, cpu backend), {os.cpu_count()} cores, "
              f"load average {os.getloadavg()[0]:.1f} at the start, best of {a.repeats}")
        print(f"{'run':<20} {'wall s':>8} {'frames/s':>9} {'after start-up':>15} "
              f"{'first to last':>14}")
        steady = {}
        for name, cmd in runs.items():
            best = None
            for r in range(a.repeats):
                out = pathlib.Path(tmp) / f"out{r}.jsonl"
                got = timed(cmd + ["--output", str(out), "--force"], env)
                if best is None or got[0] < best[0]:
                    best = got
            wall, rate, first_to_last = best
            steady[name] = first_to_last or a.frames / wall
            print(f"{name:<20} {wall:8.2f} {a.frames / wall:9.1f} "
                  f"{(f'{rate:.1f}' if rate else '-'):>15} "
                  f"{(f'{first_to_last:.1f}' if first_to_last else '-'):>14}")
        # The machine's own ceiling: one `lidarq scan` pinned to a core, then two at once
        # pinned to two cores. On an idle machine the pair does ~2x the work per second; on a
        # shared one, what it does bounds what 2 workers can show against 1.
        ceiling = None
        if len(os.sched_getaffinity(0)) >= 2 and shutil.which("taskset"):
            def pinned(core, r):
                return ["taskset", "-c", str(core), a.cli, "scan", str(d), "--output",
                        str(pathlib.Path(tmp) / f"pin{r}.jsonl"), "--force"]
            t0 = time.monotonic()
            subprocess.run(pinned(0, 0), capture_output=True, check=True)
            one = time.monotonic() - t0
            t0 = time.monotonic()
            pair = [subprocess.Popen(pinned(c, c + 1), stdout=subprocess.DEVNULL,
                                     stderr=subprocess.DEVNULL) for c in (0, 1)]
            for p in pair:
                p.wait()
            two = time.monotonic() - t0
            ceiling = 2 * one / two
            print(f"machine ceiling: 2 scans on 2 cores at once do {ceiling:.2f}x the work per "
                  f"second of 1 on 1 core ({one:.1f} s alone, {two:.1f} s for the pair)")
        names = list(runs)
        base = names[1] if len(names) > 1 else None
        for name in names[2:]:
            print(f"{name} / {base}: {steady[name] / steady[base]:.2f}x (first to last)")
        for name in names[1:]:
            print(f"{name} / lidarq scan: {steady[name] / steady[names[0]]:.2f}x "
                  "(first to last against scan's whole run)")


if __name__ == "__main__":
    main()
