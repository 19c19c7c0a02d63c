"""Writes a ROS 1 bag with Debian's python3-rosbag, for lidarq's tests.

    write_ros1_bag.py MANIFEST OUT.bag COMPRESSION [OUT.bag COMPRESSION ...]

MANIFEST has one line per message: topic <TAB> type <TAB> time_ns <TAB> file of its ROS 1
serialized bytes. Every OUT gets them all, in its compression (one run: Python's start
takes longer than writing). Messages are written raw, with message classes made from the message
definitions below (Debian ships no python3-sensor-msgs)."""
import sys

import genpy
import genpy.dynamic
import rosbag

POINTCLOUD2 = """std_msgs/Header header
uint32 height
uint32 width
sensor_msgs/PointField[] fields
bool    is_bigendian
uint32  point_step
uint32  row_step
uint8[] data
bool is_dense
================================================================================
MSG: std_msgs/Header
uint32 seq
time stamp
string frame_id
================================================================================
MSG: sensor_msgs/PointField
uint8 INT8    = 1
uint8 UINT8   = 2
uint8 INT16   = 3
uint8 UINT16  = 4
uint8 INT32   = 5
uint8 UINT32  = 6
uint8 FLOAT32 = 7
uint8 FLOAT64 = 8
string name
uint32 offset
uint8  datatype
uint32 count
"""

TYPES = {
    "sensor_msgs/PointCloud2": genpy.dynamic.generate_dynamic("sensor_msgs/PointCloud2", POINTCLOUD2)[
        "sensor_msgs/PointCloud2"],
    "std_msgs/String": genpy.dynamic.generate_dynamic("std_msgs/String", "string data\n")["std_msgs/String"],
}


def main():
    manifest, outs = sys.argv[1], sys.argv[2:]
    with open(manifest) as lines:
        messages = [line.rstrip("\n").split("\t") for line in lines]
    for out, compression in zip(outs[::2], outs[1::2]):
        # A small chunk threshold: each cloud closes its chunk, as 2 MB clouds do at rosbag's
        # default 768 KiB, with the small test frames.
        with rosbag.Bag(out, "w", compression=compression, chunk_threshold=64 * 1024) as bag:
            for topic, type_name, time_ns, path in messages:
                pytype = TYPES[type_name]
                with open(path, "rb") as f:
                    data = f.read()
                t = genpy.Time(int(time_ns) // 10**9, int(time_ns) % 10**9)
                bag.write(topic, (pytype._type, data, pytype._md5sum, None, pytype), t=t, raw=True)


if __name__ == "__main__":
    main()
