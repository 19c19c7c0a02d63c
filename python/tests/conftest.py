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


ROOT = HERE.parents[1]
OUSTER_PCAP = "ouster_pcaps/OS-1-128_v2.3.0_1024x10_lb_n3.pcap"  # 3 frames
OUSTER_META = "ouster_pcaps/OS-1-128_v2.3.0_1024x10.json"  # not NAME.json: --meta needed


def write_bag(path, messages):
    """A ROS 1 bag of sensor_msgs/PointCloud2 written by the C++ tests' writer
    (tests/support/write_ros1_bag.py, Debian's python3-rosbag): `messages` are (topic, (N, 4)
    float32 x y z intensity points, time in ns)."""
    import io
    import sys
    sys.path.insert(0, str(ROOT / "tests" / "support"))
    import write_ros1_bag as writer
    types = writer.genpy.dynamic.generate_dynamic("sensor_msgs/PointCloud2", writer.POINTCLOUD2)
    cloud2, field = types["sensor_msgs/PointCloud2"], types["sensor_msgs/PointField"]
    folder = pathlib.Path(path).parent
    lines = []
    for k, (topic, points, ns) in enumerate(messages):
        m = cloud2()
        m.header.stamp = writer.genpy.Time(ns // 10**9, ns % 10**9)
        m.header.frame_id = "velodyne"
        m.height, m.width = 1, len(points)
        m.fields = [field(name=n, offset=4 * i, datatype=7, count=1)
                    for i, n in enumerate(["x", "y", "z", "intensity"])]
        m.is_bigendian, m.point_step, m.row_step = False, 16, 16 * len(points)
        m.data = points.astype("<f4").tobytes()
        m.is_dense = True
        buf = io.BytesIO()
        m.serialize(buf)
        msg = folder / f"{pathlib.Path(path).stem}.{k}.msg"
        msg.write_bytes(buf.getvalue())
        lines.append(f"{topic}\tsensor_msgs/PointCloud2\t{ns}\t{msg}\n")
    manifest = folder / f"{pathlib.Path(path).stem}.manifest"
    manifest.write_text("".join(lines))
    subprocess.run(["/usr/bin/python3", str(ROOT / "tests" / "support" / "write_ros1_bag.py"),
                    str(manifest), str(path), "none"], check=True, timeout=60)
    return path


def kitti_bag(data, path):
    """A bag of the first three KITTI frames (every 4th point: small and quick) on /points and
    one on /other (so that --topic must choose)."""
    import numpy as np
    frames = [np.fromfile(p, dtype=np.float32).reshape(-1, 4)[::4]
              for p in sorted((data / "kitti_hdl64").glob("*.bin"))[:3]]
    t0 = 1_700_000_000 * 10**9
    return write_bag(path, [("/points", f, t0 + k * 10**8) for k, f in enumerate(frames)]
                     + [("/other", frames[0], t0 + 5 * 10**7)])


def calibration_config(cli, data, path):
    """`lidarq calibrate`'s config of the six KITTI frames at false-alarm rates 0.2 (ERROR)
    and 0.5 (WARN): some of those frames fall below each."""
    run_cli(cli, "calibrate", *sorted((data / "kitti_hdl64").glob("*.bin")), "--fpr", "0.2,0.5",
            "--out", path)
    return path
