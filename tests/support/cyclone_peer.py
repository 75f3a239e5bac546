#!/usr/bin/env python3
"""A DDS participant the project did not write (Eclipse Cyclone DDS's Python binding) that
talks to our nodes with ROS 2 type and topic names.

    cyclone_peer.py joint-interop --amplitude A   # used by tests/dds_interop.rs
    cyclone_peer.py estop true|false [--qos latched|default|sensor] [--delay S] [--mark PATH]
                                                   # publish /cpr/estop, S s after start (and once
                                                   # --readers readers matched), creating PATH just
                                                   # before the write; --qos: reliable + transient
                                                   # local (recommended), rclcpp/rclpy's default
                                                   # (reliable, volatile, keep last 10) or sensor
                                                   # data (best effort, volatile, keep last 5)
    cyclone_peer.py teleop-targets X,Y,Z [X,Y,Z ...] [--interval S] [--qos reliable|best-effort]
                                                   # publish /cpr/teleop/target, one point every S s
    cyclone_peer.py flood --count N [--rate HZ] [--delay S] [--mark PATH]
                                                   # N bad inputs, round robin: NaN, infinite and
                                                   # out-of-range task setpoints, joint setpoints
                                                   # and teleop targets, at HZ (0: at once)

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

from make_fixtures import (  # noqa: E402
    Bool, CprStatus, Header, JointSetpoint, JointState, Point, PointStamped, TaskSetpoint, Time, Vector3)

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


# The QoS profiles of ROS 2 (rmw_qos_profile_*) a publisher of /cpr/estop may use.
ESTOP_QOS = {
    "latched": lambda: reliable(transient_local=True),
    "default": lambda: reliable(depth=10),
    "sensor": lambda: best_effort(depth=5),
}


def wait_for_readers(writer, count, timeout_s):
    """Waits until `count` readers matched the writer (discovery done); False on timeout."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if writer.get_publication_matched_status().current_count >= count:
            return True
        time.sleep(0.01)
    return False


def estop(value, hold_s, delay_s=0.0, mark=None, qos="latched", readers=0):
    dp = participant()
    writer = DataWriter(dp, Topic(dp, "rt/cpr/estop", Bool), qos=ESTOP_QOS[qos]())
    # A delay (and the matched readers) let discovery finish first, so the time of the write
    # is the time of the fault: a volatile sample reaches only readers matched by then.
    time.sleep(delay_s)
    if readers and not wait_for_readers(writer, readers, 20.0):
        print(json.dumps({"ok": False, "error": f"fewer than {readers} readers matched"}), flush=True)
        return 1
    written_at = time.time()
    if mark:
        Path(mark).touch()
    writer.write(Bool(data=value))
    time.sleep(hold_s)
    print(json.dumps({"ok": True, "estop": value, "qos": qos, "written_at": written_at}), flush=True)
    return 0


def teleop_targets(points, interval_s, qos, delay_s):
    """Publishes each point (m) on /cpr/teleop/target, `interval_s` apart."""
    dp = participant()
    profile = reliable(depth=10) if qos == "reliable" else best_effort(depth=10)
    writer = DataWriter(dp, Topic(dp, "rt/cpr/teleop/target", PointStamped), qos=profile)
    time.sleep(delay_s)
    sent = []
    for i, (x, y, z) in enumerate(points):
        if i:
            time.sleep(interval_s)
        writer.write(PointStamped(header=stamp_now(), point=Point(x=x, y=y, z=z)))
        # JSON has no NaN: a non-finite coordinate is reported as null.
        sent.append({"t": time.time(), "point": [c if math.isfinite(c) else None for c in (x, y, z)]})
    time.sleep(1.0)
    print(json.dumps({"ok": True, "qos": qos, "sent": sent}), flush=True)
    return 0


def stamp_now():
    now = time.time()
    sec = int(now)
    return Header(stamp=Time(sec=sec, nanosec=int((now - sec) * 1e9)), frame_id=FRAME)


