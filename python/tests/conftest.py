"""Shared fixtures of the Python tests: the lidarq just built (ctest sets LIDARQ_CLI and
PYTHONPATH to the build tree) and the real frames of ../shared/data."""

import json
import os
import pathlib
import subprocess

import pytest

HERE = pathlib.Path(__file__).resolve().parent


def data_dir() -> pathlib.Path:
    env = os.environ.get("LIDARQ_DATA_DIR")
    return pathlib.Path(env) if env else HERE.parents[2] / "shared" / "data"


@pytest.fixture(scope="session")
def data():
    d = data_dir()
    if not (d / "kitti_hdl64").is_dir():
        pytest.skip(f"no real LiDAR frames at {d} (set LIDARQ_DATA_DIR)")
    return d


@pytest.fixture(scope="session")
def cli():
    path = os.environ.get("LIDARQ_CLI")
    assert path and os.path.exists(path), "LIDARQ_CLI names the lidarq built beside the module"
    return path


def run_cli(cli, *args, check=True, timeout=120, **kw):
    """Runs `lidarq ARGS...`; returns the CompletedProcess (text)."""
    p = subprocess.run([cli, *map(str, args)], capture_output=True, text=True, timeout=timeout, **kw)
    if check and p.returncode != 0:
        raise AssertionError(f"lidarq {' '.join(map(str, args))}: exit {p.returncode}\n{p.stderr}")
    return p


def cli_records(cli, *args, **kw):
    """The JSON records `lidarq ARGS...` prints on stdout."""
    out = run_cli(cli, *args, **kw).stdout
    return [json.loads(line) for line in out.splitlines() if line.strip()]


def read_jsonl(path):
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]
