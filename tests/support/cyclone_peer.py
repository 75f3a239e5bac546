#!/usr/bin/env python3
"""A DDS participant the project did not write (Eclipse Cyclone DDS's Python binding) that
talks to our nodes with ROS 2 type and topic names.

    cyclone_peer.py joint-interop --amplitude A   # used by tests/dds_interop.rs
    cyclone_peer.py estop true|false               # publish /cpr/estop (latched)

joint-interop: subscribes to rt/cpr/joint_states (sensor_msgs/JointState) and
rt/cpr/status (cpr_msgs/CprStatus), checks them field by field, and publishes
rt/cpr/platform_position (geometry_msgs/PointStamped) with known values until both were
received and checked. Prints one JSON line with what it saw; exit 0 on success, 1 on a
wrong value or a timeout.
"""

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "msgs" / "tests" / "fixtures"))

from cyclonedds.core import Qos, Policy  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from cyclonedds.util import duration  # noqa: E402

from make_fixtures import Bool, CprStatus, Header, JointState, Point, PointStamped, Time  # noqa: E402

POINT = dict(x=0.0125, y=-0.025, z=-0.11875)
FRAME = "cpr_base"


def participant():
    return DomainParticipant(int(os.environ.get("ROS_DOMAIN_ID", "0")))


def best_effort(depth=1):
    return Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(depth), Policy.Durability.Volatile)


def reliable(transient_local=False, depth=1):
    durability = Policy.Durability.TransientLocal if transient_local else Policy.Durability.Volatile
    return Qos(Policy.Reliability.Reliable(duration(milliseconds=100)), Policy.History.KeepLast(depth), durability)


def check_joint_state(msg, amplitude):
    problems = []
    if list(msg.name) != ["screw_1", "screw_2", "screw_3"]:
        problems.append(f"name {list(msg.name)}")
    expected = [amplitude, 2 * amplitude, 3 * amplitude]
    if any(abs(a - b) > 1e-12 for a, b in zip(msg.position, expected)) or len(msg.position) != 3:
        problems.append(f"position {list(msg.position)} != {expected}")
    if list(msg.velocity) != [-1.0, 0.0, 1.0]:
        problems.append(f"velocity {list(msg.velocity)}")
    if list(msg.effort) != [0.01, 0.02, 0.03]:
        problems.append(f"effort {list(msg.effort)}")
    now = time.time()
    stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
    if not abs(stamp - now) < 60:
        problems.append(f"stamp {stamp} far from now {now}")
    return problems


def check_status(msg):
    problems = []
    if msg.mode != "continuous" or msg.phase != "IDLE":
        problems.append(f"mode/phase {msg.mode}/{msg.phase}")
    for field, value in [("rate_per_min", 102.0), ("depth_m", 0.053), ("set_rate_per_min", 102.0),
                         ("set_depth_m", 0.053), ("next_pause_in_s", 17.5)]:
        if getattr(msg, field) != value:
            problems.append(f"{field} {getattr(msg, field)} != {value}")
    if msg.compressions_until_pause != 30 or msg.estop is not False or msg.compressions_done < 1:
        problems.append(f"counters {msg.compressions_done} {msg.compressions_until_pause} {msg.estop}")
    return problems


def joint_interop(amplitude, timeout_s):
    dp = participant()
    js_reader = DataReader(dp, Topic(dp, "rt/cpr/joint_states", JointState), qos=best_effort())
    status_reader = DataReader(dp, Topic(dp, "rt/cpr/status", CprStatus), qos=reliable(transient_local=True))
    point_writer = DataWriter(dp, Topic(dp, "rt/cpr/platform_position", PointStamped), qos=reliable(depth=10))
    seen = {"joint_state": None, "status": None}
    problems = []
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        now = time.time()
        sec = int(now)
        point_writer.write(PointStamped(
            header=Header(stamp=Time(sec=sec, nanosec=int((now - sec) * 1e9)), frame_id=FRAME),
            point=Point(**POINT)))
        for msg in js_reader.take(N=10):
            bad = check_joint_state(msg, amplitude)
            problems += bad
            if not bad:
                seen["joint_state"] = {"name": list(msg.name), "position": list(msg.position)}
        for msg in status_reader.take(N=10):
            bad = check_status(msg)
            problems += bad
            if not bad:
                seen["status"] = {"mode": msg.mode, "compressions_done": msg.compressions_done}
        if problems:
            break
        if all(seen.values()):
            # Keep publishing a little so the other side sees the points too.
            end = time.monotonic() + 1.0
            while time.monotonic() < end:
                point_writer.write(PointStamped(header=Header(stamp=Time(sec=sec, nanosec=0), frame_id=FRAME),
                                                point=Point(**POINT)))
                time.sleep(0.02)
            break
        time.sleep(0.02)
    ok = all(seen.values()) and not problems
    print(json.dumps({"ok": ok, "seen": seen, "problems": problems[:10]}), flush=True)
    return 0 if ok else 1


def estop(value, hold_s):
    dp = participant()
    writer = DataWriter(dp, Topic(dp, "rt/cpr/estop", Bool), qos=reliable(transient_local=True))
    writer.write(Bool(data=value))
    time.sleep(hold_s)
    print(json.dumps({"ok": True, "estop": value}), flush=True)
    return 0


def main():
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers(dest="command", required=True)
    j = sub.add_parser("joint-interop")
    j.add_argument("--amplitude", type=float, required=True)
    j.add_argument("--timeout", type=float, default=10.0)
    e = sub.add_parser("estop")
    e.add_argument("value", choices=["true", "false"])
    e.add_argument("--hold", type=float, default=2.0)
    args = parser.parse_args()
    if args.command == "joint-interop":
        return joint_interop(args.amplitude, args.timeout)
    return estop(args.value == "true", args.hold)


if __name__ == "__main__":
    sys.exit(main())
