"""What a Dask worker runs for the fleet job (lidarq/fleet.py): its own module, so workers import
it by name rather than receive pickled code from the client's __main__."""

from __future__ import annotations

import threading
from typing import Optional

from . import _lidarq

_local = threading.local()  # one Scorer per worker thread (a Scorer runs one call at a time)


def _scorer(job: dict) -> "_lidarq.Scorer":
    """The worker's Scorer for the job's setup, made once and kept (device, pipelines, buffers)."""
    key = (job["backend"], job["device"], job["threads"],
           tuple(tuple(o) for o in job["options"]), tuple(job["elevation_table"] or ()))
    cache = getattr(_local, "scorers", None)
    if cache is None:
        cache = _local.scorers = {}
    if key not in cache:
        _lidarq.keep_frame_buffers_in_heap()
        cache[key] = _lidarq.Scorer(job["backend"], job["device"], "", job["threads"],
                                    [tuple(o) for o in job["options"]], job["elevation_table"])
    return cache[key]


def score_inputs(job: dict, inputs: list[tuple[str, int, Optional[float]]]) -> list[str]:
    """lidarq scan's records of `inputs` ((path, index, timestamp) each), as JSON Lines text:
    an input that cannot be scored gives its error record, never an exception."""
    scorer = _scorer(job)
    lines: list[str] = []
    for path, index, timestamp in inputs:
        lines.extend(scorer.scan_records(path, index, timestamp, job["cells"]))
    return lines
