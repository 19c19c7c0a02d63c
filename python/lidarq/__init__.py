"""lidarq: is this LiDAR frame anomalous?

Scores LiDAR frames by the spatial autocorrelation (Moran's I) of their ranges per cell of a
range image, weighted by an intensity term: near 1 for clean surfaces, low means anomalous
(docs/METRIC.md). This package is the C++ library's Python face:

    >>> import numpy as np, lidarq
    >>> points = np.fromfile("000000.bin", dtype=np.float32).reshape(-1, 4)
    >>> lidarq.score(points, sensor="hdl64")["score"]
    0.598...
    >>> scorer = lidarq.Scorer(sensor="hdl64")          # keeps its device and buffers
    >>> records = [scorer.score(f) for f in lidarq.frames("drive/")]

Every record is a dict with exactly the keys of a `lidarq score` JSON Lines record (built by
the CLI's own code), per-cell values (``cells=True``) as NumPy arrays of the grid's shape.

Setup options are the CLI's long options as keywords, dashes as underscores: ``sensor``,
``elevations``, ``rows``, ``cols``, ``fov_up``, ``fov_down``, ``az_min``, ``az_max``,
``rows_from``, ``labels``, ``fields``, ``cell`` (``"4x64"`` or ``(4, 64)``), ``weights``,
``gamma_ref``, ``k``, ``empty_cells``, ``intensity`` (and any the library adds later), plus
``elevation_table`` (beam elevations in degrees, instead of an ``elevations`` file) and
``config`` (a TOML or JSON file of options; keywords win over it). Unset means the default:
the hdl64 preset, its 4x64 cell included.

Source options say how captures and bags are read, as scan's flags of the same names:
``topic`` (a bag's PointCloud2 topic), ``port``, ``meta`` (Ouster metadata JSON),
``calibration`` (Velodyne db.xml), ``return_`` (dual returns: "strongest", "last",
"nearest"; ``return`` is a Python keyword) and ``cut_azimuth`` (and any the CLI adds later).
lidarq.frames, Scorer.score_file and the fleet job take them; a config file may hold them too.

Arrays (the conversion rule): points are an (N, 4) array of x, y, z, intensity, or (N, 5)
with the ring; a range image is two (rows, cols) arrays. A float32 array in C order is read
where it lies, without a copy (the points of a frame are projected in place). Any other
real-number dtype (float64, float16, ints, uints), byte order or memory layout is converted
once to a float32 C-order copy (float64 values are rounded to float32, as every lidarq reader
stores them). Booleans, complex numbers, objects, strings and any other shape raise
ValueError. Range images are copied once into the scorer's image (rows x cols floats, the
size of the output grid, not of the point cloud).

Scoring releases the GIL (reading, projecting and scoring run without it), so threads with
one Scorer each score in parallel; one Scorer serialises its own calls. Library errors raise
lidarq.Error (or its subclasses InvalidArgumentError and ParseError, which are also
ValueErrors, FileError, also an OSError, and DeviceError) with the CLI's message and
``.code``, the error's kind.

The fleet job, `python3 -m lidarq.fleet`, is lidarq scan on a Dask cluster (lidarq/fleet.py).
"""

from __future__ import annotations

import os
from typing import Any, Iterable, Iterator, Optional, Sequence

from . import _lidarq
from ._lidarq import DeviceError, Error, FileError, Frame, InvalidArgumentError, ParseError

__version__: str = _lidarq.__version__

__all__ = [
    "score", "score_image", "frames", "Scorer", "Frame", "Error", "InvalidArgumentError",
    "ParseError", "FileError", "DeviceError", "__version__",
]


