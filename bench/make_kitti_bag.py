"""A ROS 1 bag of KITTI frames as sensor_msgs/PointCloud2, for bench/scan_e2e.sh's whole-command
timing of a bag (what a fleet log is):

    /usr/bin/python3 bench/make_kitti_bag.py DATA_DIR OUT.bag FRAMES COMPRESSION

The six kitti_hdl64 frames in turn, float32 x y z intensity (point_step 16), 0.1 s apart on
/velodyne_points, written by tests/support/write_ros1_bag.py (Debian's python3-rosbag)."""
import os
import struct
import subprocess
import sys
import tempfile

import numpy as np


def cloud2_ros1(points: np.ndarray, seq: int, sec: int, nsec: int) -> bytes:
    """The ROS 1 serialization of a PointCloud2 of float32 x y z intensity records."""
    def string(s: bytes) -> bytes:
        return struct.pack("<I", len(s)) + s
    fields = b"".join(string(name) + struct.pack("<IBI", 4 * k, 7, 1)
                      for k, name in enumerate([b"x", b"y", b"z", b"intensity"]))
    data = points.astype("<f4").tobytes()
    n = len(points)
    return (struct.pack("<III", seq, sec, nsec) + string(b"velodyne") +
            struct.pack("<III", 1, n, 4) + fields + struct.pack("<BII", 0, 16, 16 * n) +
            string(data) + b"\x01")


def main() -> int:
    data_dir, out, frames, compression = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
    clouds = [np.fromfile(os.path.join(data_dir, "kitti_hdl64", f"{k:06d}.bin"), "<f4").reshape(-1, 4)
              for k in range(6)]
    writer = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "support",
                          "write_ros1_bag.py")
    with tempfile.TemporaryDirectory() as tmp:
        manifest = os.path.join(tmp, "manifest")
        with open(manifest, "w") as m:
            for i in range(frames):
                t = 1317000000 * 10**9 + i * 10**8
                path = os.path.join(tmp, f"{i}.msg")
                with open(path, "wb") as f:
                    f.write(cloud2_ros1(clouds[i % 6], i, t // 10**9, t % 10**9))
                m.write(f"/velodyne_points\tsensor_msgs/PointCloud2\t{t}\t{path}\n")
        subprocess.run([sys.executable, writer, manifest, out, compression], check=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
