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
    cyclone_peer.py params NODE [--describe NAME ...] [--get NAME ...] [--types NAME ...]
                            [--list] [--set NAME=JSON ...]
                                                   # rcl_interfaces DescribeParameters,
                                                   # GetParameters, GetParameterTypes,
                                                   # ListParameters and SetParameters of NODE
                                                   # (/ns/name), called over
                                                   # rq/<NODE>/<service>Request and
                                                   # rr/<NODE>/<service>Reply; with --set also
                                                   # the node's /parameter_events
    cyclone_peer.py rosout [--duration S] [--node LOGGER]
                                                   # join /rosout with rcl's QoS, print what
                                                   # arrives in S s and the QoS of its writers
    cyclone_peer.py compress [--mode M] [--rate R] [--depth D] [--duration S] [--count N]
                             [--cancel-after S] [--timeout S]
                                                   # one goal of the action /cpr/compress
                                                   # (cpr_msgs/action/Compress) by the rcl
                                                   # action protocol: send_goal, get_result
                                                   # at once (answered when the goal ends),
                                                   # feedback and status read meanwhile, and
                                                   # cancel_goal S s after acceptance
    cyclone_peer.py sim-time [--duration S]     # read /clock (rclcpp's ClockQoS) and
                                                   # /cpr/joint_states for S s: the rate of
                                                   # /clock per wall second, and each joint
                                                   # state's stamp against the /clock of then
    cyclone_peer.py lifecycle NODE [--transition ID ...] [--get] [--available] [--graph]
                                                   # lifecycle_msgs ChangeState (each ID in turn),
                                                   # GetState, GetAvailableTransitions and
                                                   # GetTransitionGraph of NODE (/ns/name), with
                                                   # the TransitionEvents seen on
                                                   # NODE/transition_event meanwhile
    cyclone_peer.py endpoints TOPIC [--timeout S]  # readers and writers of a DDS topic (e.g.
                                                   # rt/cpr/joint_states) from the DCPSPublication
                                                   # and DCPSSubscription builtin topics, with
                                                   # type name, user data and QoS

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

from dataclasses import dataclass  # noqa: E402

import cyclonedds.idl.annotations as annotate  # noqa: E402
from cyclonedds.builtin import (  # noqa: E402
    BuiltinDataReader, BuiltinTopicDcpsPublication, BuiltinTopicDcpsSubscription)
from cyclonedds.core import Qos, Policy  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.idl import IdlStruct  # noqa: E402
from cyclonedds.idl.types import float64, int8, int64, sequence, uint8, uint32, uint64  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader, InvalidSample  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from cyclonedds.util import duration  # noqa: E402

from make_fixtures import (  # noqa: E402
    Bool, Clock, Compress_FeedbackMessage, Compress_Goal, Compress_SendGoal_Request, CprStatus, GoalInfo,
    GoalStatusArray, Header, JointSetpoint, JointState, Log, Point, PointStamped, TaskSetpoint, Time,
    TransitionEvent, UUID, Vector3)
from make_fixtures import State as LifecycleState  # noqa: E402
from make_fixtures import Transition as LifecycleTransition  # noqa: E402

POINT = dict(x=0.0125, y=-0.025, z=-0.11875)
FRAME = "cpr_base"


def participant():
    return DomainParticipant(int(os.environ.get("ROS_DOMAIN_ID", "0")))


def taken(reader, most):
    """The samples `reader` takes, without the data-less ones Cyclone hands over when a
    writer leaves (disposed or unregistered instances)."""
    return [m for m in reader.take(N=most) if not isinstance(m, InvalidSample)]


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
        for msg in taken(js_reader, 10):
            bad = check_joint_state(msg, amplitude)
            problems += bad
            if not bad:
                seen["joint_state"] = {"name": list(msg.name), "position": list(msg.position)}
        for msg in taken(status_reader, 10):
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


# ---------------------------------------------------------------- rcl_interfaces (parameters)
# The layouts of rcl_interfaces/msg/{ParameterValue,Parameter,SetParametersResult,
# FloatingPointRange,IntegerRange,ParameterDescriptor} and srv/{DescribeParameters,
# SetParameters} of ROS 2 Jazzy, under their DDS type names.

