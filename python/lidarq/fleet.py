"""python3 -m lidarq.fleet INPUT... --output OUT.jsonl [--scheduler tcp://HOST:PORT] [--workers N]

`lidarq scan` spread over a Dask cluster: the same frame options (parsed by the CLI's own code,
--config included), the same records (built by the same C++), the same output file (one append
per record, --resume by source and frame index, refusing other settings).

Without --scheduler the job starts a LocalCluster of --workers processes on this machine; with
one it runs on that cluster, whose workers must import this package (the same lidarq build on
PYTHONPATH) and read the inputs at the same paths. The sequence is cut into tasks of
--files-per-task inputs; each worker process keeps one Scorer for the whole job. Records reach
--output as tasks finish, each written once: a worker killed mid-task has its tasks run again
elsewhere (by Dask) and a record that arrives twice is dropped by (source, frame index). An
input whose task keeps killing workers is retried alone, then given an error record; a file
that cannot be read gets scan's error record and the rest goes on.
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


def _say(message: str) -> None:
    print(f"{PROG}: {message}", file=sys.stderr, flush=True)


def _key(record: dict) -> tuple[str, int]:
    """A record's identity: its source and its frame's index in that source (0 for a file)."""
    return record.get("source", ""), int(record.get("frame_index", 0))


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


def _chunks(items: list, size: int) -> list[list]:
    return [items[i:i + size] for i in range(0, len(items), size)]


def _connect(plan: dict):
    """A Dask client: on the --scheduler's cluster, or on a LocalCluster of --workers."""
    from distributed import Client, LocalCluster
    if plan["scheduler"]:
        return Client(plan["scheduler"], timeout="30s"), None
    workers = plan["workers"] or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           dashboard_address=None, silence_logs=40)
    return Client(cluster), cluster


def _job(plan: dict, workers: int) -> dict:
    """What each task needs to make its worker's Scorer and records."""
    threads = plan["threads_per_worker"]
    if threads == 0 and not plan["scheduler"]:
        threads = max(1, (os.cpu_count() or 1) // max(1, workers))
    return {"backend": plan["backend"], "device": plan["device"], "threads": threads,
            "options": [list(o) for o in plan["options"]],
            "elevation_table": plan["elevation_table"], "cells": plan["cells"]}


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
    sequence = [tuple(s) for s in plan["sequence"]]
    # A frame file with a record is done; a container is read again and its frames already
    # in the file dropped as they arrive.
    todo = [s for s in sequence if _lidarq.is_container_file(s[0]) or (s[0], 0) not in done]
    if plan["resume"]:
        _say(f"resuming {plan['output']}: {len(sequence) - len(todo)} inputs done, "
             f"{len(todo)} to go")
    client, cluster = _connect(plan)
    workers = len(client.scheduler_info().get("workers", {})) or 1
    job = _job(plan, workers)
    progress = _Progress(len(todo), plan["progress"])
    written = failed = anomalous = 0
    threshold = plan["threshold"]
    start = time.monotonic()
    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    def submit(chunk):
        future = client.submit(score_inputs, job, chunk, pure=False)
        pending[future] = chunk
        return future

    pending: dict = {}
    # with_results: Dask fetches each result as its task ends, in the background, rather than
    # one round trip per task from this loop (which made the job ~2x slower than its workers).
    stream = as_completed([submit(c) for c in _chunks(todo, plan["files_per_task"])],
                          with_results=True, raise_errors=False)
    interrupted = False
    try:
        for future, result in stream:
            chunk = pending.pop(future)
            if isinstance(result, KilledWorker) and len(chunk) > 1:
                for item in chunk:  # find the input that kills workers: one task each
                    stream.add(submit([item]))
                continue
            if isinstance(result, KilledWorker):
                lines = [_lidarq.error_line(p, i, t, f"every worker that scored it died ({result})",
                                            plan["setup_json"]) for p, i, t in chunk]
            elif isinstance(result, BaseException):  # the task failed (no scorer there, ...)
                lines = [_lidarq.error_line(p, i, t, f"{type(result).__name__}: {result}",
                                            plan["setup_json"]) for p, i, t in chunk]
            else:
                lines = result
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
    _say(f"{written} frames this run, {failed} failed, {anomalous} anomalous, in {elapsed:.1f} s: "
         f"{rate:.1f} frames/s on {workers} workers")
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
