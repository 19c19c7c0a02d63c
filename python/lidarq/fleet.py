"""python3 -m lidarq.fleet INPUT... --output OUT.jsonl [--scheduler tcp://HOST:PORT] [--workers N]

`lidarq scan` spread over a Dask cluster: the same frame options (parsed by the CLI's own code,
--config included), the same records (built by the same C++), the same output file (one append
per record, --resume by source and frame index, refusing other settings).

Without --scheduler the job starts a LocalCluster of --workers processes on this machine; with
one it runs on that cluster, whose workers must import this package (the same lidarq build on
PYTHONPATH) and read the inputs at the same paths. The sequence is cut into tasks of
--files-per-task frame files, and each capture or bag into ranges of --frames-per-task frames
(read from their first frame on, FrameSource::skip_to); each worker thread keeps one Scorer
for the whole job (a LocalCluster's workers run --threads-per-worker threads, a frame each on a
Scorer of one thread; a --scheduler's workers score each frame on --threads-per-worker
threads). The capture and bag options (--topic, --port, --meta, --calibration,
--return, --cut-azimuth) and the verdicts (--threshold, a calibration in --config) are scan's.
Records reach --output as tasks finish, each written once: a worker killed mid-task has its
tasks run again elsewhere (by Dask) and a record that arrives twice is dropped by (source,
frame index, and a bag's topic). An input whose task keeps killing workers is retried alone
(a range of frames frame by frame), then given an error record; a file that cannot be read
gets scan's error record and the rest goes on.
"""

from __future__ import annotations

import json
import os
import sys
import time
from typing import Optional

from . import _lidarq
from ._fleet_tasks import score_inputs

PROG = "lidarq.fleet"

# An item of work: (path, index in the sequence, timestamp, first frame, frames; -1: the rest).
Item = tuple


def _say(message: str) -> None:
    print(f"{PROG}: {message}", file=sys.stderr, flush=True)


def _key(record: dict) -> tuple[str, int, str]:
    """A record's identity: its source, its frame's index in that source (0 for a file) and,
    for a bag's, its topic."""
    topic = record.get("topic")
    return (record.get("source", ""), int(record.get("frame_index", 0)),
            topic if isinstance(topic, str) else "")


def _tasks(items: list, files_per_task: int) -> list[list]:
    """Items grouped into tasks: frame files --files-per-task at a time, each range of a
    container's frames a task of its own (it holds --frames-per-task frames already)."""
    tasks: list[list] = []
    files: list = []
    for item in items:
        if item[4] < 0 and not _lidarq.is_container_file(item[0]):
            files.append(item)
            if len(files) == files_per_task:
                tasks.append(files)
                files = []
        else:
            tasks.append([item])
    if files:
        tasks.append(files)
    return tasks