NAN, INF = float("nan"), float("inf")
# Task positions (m): NaN, infinite, out of the workspace, out of the joint limits.
BAD_POINTS = [(NAN, 0.0, -0.13), (0.0, INF, -0.13), (0.0, 0.0, -INF), (0.0, 0.0, -0.5), (0.09, 0.0, -0.12),
              (1.0, 1.0, -1.0)]
# Screw angles (rad): NaN, infinite, far beyond the prismatic limit (±50 mm is ±105 rad).
BAD_ANGLES = [[NAN, 0.0, 0.0], [INF, INF, INF], [1000.0, 1000.0, 1000.0], [-1000.0, 0.0, 1000.0],
              [200.0, 200.0, 200.0]]


def flood(count, rate, delay_s, mark):
    """Round robin of bad inputs at `rate` messages/s (0: as fast as the writers take them);
    prints what was sent."""
    dp = participant()
    tasks = DataWriter(dp, Topic(dp, "rt/cpr/task_setpoint", TaskSetpoint), qos=best_effort())
    joints = DataWriter(dp, Topic(dp, "rt/cpr/joint_setpoint", JointSetpoint), qos=best_effort())
    targets = DataWriter(dp, Topic(dp, "rt/cpr/teleop/target", PointStamped), qos=reliable(depth=10))
    time.sleep(delay_s)
    if mark:
        Path(mark).touch()
    start = time.monotonic()
    sent = {"task_setpoint": 0, "joint_setpoint": 0, "teleop_target": 0}
    zero = Vector3(x=0.0, y=0.0, z=0.0)
    for i in range(count):
        if rate > 0:
            ahead = start + i / rate - time.monotonic()
            if ahead > 0:
                time.sleep(ahead)
        kind = i % 3
        if kind == 0:
            x, y, z = BAD_POINTS[(i // 3) % len(BAD_POINTS)]
            tasks.write(TaskSetpoint(header=stamp_now(), position=Point(x=x, y=y, z=z), velocity=zero,
                                     acceleration=zero, seq=i, phase="FLOOD"))
            sent["task_setpoint"] += 1
        elif kind == 1:
            angles = BAD_ANGLES[(i // 3) % len(BAD_ANGLES)]
            joints.write(JointSetpoint(header=stamp_now(), name=["screw_1", "screw_2", "screw_3"],
                                       position=angles, velocity=[0.0] * 3, acceleration=[0.0] * 3))
            sent["joint_setpoint"] += 1
        else:
            x, y, z = BAD_POINTS[(i // 3) % len(BAD_POINTS)]
            targets.write(PointStamped(header=stamp_now(), point=Point(x=x, y=y, z=z)))
            sent["teleop_target"] += 1
    elapsed = time.monotonic() - start
    time.sleep(0.5)
    print(json.dumps({"ok": True, "sent": sent, "elapsed_s": elapsed}), flush=True)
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
    e.add_argument("--delay", type=float, default=0.0)
    e.add_argument("--mark")
    e.add_argument("--qos", choices=sorted(ESTOP_QOS), default="latched")
    e.add_argument("--readers", type=int, default=0)
    t = sub.add_parser("teleop-targets")
    t.add_argument("points", nargs="+")
    t.add_argument("--interval", type=float, default=1.0)
    t.add_argument("--delay", type=float, default=1.5)
    t.add_argument("--qos", choices=["reliable", "best-effort"], default="reliable")
    f = sub.add_parser("flood")
    f.add_argument("--count", type=int, required=True)
    f.add_argument("--rate", type=float, default=0.0)
    f.add_argument("--delay", type=float, default=1.0)
    f.add_argument("--mark")
    args = parser.parse_args()
    if args.command == "flood":
        return flood(args.count, args.rate, args.delay, args.mark)
    if args.command == "joint-interop":
        return joint_interop(args.amplitude, args.timeout)
    if args.command == "teleop-targets":
        points = [tuple(float(c) for c in p.split(",")) for p in args.points]
        if any(len(p) != 3 for p in points):
            parser.error("each point is X,Y,Z (m)")
        return teleop_targets(points, args.interval, args.qos, args.delay)
    return estop(args.value == "true", args.hold, args.delay, args.mark, args.qos, args.readers)


if __name__ == "__main__":
    sys.exit(main())