@dataclass
@annotate.final
class ParameterValue(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterValue_"):
    type: uint8
    bool_value: bool
    integer_value: int64
    double_value: float64
    string_value: str
    byte_array_value: sequence[uint8]
    bool_array_value: sequence[bool]
    integer_array_value: sequence[int64]
    double_array_value: sequence[float64]
    string_array_value: sequence[str]


@dataclass
@annotate.final
class Parameter(IdlStruct, typename="rcl_interfaces::msg::dds_::Parameter_"):
    name: str
    value: ParameterValue


@dataclass
@annotate.final
class SetParametersResult(IdlStruct, typename="rcl_interfaces::msg::dds_::SetParametersResult_"):
    successful: bool
    reason: str


@dataclass
@annotate.final
class FloatingPointRange(IdlStruct, typename="rcl_interfaces::msg::dds_::FloatingPointRange_"):
    from_value: float64
    to_value: float64
    step: float64


@dataclass
@annotate.final
class IntegerRange(IdlStruct, typename="rcl_interfaces::msg::dds_::IntegerRange_"):
    from_value: int64
    to_value: int64
    step: uint64


@dataclass
@annotate.final
class ParameterDescriptor(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterDescriptor_"):
    name: str
    type: uint8
    description: str
    additional_constraints: str
    read_only: bool
    dynamic_typing: bool
    floating_point_range: sequence[FloatingPointRange, 1]
    integer_range: sequence[IntegerRange, 1]


@dataclass
@annotate.final
class DescribeParameters_Request(IdlStruct, typename="rcl_interfaces::srv::dds_::DescribeParameters_Request_"):
    names: sequence[str]


@dataclass
@annotate.final
class DescribeParameters_Response(IdlStruct,
                                  typename="rcl_interfaces::srv::dds_::DescribeParameters_Response_"):
    descriptors: sequence[ParameterDescriptor]


@dataclass
@annotate.final
class GetParameters_Request(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameters_Request_"):
    names: sequence[str]


@dataclass
@annotate.final
class GetParameters_Response(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameters_Response_"):
    values: sequence[ParameterValue]


@dataclass
@annotate.final
class GetParameterTypes_Request(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameterTypes_Request_"):
    names: sequence[str]


@dataclass
@annotate.final
class GetParameterTypes_Response(IdlStruct,
                                 typename="rcl_interfaces::srv::dds_::GetParameterTypes_Response_"):
    types: sequence[uint8]


@dataclass
@annotate.final
class ListParameters_Request(IdlStruct, typename="rcl_interfaces::srv::dds_::ListParameters_Request_"):
    prefixes: sequence[str]
    depth: uint64


@dataclass
@annotate.final
class ListParametersResult(IdlStruct, typename="rcl_interfaces::msg::dds_::ListParametersResult_"):
    names: sequence[str]
    prefixes: sequence[str]


@dataclass
@annotate.final
class ListParameters_Response(IdlStruct, typename="rcl_interfaces::srv::dds_::ListParameters_Response_"):
    result: ListParametersResult


@dataclass
@annotate.final
class ParameterEvent(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterEvent_"):
    stamp: Time
    node: str
    new_parameters: sequence[Parameter]
    changed_parameters: sequence[Parameter]
    deleted_parameters: sequence[Parameter]


@dataclass
@annotate.final
class SetParameters_Request(IdlStruct, typename="rcl_interfaces::srv::dds_::SetParameters_Request_"):
    parameters: sequence[Parameter]


@dataclass
@annotate.final
class SetParameters_Response(IdlStruct, typename="rcl_interfaces::srv::dds_::SetParameters_Response_"):
    results: sequence[SetParametersResult]


def parameter_value(value):
    """A JSON value as rcl_interfaces/msg/ParameterValue (bool 1, integer 2, double 3, string 4)."""
    fields = dict(type=0, bool_value=False, integer_value=0, double_value=0.0, string_value="",
                  byte_array_value=[], bool_array_value=[], integer_array_value=[],
                  double_array_value=[], string_array_value=[])
    if isinstance(value, bool):
        fields.update(type=1, bool_value=value)
    elif isinstance(value, int):
        fields.update(type=2, integer_value=value)
    elif isinstance(value, float):
        fields.update(type=3, double_value=value)
    elif isinstance(value, str):
        fields.update(type=4, string_value=value)
    else:
        raise ValueError(f"unsupported parameter value {value!r}")
    return ParameterValue(**fields)


class ServiceCall:
    """A client of `service` (/ns/node/name) as ROS 2 maps services onto DDS: requests on
    rq<service>Request, replies on rr<service>Reply (reliable, volatile, keep last 10, rmw's
    services profile). A request carries no header in its payload: rmw_fastrtps, Jazzy's
    default, sends the request id as the RTPS related-sample-identity inline QoS instead, which
    this binding cannot write; the server then takes the request's own sample identity (writer
    GUID and sequence number), as RPC over DDS's enhanced mapping defines it."""

    def __init__(self, dp, service, request_type, response_type):
        qos = reliable(depth=10)
        self.writer = DataWriter(dp, Topic(dp, f"rq{service}Request", request_type), qos=qos)
        self.reader = DataReader(dp, Topic(dp, f"rr{service}Reply", response_type), qos=qos)

    def matched(self):
        return (self.writer.get_publication_matched_status().current_count >= 1
                and self.reader.get_subscription_matched_status().current_count >= 1)

    def wait_matched(self, deadline):
        while time.monotonic() < deadline:
            if self.matched():
                # Discovery is symmetric but not simultaneous: give the server's reader a moment.
                time.sleep(0.2)
                return True
            time.sleep(0.01)
        return False

    def send(self, request):
        self.writer.write(request)

    def reply(self):
        for reply in taken(self.reader, 1):
            return reply
        return None


def call_service(dp, service, request_type, response_type, request, timeout_s):
    """One call of `service` ([`ServiceCall`]). Returns the reply or None on a timeout."""
    deadline = time.monotonic() + timeout_s
    call = ServiceCall(dp, service, request_type, response_type)
    if not call.wait_matched(deadline):
        return None
    call.send(request)
    while time.monotonic() < deadline:
        reply = call.reply()
        if reply is not None:
            return reply
        time.sleep(0.01)
    return None


def descriptor_json(d):
    return {
        "name": d.name, "type": d.type, "description": d.description,
        "additional_constraints": d.additional_constraints, "read_only": d.read_only,
        "dynamic_typing": d.dynamic_typing,
        "floating_point_range": [{"from_value": r.from_value, "to_value": r.to_value, "step": r.step}
                                 for r in d.floating_point_range],
        "integer_range": [{"from_value": r.from_value, "to_value": r.to_value, "step": r.step}
                          for r in d.integer_range],
    }


def value_json(v):
    """A ParameterValue as {"type": id, "value": the field of that type}."""
    field = {1: "bool_value", 2: "integer_value", 3: "double_value", 4: "string_value",
             5: "byte_array_value", 6: "bool_array_value", 7: "integer_array_value",
             8: "double_array_value", 9: "string_array_value"}.get(v.type)
    value = getattr(v, field) if field else None
    return {"type": v.type, "value": list(value) if isinstance(value, (list, tuple)) else value}


def params(node, describe, get, types, list_all, assignments, timeout_s):
    dp = participant()
    out = {"ok": True}

    def ask(service, request_type, response_type, request, key, convert):
        reply = call_service(dp, f"{node}/{service}", request_type, response_type, request, timeout_s)
        if reply is None:
            out["ok"] = False
        else:
            out[key] = convert(reply)

    if describe:
        ask("describe_parameters", DescribeParameters_Request, DescribeParameters_Response,
            DescribeParameters_Request(names=describe), "describe",
            lambda r: [descriptor_json(d) for d in r.descriptors])
    if get:
        ask("get_parameters", GetParameters_Request, GetParameters_Response,
            GetParameters_Request(names=get), "get", lambda r: [value_json(v) for v in r.values])
    if types:
        ask("get_parameter_types", GetParameterTypes_Request, GetParameterTypes_Response,
            GetParameterTypes_Request(names=types), "types", lambda r: list(r.types))
    if list_all:
        ask("list_parameters", ListParameters_Request, ListParameters_Response,
            ListParameters_Request(prefixes=[], depth=0), "list",
            lambda r: {"names": list(r.result.names), "prefixes": list(r.result.prefixes)})
    if assignments:
        # rclcpp's parameter service publishes each accepted change on /parameter_events.
        events = DataReader(dp, Topic(dp, "rt/parameter_events", ParameterEvent), qos=reliable(depth=100))
        request = SetParameters_Request(parameters=[Parameter(name=n, value=parameter_value(v))
                                                    for n, v in assignments])
        reply = call_service(dp, f"{node}/set_parameters", SetParameters_Request,
                             SetParameters_Response, request, timeout_s)
        if reply is None:
            out["ok"] = False
        else:
            out["set"] = [{"successful": r.successful, "reason": r.reason} for r in reply.results]
        out["events"] = []
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            for e in taken(events, 10):
                if e.node == node:
                    out["events"].append({"changed": {p.name: value_json(p.value) for p in e.changed_parameters},
                                          "new": len(e.new_parameters), "deleted": len(e.deleted_parameters)})
            time.sleep(0.02)
    print(json.dumps(out), flush=True)
    return 0 if out["ok"] else 1


@dataclass
@annotate.final
class TransitionDescription(IdlStruct, typename="lifecycle_msgs::msg::dds_::TransitionDescription_"):
    transition: LifecycleTransition
    start_state: LifecycleState
    goal_state: LifecycleState


@dataclass
@annotate.final
class ChangeState_Request(IdlStruct, typename="lifecycle_msgs::srv::dds_::ChangeState_Request_"):
    transition: LifecycleTransition


@dataclass
@annotate.final
class ChangeState_Response(IdlStruct, typename="lifecycle_msgs::srv::dds_::ChangeState_Response_"):
    success: bool


@dataclass
@annotate.final
class GetState_Request(IdlStruct, typename="lifecycle_msgs::srv::dds_::GetState_Request_"):
    structure_needs_at_least_one_member: uint8


@dataclass
@annotate.final
class GetState_Response(IdlStruct, typename="lifecycle_msgs::srv::dds_::GetState_Response_"):
    current_state: LifecycleState


@dataclass
@annotate.final
class GetAvailableTransitions_Request(IdlStruct,
                                      typename="lifecycle_msgs::srv::dds_::GetAvailableTransitions_Request_"):
    structure_needs_at_least_one_member: uint8


@dataclass
@annotate.final
class GetAvailableTransitions_Response(IdlStruct,
                                       typename="lifecycle_msgs::srv::dds_::GetAvailableTransitions_Response_"):
    available_transitions: sequence[TransitionDescription]


def lifecycle_json(x):
    return [x.id, x.label]


def lifecycle(node, transitions, get, available, graph, timeout_s):
    """Calls NODE's lifecycle services as rclcpp_lifecycle serves them, one ChangeState per
    transition id in order, and collects NODE/transition_event (reliable, volatile, keep last
    10: rcl_lifecycle's publisher) from before the first call to 0.5 s after the last."""
    dp = participant()
    out = {"ok": True, "results": [], "events": []}
    events = DataReader(dp, Topic(dp, f"rt{node}/transition_event", TransitionEvent),
                        qos=reliable(depth=100))
    deadline = time.monotonic() + timeout_s
    while events.get_subscription_matched_status().current_count < 1:
        if time.monotonic() > deadline:
            out["ok"] = False
            out["error"] = "no transition_event writer matched"
            break
        time.sleep(0.01)

    def drain():
        for e in taken(events, 100):
            out["events"].append({"transition": lifecycle_json(e.transition),
                                  "start": lifecycle_json(e.start_state),
                                  "goal": lifecycle_json(e.goal_state),
                                  "timestamp": e.timestamp})

    for tid in transitions:
        reply = call_service(dp, f"{node}/change_state", ChangeState_Request, ChangeState_Response,
                             ChangeState_Request(transition=LifecycleTransition(id=tid, label="")),
                             timeout_s)
        out["results"].append({"id": tid, "success": None if reply is None else reply.success})
        if reply is None:
            out["ok"] = False
        drain()
    if get:
        reply = call_service(dp, f"{node}/get_state", GetState_Request, GetState_Response,
                             GetState_Request(structure_needs_at_least_one_member=0), timeout_s)
        if reply is None:
            out["ok"] = False
        else:
            out["state"] = lifecycle_json(reply.current_state)
    for wanted, service in [(available, "get_available_transitions"), (graph, "get_transition_graph")]:
        if not wanted:
            continue
        reply = call_service(dp, f"{node}/{service}", GetAvailableTransitions_Request,
                             GetAvailableTransitions_Response,
                             GetAvailableTransitions_Request(structure_needs_at_least_one_member=0),
                             timeout_s)
        if reply is None:
            out["ok"] = False
        else:
            out[service] = [{"transition": lifecycle_json(d.transition), "start": lifecycle_json(d.start_state),
                             "goal": lifecycle_json(d.goal_state)} for d in reply.available_transitions]
    if transitions:
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            drain()
            time.sleep(0.02)
    print(json.dumps(out), flush=True)
    return 0 if out["ok"] else 1


def rosout_qos():
    """rcl's rcl_qos_profile_rosout_default (Jazzy): reliable, transient local, keep last 1000,
    lifespan 10 s."""
    return Qos(Policy.Reliability.Reliable(duration(milliseconds=100)), Policy.History.KeepLast(1000),
               Policy.Durability.TransientLocal, Policy.Lifespan(duration(seconds=10)))


def endpoint_json(sample):
    qos = sample.qos.asdict()
    user_data = b""
    try:
        user_data = sample.qos[Policy.Userdata].data
    except (KeyError, ValueError, AttributeError):
        pass
    qos.pop("Userdata", None)
    return {"topic": sample.topic_name, "type_name": sample.type_name,
            "participant": str(sample.participant_key), "key": str(sample.key),
            "user_data": user_data.decode("utf-8", "replace"), "qos": qos}


def builtin_endpoints(dp, topic, timeout_s, want_writers=1):
    """Writers and readers of `topic` that discovery reported within `timeout_s` (waits until
    at least `want_writers` writers are known)."""
    pubs = BuiltinDataReader(dp, BuiltinTopicDcpsPublication)
    subs = BuiltinDataReader(dp, BuiltinTopicDcpsSubscription)
    writers, readers = {}, {}
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for s in taken(pubs, 100):
            if s.topic_name == topic:
                writers[str(s.key)] = endpoint_json(s)
        for s in taken(subs, 100):
            if s.topic_name == topic:
                readers[str(s.key)] = endpoint_json(s)
        if len(writers) >= want_writers:
            # Readers of the same participant are announced together; one more round.
            time.sleep(0.3)
            for s in taken(subs, 100):
                if s.topic_name == topic:
                    readers[str(s.key)] = endpoint_json(s)
            break
        time.sleep(0.05)
    return list(writers.values()), list(readers.values())


def rosout(duration_s, logger_name):
    dp = participant()
    joined_at = time.time()
    reader = DataReader(dp, Topic(dp, "rt/rosout", Log), qos=rosout_qos())
    records = []
    end = time.monotonic() + duration_s
    while time.monotonic() < end:
        for m in taken(reader, 100):
            if logger_name and m.name != logger_name:
                continue
            records.append({"name": m.name, "level": m.level, "msg": m.msg, "file": m.file,
                            "function": m.function, "line": m.line,
                            "stamp": m.stamp.sec + m.stamp.nanosec * 1e-9})
        time.sleep(0.02)
    writers, _ = builtin_endpoints(dp, "rt/rosout", 2.0)
    print(json.dumps({"ok": bool(records), "joined_at": joined_at, "records": records,
                      "writers": writers}), flush=True)
    return 0 if records else 1


def endpoints(topic, timeout_s):
    dp = participant()
    writers, readers = builtin_endpoints(dp, topic, timeout_s)
    print(json.dumps({"ok": bool(writers), "writers": writers, "readers": readers}), flush=True)
    return 0 if writers else 1


# ---------------------------------------------------------------- the Compress action
# cpr_msgs/action/Compress's service parts and action_msgs/srv/CancelGoal, under their DDS
# type names (the goal, feedback and status types are the fixtures').

@dataclass
@annotate.final
class Compress_SendGoal_Response(
        IdlStruct, typename="cpr_msgs::action::dds_::Compress_SendGoal_Response_"):
    accepted: bool
    stamp: Time


@dataclass
@annotate.final
class Compress_GetResult_Request(
        IdlStruct, typename="cpr_msgs::action::dds_::Compress_GetResult_Request_"):
    goal_id: UUID


@dataclass
@annotate.final
class Compress_Result(IdlStruct, typename="cpr_msgs::action::dds_::Compress_Result_"):
    success: bool
    reason: str
    compressions_done: uint32
    duration_s: float64
    mean_rate_per_min: float64
    mean_depth_m: float64


@dataclass
@annotate.final
class Compress_GetResult_Response(
        IdlStruct, typename="cpr_msgs::action::dds_::Compress_GetResult_Response_"):
    status: int8
    result: Compress_Result


@dataclass
@annotate.final
class CancelGoal_Request(IdlStruct, typename="action_msgs::srv::dds_::CancelGoal_Request_"):
    goal_info: GoalInfo


@dataclass
@annotate.final
class CancelGoal_Response(IdlStruct, typename="action_msgs::srv::dds_::CancelGoal_Response_"):
    return_code: int8
    goals_canceling: sequence[GoalInfo]


def compress(goal, cancel_after_s, timeout_s, action="/cpr/compress"):
    """One goal through the rcl action protocol; prints what the server said, as JSON."""
    dp = participant()
    deadline = time.monotonic() + timeout_s
    prefix = f"{action}/_action/"
    send_goal = ServiceCall(dp, prefix + "send_goal", Compress_SendGoal_Request,
                            Compress_SendGoal_Response)
    get_result = ServiceCall(dp, prefix + "get_result", Compress_GetResult_Request,
                             Compress_GetResult_Response)
    cancel = ServiceCall(dp, prefix + "cancel_goal", CancelGoal_Request, CancelGoal_Response)
    feedback = DataReader(dp, Topic(dp, f"rt{prefix}feedback", Compress_FeedbackMessage),
                          qos=reliable(depth=10))
    status = DataReader(dp, Topic(dp, f"rt{prefix}status", GoalStatusArray),
                        qos=reliable(transient_local=True, depth=1))
    out = {"accepted": None, "feedback": 0, "feedback_max_done": 0, "phases": [],
           "statuses": [], "cancel": None, "result": None}
    if not all(c.wait_matched(deadline) for c in (send_goal, get_result, cancel)):
        out["error"] = "the action's services did not match"
        print(json.dumps(out), flush=True)
        return 1
    goal_id = UUID(uuid=list(os.urandom(16)))

    def take_statuses():
        """Our goal's statuses from the status lists that arrived, each change once."""
        for array in taken(status, 10):
            for s in array.status_list:
                if list(s.goal_info.goal_id.uuid) == list(goal_id.uuid) and (
                        not out["statuses"] or out["statuses"][-1] != s.status):
                    out["statuses"].append(s.status)

    send_goal.send(Compress_SendGoal_Request(goal_id=goal_id, goal=goal))
    response = None
    while response is None and time.monotonic() < deadline:
        response = send_goal.reply()
        time.sleep(0.01)
    if response is None:
        out["error"] = "no send_goal response"
        print(json.dumps(out), flush=True)
        return 1
    out["accepted"] = bool(response.accepted)
    accepted_at = time.monotonic()
    if response.accepted:
        get_result.send(Compress_GetResult_Request(goal_id=goal_id))
    while response.accepted and time.monotonic() < deadline:
        for m in taken(feedback, 100):
            if list(m.goal_id.uuid) != list(goal_id.uuid):
                continue
            out["feedback"] += 1
            out["feedback_max_done"] = max(out["feedback_max_done"],
                                           m.feedback.compressions_done)
            if not out["phases"] or out["phases"][-1] != m.feedback.phase:
                out["phases"].append(m.feedback.phase)
        take_statuses()
        if (cancel_after_s is not None and out["cancel"] is None
                and time.monotonic() - accepted_at >= cancel_after_s):
            cancel.send(CancelGoal_Request(goal_info=GoalInfo(goal_id=goal_id,
                                                              stamp=Time(sec=0, nanosec=0))))
            out["cancel"] = {}
        if out["cancel"] == {}:
            reply = cancel.reply()
            if reply is not None:
                out["cancel"] = {"return_code": reply.return_code,
                                 "goals_canceling": len(reply.goals_canceling)}
        result = get_result.reply()
        if result is not None:
            r = result.result
            out["result"] = {
                "status": result.status, "success": r.success, "reason": r.reason,
                "compressions_done": r.compressions_done, "duration_s": r.duration_s,
                "mean_rate_per_min": r.mean_rate_per_min, "mean_depth_m": r.mean_depth_m}
            break
        time.sleep(0.01)
    # The terminal status, as the latched list says it after the result.
    end = time.monotonic() + 1.0
    while response.accepted and time.monotonic() < end:
        take_statuses()
        time.sleep(0.05)
    print(json.dumps(out), flush=True)
    return 0 if (out["result"] is not None or not out["accepted"]) else 1


def sim_time(duration_s):
    """What a node with use_sim_time sees: /clock's rate against the wall clock, and the
    joint states' stamps against /clock (lag = the /clock last received - the stamp)."""
    dp = participant()
    clocks = DataReader(dp, Topic(dp, "rt/clock", Clock), qos=best_effort(1))
    states = DataReader(dp, Topic(dp, "rt/cpr/joint_states", JointState), qos=best_effort(10))
    seconds = lambda t: t.sec + t.nanosec * 1e-9  # noqa: E731
    first = last = None
    count = 0
    lags = []
    end = time.monotonic() + duration_s
    while time.monotonic() < end:
        for c in taken(clocks, 100):
            now = (time.monotonic(), seconds(c.clock))
            first = first or now
            last = now
            count += 1
        for m in taken(states, 100):
            if last is not None:
                lags.append(last[1] - seconds(m.header.stamp))
        time.sleep(0.0005)
    rate = None
    if first and last and last[0] > first[0]:
        rate = (last[1] - first[1]) / (last[0] - first[0])
    lags.sort()
    out = {"clock_messages": count, "clock_rate": rate, "joint_states": len(lags),
           "first_clock_s": first[1] if first else None,
           "last_clock_s": last[1] if last else None,
           "lag_s": {"min": lags[0], "median": lags[len(lags) // 2], "max": lags[-1]}
           if lags else None}
    print(json.dumps(out), flush=True)
    # A pure observer: nobody needs its leave announced, and Cyclone's teardown of a
    # participant that is still receiving (/clock, 1 kHz joint states) can take seconds, or
    # stall, on a loaded machine after the answer is out.
    sys.stderr.flush()
    os._exit(0)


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
    p = sub.add_parser("params")
    p.add_argument("node")
    p.add_argument("--describe", nargs="+", default=[])
    p.add_argument("--get", nargs="+", default=[])
    p.add_argument("--types", nargs="+", default=[])
    p.add_argument("--list", action="store_true")
    p.add_argument("--set", nargs="+", default=[], metavar="NAME=JSON")
    p.add_argument("--timeout", type=float, default=10.0)
    r = sub.add_parser("rosout")
    r.add_argument("--duration", type=float, default=3.0)
    r.add_argument("--node", default="")
    c = sub.add_parser("compress")
    c.add_argument("--mode", default="continuous")
    c.add_argument("--rate", type=float, default=0.0)
    c.add_argument("--depth", type=float, default=0.0)
    c.add_argument("--duration", type=float, default=0.0)
    c.add_argument("--count", type=int, default=0)
    c.add_argument("--cancel-after", type=float)
    c.add_argument("--timeout", type=float, default=30.0)
    st = sub.add_parser("sim-time")
    st.add_argument("--duration", type=float, default=3.0)
    lc = sub.add_parser("lifecycle")
    lc.add_argument("node")
    lc.add_argument("--transition", nargs="+", type=int, default=[])
    lc.add_argument("--get", action="store_true")
    lc.add_argument("--available", action="store_true")
    lc.add_argument("--graph", action="store_true")
    lc.add_argument("--timeout", type=float, default=10.0)
    n = sub.add_parser("endpoints")
    n.add_argument("topic")
    n.add_argument("--timeout", type=float, default=10.0)
    args = parser.parse_args()
    if args.command == "params":
        assignments = []
        for a in args.set:
            name, sep, text = a.partition("=")
            try:
                value = json.loads(text)
            except json.JSONDecodeError:
                value = None
            if not sep or not name or value is None:
                parser.error(f"--set wants NAME=JSON (e.g. rate_hz=20.0), got {a!r}")
            assignments.append((name, value))
        return params(args.node, args.describe, args.get, args.types, args.list, assignments,
                      args.timeout)
    if args.command == "rosout":
        return rosout(args.duration, args.node)
    if args.command == "compress":
        goal = Compress_Goal(mode=args.mode, rate_per_min=args.rate, depth_m=args.depth,
                             duration_s=args.duration, compressions=args.count)
        return compress(goal, args.cancel_after, args.timeout)
    if args.command == "sim-time":
        return sim_time(args.duration)
    if args.command == "lifecycle":
        if any(not 0 <= t <= 255 for t in args.transition):
            parser.error("a transition id is 0..255 (lifecycle_msgs/msg/Transition)")
        return lifecycle(args.node, args.transition, args.get, args.available, args.graph, args.timeout)
    if args.command == "endpoints":
        return endpoints(args.topic, args.timeout)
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