def _files_per_task(items: list, slots: int, given: int) -> int:
    """--files-per-task, or by default 16 (a Dask task costs ~5 ms of CPU between the
    scheduler, the client and the worker: at 4 KITTI files a task that was a fifth of the
    job's CPU, at 16 a twentieth), fewer when that would leave a worker thread (a slot) under
    4 tasks (the last ones keep every worker busy to the end)."""
    if given > 0:
        return given
    files = sum(1 for item in items if item[4] < 0 and not _lidarq.is_container_file(item[0]))
    return max(1, min(16, files // (4 * max(1, slots))))


def _split(chunk: list) -> list[list]:
    """A task that killed its workers, cut smaller to find what kills them: one item each, a
    range of frames one frame each; [] when it is one already."""
    if len(chunk) > 1:
        return [[item] for item in chunk]
    path, index, timestamp, first, count = chunk[0]
    if count > 1:
        return [[(path, index, timestamp, first + k, 1)] for k in range(count)]
    return []


class _Progress:
    """A tqdm bar on a terminal; nothing otherwise (the summary still comes)."""

    def __init__(self, total: int, enabled: bool):
        self._bar = None
        if enabled and sys.stderr.isatty():
            try:
                from tqdm import tqdm
                self._bar = tqdm(total=total, unit="frame", desc=PROG, file=sys.stderr)
            except ImportError:
                pass

    def update(self, n: int) -> None:
        if self._bar is not None:
            self._bar.update(n)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def _connect(plan: dict):
    """A Dask client: on the --scheduler's cluster, or on a LocalCluster of --workers."""
    from distributed import Client, LocalCluster
    if plan["scheduler"]:
        return Client(plan["scheduler"], timeout="30s"), None
    workers = plan["workers"] or os.cpu_count() or 1
    import dask
    # Dask's profiler samples each worker's Python stack every 10 ms; a fleet task spends its
    # time in C++ without the GIL, so the samples say nothing and only take CPU from scoring.
    dask.config.set({"distributed.worker.profile.enabled": False})
    # Dask's periodic work, timed rather than per task, on the event loops of this process
    # (scheduler, nannies, client) and of each worker: with the defaults it took ~7 % of a core
    # here and ~4 % in each worker, CPU the workers' scoring lacks once they fill the cores.
    # The fleet's tasks are uniform and queued on the scheduler, so stealing has nothing to
    # balance; the loop health check, the memory monitor (a worker's memory limit is still
    # enforced, within a second) and the system monitor (dashboard statistics) run less often.
    dask.config.set({"distributed.scheduler.work-stealing": False,
                     "distributed.admin.tick.interval": "500ms",
                     "distributed.worker.memory.monitor-interval": "1s",
                     "distributed.admin.system-monitor.interval": "5s"})
    # A worker of T threads scores T frames at once, each thread with a Scorer of one thread
    # (as scan's readers: a frame each), rather than one frame at a time on a T-thread Scorer,
    # whose pools wait on each other within every frame (1 worker x 2 threads: 32 % more CPU
    # a frame than scan on 2 cores; the scan_records call runs without the GIL).
    cluster = LocalCluster(n_workers=workers, threads_per_worker=_local_threads(plan, workers),
                           processes=True,
                           dashboard_address=None, silence_logs=40)
    return Client(cluster), cluster


def _local_threads(plan: dict, workers: int) -> int:
    """The threads of each LocalCluster worker: --threads-per-worker, by default the cores
    shared out."""
    return plan["threads_per_worker"] or max(1, (os.cpu_count() or 1) // max(1, workers))


def _job(plan: dict) -> dict:
    """What each task needs to make its worker's Scorer and records."""
    # A LocalCluster's workers run a thread per frame (_connect); a --scheduler's score each
    # frame on --threads-per-worker threads (0: one per core).
    threads = 1 if not plan["scheduler"] else plan["threads_per_worker"]
    return {"backend": plan["backend"], "device": plan["device"], "threads": threads,
            "options": [list(o) for o in plan["options"]],
            "elevation_table": plan["elevation_table"], "cells": plan["cells"],
            "source_setup": [list(o) for o in plan["source_setup"]],
            "source_args": [list(o) for o in plan["source_args"]],
            "threshold": plan["verdict_threshold"], "calibration": plan["calibration"]}


def run(plan: dict) -> int:
    mode = "resume" if plan["resume"] else "overwrite" if plan["force"] else "create"
    try:
        journal = _lidarq.Journal(plan["output"], mode, plan["setup_json"])
    except _lidarq.InvalidArgumentError as e:
        _say(str(e))
        return 2
    except _lidarq.Error as e:
        _say(str(e))
        return 1
    done = set(journal.keys())
    done_frames = {(source, frame) for source, frame, _ in done}
    items = [tuple(s) for s in plan["sequence"]]

    def finished(item) -> bool:  # every record of the item is in the file already
        path, _, _, first, count = item
        if not _lidarq.is_container_file(path):
            return (path, 0) in done_frames
        return count > 0 and all((path, first + k) in done_frames for k in range(count))

    # A container's open last range is read again, its frames in the file dropped on arrival.
    todo = [item for item in items if not finished(item)]
    if plan["resume"]:
        _say(f"resuming {plan['output']}: {len(items) - len(todo)} inputs done, "
             f"{len(todo)} to go")
    client, cluster = _connect(plan)
    info = client.scheduler_info().get("workers", {})
    workers = len(info) or 1
    slots = sum(w.get("nthreads", 1) for w in info.values()) or 1  # tasks run at once
    job = _job(plan)
    progress = _Progress(len(todo), plan["progress"])
    written = failed = anomalous = 0
    threshold = plan["threshold"]
    start = time.monotonic()
    first_record = last_record = None
    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    def submit(chunk):
        future = client.submit(score_inputs, job, chunk, pure=False)
        pending[future] = chunk
        return future

    pending: dict = {}
    # with_results: Dask fetches each result as its task ends, in the background, rather than
    # one round trip per task from this loop (which made the job ~2x slower than its workers).
    per_task = _files_per_task(todo, slots, plan["files_per_task"])
    stream = as_completed([submit(c) for c in _tasks(todo, per_task)],
                          with_results=True, raise_errors=False)

    def error_lines(chunk, message):
        return [_lidarq.error_line(p, i, t, first if _lidarq.is_container_file(p) else None,
                                   message, plan["setup_json"], plan["verdict_threshold"],
                                   plan["calibration"])
                for p, i, t, first, _ in chunk]

    interrupted = False
    try:
        for future, result in stream:
            chunk = pending.pop(future)
            smaller = _split(chunk) if isinstance(result, KilledWorker) else []
            if smaller:  # find what kills workers: smaller tasks
                for part in smaller:
                    stream.add(submit(part))
                continue
            if isinstance(result, KilledWorker):
                lines = error_lines(chunk, f"every worker that scored it died ({result})")
            elif isinstance(result, BaseException):  # the task failed (no scorer there, ...)
                lines = error_lines(chunk, f"{type(result).__name__}: {result}")
            else:
                lines = result
            if lines:
                last_record = time.monotonic()
                if first_record is None:
                    first_record = last_record
            for line in lines:
                record = json.loads(line)
                key = _key(record)
                if key in done:
                    continue
                journal.append(line)
                done.add(key)
                written += 1
                if record.get("status") == "error":
                    failed += 1
                    _say(record.get("error", "error"))
                elif _anomalous(record, threshold):
                    anomalous += 1
            progress.update(len(chunk))
    except KeyboardInterrupt:
        interrupted = True
    finally:
        progress.close()
        journal.close()
        client.close()
        if cluster is not None:
            cluster.close()
    elapsed = time.monotonic() - start
    if interrupted:
        _say(f"stopped after {written} records this run; they are in {plan['output']}. "
             "To continue: the same command with --resume")
        return 130
    summary, text = journal.summary(plan["threshold"])
    sys.stderr.write(text)
    rate = written / elapsed if elapsed > 0 else 0.0
    # From the first record to the last: the rate once the workers run (their imports, first
    # Scorer and first task are before it), what a long job approaches.
    steady = ""
    if first_record is not None and last_record > first_record and written > 1:
        steady = (f"; {(written - 1) / (last_record - first_record):.1f} frames/s from the "
                  "first record to the last")
    _say(f"{written} frames this run, {failed} failed, {anomalous} anomalous, in {elapsed:.1f} s: "
         f"{rate:.1f} frames/s on {workers} workers{steady}")
    statuses = summary.get("status", {})
    return 1 if statuses.get("error", 0) else 0


def _anomalous(record: dict, threshold: Optional[float]) -> bool:
    """The record's own verdict when it carries one, else its score below --threshold."""
    if "anomalous" in record:
        return record["anomalous"] is True
    score = record.get("score")
    return threshold is not None and isinstance(score, (int, float)) and score < threshold


def main(argv: Optional[list[str]] = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    try:
        plan = _lidarq.fleet_plan(args)
    except _lidarq.Error as e:
        _say(str(e))
        return 2
    if "help" in plan:
        print(plan["help"])
        return 0
    return run(plan)


if __name__ == "__main__":
    sys.exit(main())
