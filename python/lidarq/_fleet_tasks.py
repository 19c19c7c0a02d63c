"""What a Dask worker runs for the fleet job (lidarq/fleet.py): its own module, so workers import
it by name rather than receive pickled code from the client's __main__."""

from __future__ import annotations

import threading
from typing import Optional

from . import _lidarq

_local = threading.local()  # one Scorer per worker thread (a Scorer runs one call at a time)


def _frozen(value):
    """A job's value as a hashable key: lists as tuples, all the way down."""
    if isinstance(value, (list, tuple)):
        return tuple(_frozen(v) for v in value)
    return value


def _scorer(job: dict) -> "_lidarq.Scorer":
    """The worker's Scorer for the job's setup, made once and kept (device, pipelines, buffers)."""
    key = _frozen([job[k] for k in ("backend", "device", "threads", "options", "elevation_table",
                                    "source_setup", "source_args", "threshold", "calibration")])
    cache = getattr(_local, "scorers", None)
    if cache is None:
        cache = _local.scorers = {}
    if key not in cache:
        _lidarq.keep_frame_buffers_in_heap()
        # The source options read as scan reads them: the setup's --sensor (a Velodyne
        # decoder) and --intensity-field as given on the client's command line, then the
        # source flags; the verdicts from the client's threshold and calibration.
        scorer = _lidarq.Scorer(job["backend"], job["device"], "", job["threads"],
                                [tuple(o) for o in job["options"]], job["elevation_table"],
                                [tuple(o) for o in job["source_args"]], job["threshold"],
                                [(k, list(v)) for k, v in job["calibration"]]
                                if job["calibration"] is not None else None,
                                [tuple(o) for o in job["source_setup"]])
        cache[key] = scorer
    return cache[key]


def score_inputs(job: dict, items: list[tuple[str, int, Optional[float], int, int]]) -> list[str]:
    """lidarq scan's records of `items` ((path, index, timestamp, first frame, frames) each:
    a frame file whole, a container's frames from `first` on, all when frames < 0), as JSON
    Lines text: what cannot be scored gives its error record, never an exception."""
    scorer = _scorer(job)
    lines: list[str] = []
    for path, index, timestamp, first, count in items:
        lines.extend(scorer.scan_records(path, index, timestamp, job["cells"], first, count))
    return lines
