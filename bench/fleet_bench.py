#!/usr/bin/python3
"""The fleet job against `lidarq scan` on the same inputs (bench/RESULTS.md, "Fleet job").

    PYTHONPATH=build/python /usr/bin/python3 bench/fleet_bench.py [--frames 240] [--repeats 3]

Links the real KITTI frames (../shared/data or $LIDARQ_DATA_DIR) N times into a temporary
directory (links, not copies) and times, end to end and best of --repeats: `lidarq scan`, and
`python3 -m lidarq.fleet` on a LocalCluster of 1 worker with a 1-thread cpu scorer, 1 worker
with 2 threads (the default: cores / workers), and 2 workers of 1 thread. Prints the wall time and frames/s of each, and the fleet's own rate (from task
submission to the last record, without the cluster's start-up). Measures; asserts nothing.
"""

import argparse
import os
import pathlib
import re
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]


def timed(cmd, env):
    t0 = time.monotonic()
    p = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.monotonic() - t0
    if p.returncode != 0:
        sys.exit(f"{' '.join(cmd)}: exit {p.returncode}\n{p.stderr}")
    m = re.search(r"([0-9.]+) frames/s on", p.stderr)
    return wall, float(m.group(1)) if m else None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=240)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--cli", default=str(ROOT / "build" / "lidarq"))
    a = ap.parse_args()
    data = pathlib.Path(os.environ.get("LIDARQ_DATA_DIR", ROOT.parent / "shared" / "data"))
    kitti = sorted((data / "kitti_hdl64").glob("*.bin"))
    env = dict(os.environ, PYTHONPATH=str(ROOT / "build" / "python"))
    with tempfile.TemporaryDirectory() as tmp:
        d = pathlib.Path(tmp) / "drive"
        d.mkdir()
        for i in range(a.frames):
            (d / f"{i:06d}.bin").symlink_to(kitti[i % len(kitti)])
        runs = {"lidarq scan": [a.cli, "scan", str(d)],
                "fleet 1 worker x1": [sys.executable, "-m", "lidarq.fleet", str(d), "--workers", "1",
                                      "--threads-per-worker", "1"],
                "fleet 1 worker x2": [sys.executable, "-m", "lidarq.fleet", str(d), "--workers", "1"],
                "fleet 2 workers x1": [sys.executable, "-m", "lidarq.fleet", str(d), "--workers", "2"]}
        print(f"{a.frames} KITTI frames (hdl64 setup, cpu backend), {os.cpu_count()} cores, "
              f"best of {a.repeats}")
        print(f"{'run':<20} {'wall s':>8} {'frames/s':>9} {'fleet frames/s':>15}")
        for name, cmd in runs.items():
            best = None
            for r in range(a.repeats):
                out = pathlib.Path(tmp) / f"out{r}.jsonl"
                wall, rate = timed(cmd + ["--output", str(out), "--force"], env)
                if best is None or wall < best[0]:
                    best = (wall, rate)
            wall, rate = best
            print(f"{name:<20} {wall:8.2f} {a.frames / wall:9.1f} "
                  f"{(f'{rate:.1f}' if rate else '-'):>15}")


if __name__ == "__main__":
    main()
