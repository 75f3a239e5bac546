#!/usr/bin/env python3
"""Checks rosbag2 MCAP bags with software this project did not write.

    mcap_interop.py read BAG_DIR_OR_MCAP [TOPIC...]
                                           decode every message (of TOPICs only, if given)
                                           with mcap + mcap-ros2-support, check the rosbag2
                                           conventions, print a JSON summary
    mcap_interop.py write OUT.mcap         write a small ros2 MCAP with mcap_ros2.writer

Needs `pip install mcap mcap-ros2-support zstandard`. Exit codes: 0 ok, 1 check failed,
2 bad usage, 3 packages missing.
"""

import array
import glob
import json
import math
import os
import re
import sys

try:
    from mcap.reader import make_reader
    from mcap.writer import CompressionType
    from mcap_ros2.decoder import DecoderFactory
    from mcap_ros2.writer import Writer as Ros2Writer
except ImportError as exc:  # pragma: no cover - reported to the Rust test
    print(
        f"mcap_interop.py: missing Python package ({exc}); "
        "run: pip install mcap mcap-ros2-support zstandard",
        file=sys.stderr,
    )
    sys.exit(3)


def fail(msg):
    print(f"mcap_interop.py: {msg}", file=sys.stderr)
    sys.exit(1)


def plain(value):
    """A decoded ROS message as JSON-able data."""
    if hasattr(value, "__slots__") and not isinstance(value, (str, bytes)):
        return {k: plain(getattr(value, k)) for k in value.__slots__}
    if isinstance(value, (list, tuple, array.array)):
        return [plain(v) for v in value]
    if isinstance(value, (bytes, bytearray)):
        return list(value)
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if hasattr(value, "__dict__"):
        return {k: plain(v) for k, v in vars(value).items()}
    return value


def mcap_files(path):
    if os.path.isfile(path):
        return [path]
    files = glob.glob(os.path.join(path, "*.mcap"))

    def key(p):
        m = re.search(r"_(\d+)\.mcap$", p)
        return (int(m.group(1)) if m else -1, p)

    files.sort(key=key)
    if not files:
        fail(f"{path}: no .mcap files")
    return files


def read(path, only=None):
    topics = {}
    files = []
    total = 0
    for file in mcap_files(path):
        with open(file, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            header = reader.get_header()
            if header.profile != "ros2":
                fail(f"{file}: profile {header.profile!r}, expected 'ros2'")
            summary = reader.get_summary()
            if summary is None:
                fail(f"{file}: no summary section")
            for schema in summary.schemas.values():
                if schema.encoding != "ros2msg":
                    fail(f"{file}: schema {schema.name} has encoding {schema.encoding!r}")
            for channel in summary.channels.values():
                if channel.message_encoding != "cdr":
                    fail(f"{file}: channel {channel.topic} encoding {channel.message_encoding!r}")
                if "offered_qos_profiles" not in channel.metadata:
                    fail(f"{file}: channel {channel.topic} lacks offered_qos_profiles")
            rosbag2 = [m for m in reader.iter_metadata() if m.name == "rosbag2"]
            if not rosbag2 or "serialized_metadata" not in rosbag2[0].metadata:
                fail(f"{file}: no rosbag2 metadata record with serialized_metadata")
            count = 0
            for schema, channel, message, decoded in reader.iter_decoded_messages(topics=only):
                t = topics.setdefault(
                    channel.topic,
                    {
                        "type": schema.name,
                        "count": 0,
                        "first": None,
                        "last": None,
                        "first_log_time": message.log_time,
                        "first_publish_time": message.publish_time,
                        "first_sequence": message.sequence,
                        "offered_qos_profiles": channel.metadata.get("offered_qos_profiles", ""),
                    },
                )
                t["count"] += 1
                value = plain(decoded)
                if t["first"] is None:
                    t["first"] = value
                t["last"] = value
                t["last_log_time"] = message.log_time
                count += 1
            stats = summary.statistics
            if only is None and stats is not None and stats.message_count != count:
                fail(f"{file}: statistics say {stats.message_count} messages, decoded {count}")
            files.append({"path": os.path.basename(file), "messages": count, "library": header.library})
            total += count
    print(json.dumps({"files": files, "message_count": total, "topics": topics}, indent=1))


JOINT_STATE = """std_msgs/Header header
string[] name
float64[] position
float64[] velocity
float64[] effort
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
"""

FLOAT64_MULTI_ARRAY = """MultiArrayLayout layout
float64[] data
================================================================================
MSG: std_msgs/MultiArrayLayout
MultiArrayDimension[] dim
uint32 data_offset
================================================================================
MSG: std_msgs/MultiArrayDimension
string label
uint32 size
uint32 stride
"""

T0 = 1_767_225_600_000_000_000


def write(out):
    """20 joint states at 100 Hz and 5 torque arrays, values known to the Rust test."""
    with open(out, "wb") as f:
        w = Ros2Writer(f, compression=CompressionType.ZSTD)
        js = w.register_msgdef("sensor_msgs/msg/JointState", JOINT_STATE)
        tq = w.register_msgdef("std_msgs/msg/Float64MultiArray", FLOAT64_MULTI_ARRAY)
        for i in range(20):
            stamp = T0 + i * 10_000_000
            msg = {
                "header": {
                    "stamp": {"sec": stamp // 1_000_000_000, "nanosec": stamp % 1_000_000_000},
                    "frame_id": "base_link",
                },
                "name": ["q1", "q2", "q3"],
                "position": [0.001 * i, 0.002 * i, 0.003 * i],
                "velocity": [0.1, 0.2, 0.3],
                "effort": [10.0 * i, -1.5, 0.0],
            }
            w.write_message("/cpr/joint_states", js, msg, log_time=stamp + 50_000, publish_time=stamp, sequence=i)
            if i % 4 == 0:
                arr = {
                    "layout": {"dim": [{"label": "joint", "size": 3, "stride": 3}], "data_offset": 0},
                    "data": [float(i), 2.5, -3.0],
                }
                w.write_message("/cpr/joint_torques", tq, arr, log_time=stamp + 60_000, publish_time=stamp, sequence=i // 4)
        w.finish()


def main(argv):
    if len(argv) < 3 or argv[1] not in ("read", "write") or (argv[1] == "write" and len(argv) != 3):
        print(__doc__, file=sys.stderr)
        return 2
    if argv[1] == "read":
        read(argv[2], argv[3:] or None)
    else:
        write(argv[2])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