def _option_text(name: str, value: Any) -> str:
    """A keyword's value as the text the CLI would take for it."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if name == "cell" and isinstance(value, (tuple, list)):
        if len(value) != 2:
            raise ValueError(f"cell {value!r}: expected (rows, cols) or 'AxB'")
        return f"{int(value[0])}x{int(value[1])}"
    if isinstance(value, float):
        return repr(value)  # round-trip precision
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    return str(value)


def _setup_arguments(setup: dict) -> tuple[list[tuple[str, str]], Optional[list[float]],
                                             list[tuple[str, str]]]:
    """Keyword options as (name, text) pairs for the library: the setup's, the elevation
    table, and the source options' (how captures and bags are read, as scan's flags)."""
    names = set(_lidarq.setup_option_names())
    source_names = set(_lidarq.source_option_names())
    options: list[tuple[str, str]] = []
    sources: list[tuple[str, str]] = []
    table: Optional[list[float]] = None
    for key, value in setup.items():
        if value is None:
            continue
        if key == "elevation_table":
            table = [float(v) for v in value]
            continue
        name = key.rstrip("_").replace("_", "-")  # return_ (a Python keyword) is --return
        if name in source_names:
            sources.append((name, _option_text(name, value)))
            continue
        if name not in names:
            known = ", ".join(sorted(n.replace("-", "_") for n in names | source_names))
            raise TypeError(f"unexpected keyword argument {key!r} (options: {known}, "
                            "elevation_table, config)")
        options.append((name, _option_text(name, value)))
    return options, table, sources


class Scorer:
    """A reusable scorer: one backend's device, pipelines and buffers kept across calls.

    Scorer(backend="auto", device=None, *, config=None, threads=0, threshold=None, **setup)

    backend: "auto" (a hardware Vulkan GPU when there is one, else "cpu"), "vulkan", "cpu" or
    "reference"; a device failure falls back to "cpu" with a RuntimeWarning, as the CLI does.
    device: a Vulkan device index or name substring (default $LIDARQ_DEVICE, else the best).
    threads: the cpu backend's threads (0: one per core). config, **setup: the setup and
    source options (see the package docstring). threshold: judge each frame as `lidarq scan
    --threshold` does (anomalous below it, level 2 ERROR); a calibration in config (written by
    `lidarq calibrate --out`) judges frames too, with percentiles and z-scores: the records
    then carry scan's verdict fields (threshold, anomalous, percentile, z_score, level). Not thread-safe in the sense that calls on one Scorer run one
    at a time; use one Scorer per thread for parallel scoring.
    """

    def __init__(self, backend: str = "auto", device: Optional[str] = None, *,
                 config: Optional[str | os.PathLike] = None, threads: int = 0,
                 threshold: Optional[float] = None, **setup: Any):
        options, table, sources = _setup_arguments(setup)
        self._core = _lidarq.Scorer(backend, device or "", os.fspath(config) if config else "",
                                    int(threads), options, table, sources,
                                    None if threshold is None else float(threshold))

    def score(self, frame: Any, *, cells: bool = False, source: str = "<array>") -> dict:
        """Scores one frame: (N, 4|5) points, a lidarq.Frame, or the path of a frame file.

        Returns the record (the keys of `lidarq score`'s JSON Lines record; "source" is the
        path, the Frame's source, or ``source``). cells=True adds "cells": {"n", "moran",
        "multiplier", "mean_intensity"} as (grid rows, grid cols) arrays, NaN for empty cells.
        """
        if isinstance(frame, Frame):
            return self._core.score_frame(frame, cells)
        if isinstance(frame, (str, os.PathLike)):
            path = os.fspath(frame)
            if _lidarq.is_container_file(path):
                raise InvalidArgumentError(f"{path}: holds many frames: use Scorer.score_file "
                                           "or lidarq.frames")
            return self._core.score_path(path, cells)[0]
        return self._core.score_points(frame, cells, source)

    def score_image(self, range: Any, intensity: Any, *, cells: bool = False,
                    source: str = "<image>") -> dict:
        """Scores a range image: range and intensity as (rows, cols) arrays (range 0: no
        return). The angles come from the setup (its beam table when it has as many rows)."""
        return self._core.score_image(range, intensity, cells, source)

    def score_file(self, path: str | os.PathLike, *, cells: bool = False) -> list[dict]:
        """The records of every frame of a file: one for a frame file (`lidarq score FILE`'s),
        one per frame of a capture or bag (an error record for a frame that cannot be read)."""
        return self._core.score_path(os.fspath(path), cells)

    def score_batch(self, items: Iterable[Any], *, cells: bool = False,
                    source: str = "<array>") -> list[dict]:
        """Scores several frames in one backend batch (one device submission on Vulkan).

        Each item is (N, 4|5) points, a (range, intensity) pair or a lidarq.Frame. The first
        frame that cannot be scored raises (naming its source)."""
        return self._core.score_batch(list(items), cells, source)

    @property
    def backend(self) -> str:
        """The backend scoring now ("cpu" after a fallback)."""
        return self._core.backend

    @property
    def device(self) -> str:
        """The device scoring now ("cpu" for host backends)."""
        return self._core.device

    @property
    def choice(self) -> dict:
        """What backend= became and why: {"requested", "backend", "reason"}."""
        return self._core.choice

    @property
    def setup(self) -> dict:
        """The resolved setup, as every record's "setup"."""
        return self._core.setup

    def validation_messages(self) -> list[str]:
        """Vulkan validation messages so far (with LIDARQ_VALIDATION=1; close() first for the
        teardown's)."""
        return self._core.validation_messages()

    def close(self) -> None:
        """Releases the device now; the Scorer cannot score afterwards."""
        self._core.close()

    def __enter__(self) -> "Scorer":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def _split(kwargs: dict) -> tuple[dict, dict]:
    """Scorer arguments apart from record arguments (cells, source)."""
    record = {k: kwargs.pop(k) for k in ("cells", "source") if k in kwargs}
    return kwargs, record


def score(points: Any, sensor: Optional[str] = None, *, backend: str = "auto",
          device: Optional[str] = None, **options: Any) -> dict:
    """Scores one frame of (N, 4) x, y, z, intensity (or (N, 5) with the ring) points.

    sensor: a preset name (None: the default, hdl64). options: cells=, source=, config=,
    threads=, threshold= and the setup and source options (see the package docstring). Makes a Scorer for the call:
    use lidarq.Scorer for many frames.
    """
    scorer_args, record = _split(options)
    with Scorer(backend, device, sensor=sensor, **scorer_args) as s:
        return s.score(points, **record)


def score_image(range: Any, intensity: Any, sensor: Optional[str] = None, *,
                backend: str = "auto", device: Optional[str] = None, **options: Any) -> dict:
    """Scores a range image given as (rows, cols) range and intensity arrays; as score()."""
    scorer_args, record = _split(options)
    with Scorer(backend, device, sensor=sensor, **scorer_args) as s:
        return s.score_image(range, intensity, **record)


def frames(path: str | os.PathLike, *, config: Optional[str | os.PathLike] = None,
           **setup: Any) -> Iterator[Frame]:
    """The frames of any input lidarq reads, in order, as lidarq.Frame objects.

    path: a frame file (.bin, .pcd.bin, .pcd, .ply, .csv, .txt, .npy), a directory (its frame
    files sorted by name, as lidarq scan takes it) or a container of many frames (captures,
    bags). Each Frame has .points ((N, 4|5) float32) or .image ((range, intensity)), .source,
    .frame_index, .timestamp, .fields and .warnings. The setup options say how files are read
    (fields=, the angles of .npy images), the source options how captures and bags are (topic=,
    port=, meta=, calibration=, return_=, cut_azimuth=). A frame that cannot be read raises
    lidarq.Error.
    """
    options, table, sources = _setup_arguments(setup)
    cfg = os.fspath(config) if config else ""
    for p in _lidarq.expand_inputs([os.fspath(path)], "", False):  # as lidarq scan does
        yield from _lidarq.open_frames(p, cfg, options, table, sources)
