#!/usr/bin/env python3
"""Checks the RIHS01 type hashes of cpr-msgs with rosbags, software this project did not write.

    type_hash_check.py MSGS_DIR HASHES [--definitions DIR]

MSGS_DIR is the msgs/ folder (its .msg/.srv/.action texts: std/<pkg>/<kind>/*, and msg/, srv/,
action/ of the package cpr_msgs). HASHES is a file of `type_name RIHS01_...` lines as
`cargo run -p cpr-msgs --example type_hashes` prints them (`-`: standard input). The script
computes the hash of every type those texts define with rosbags' `Typestore.hash_rihs01` and
compares: the same types, the same hashes. With --definitions, DIR holds `<pkg>/<kind>/<Name>.msg`
files with the ros2msg definitions (MCAP schemas) of cpr-msgs's message types; rosbags parses each
(the ros2msg reader of its rosbag2 support) and its hash must be the same too.

Services and actions: rosbags hashes message types only, so the service, event and action types
are registered here as rosidl builds them (rosidl_parser.definition.Service and .Action): a
service has the fields request_message, response_message, event_message; its event message
`Name_Event` has `service_msgs/ServiceEventInfo info`, `Name_Request[<=1] request`,
`Name_Response[<=1] response`; an action has goal, result, feedback, send_goal_service,
get_result_service, feedback_message and the derived Name_SendGoal, Name_GetResult (each a
service) and Name_FeedbackMessage.

One correction is made to rosbags: its .msg parser keeps `char` as FIELD_TYPE_CHAR (13), while
rosidl turns a .msg `char` into IDL `uint8` (rosidl_adapter's MSG_TYPE_TO_IDL), which is what
ROS 2 Jazzy hashes (its service_msgs/msg/ServiceEventInfo, `char[16] client_gid`, is published
as RIHS01_41bcbbe0..., with type id 51 = uint8 array); the script reports which types that
changes.

Needs `pip install rosbags`. Exit codes: 0 all agree, 1 a difference, 2 bad usage, 3 rosbags
missing.
"""

import os
import sys

try:
    from importlib.metadata import version

    from rosbags.interfaces import Nodetype
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
except ImportError as exc:  # pragma: no cover - reported to the Rust test
    print(
        f"type_hash_check.py: missing Python package ({exc}); run: pip install rosbags",
        file=sys.stderr,
    )
    sys.exit(3)

CPR_PACKAGE = "cpr_msgs"


def usage(msg):
    print(f"type_hash_check.py: {msg}", file=sys.stderr)
    print("usage: type_hash_check.py MSGS_DIR HASHES|- [--definitions DIR]", file=sys.stderr)
    sys.exit(2)


def read_interfaces(msgs_dir):
    """{'pkg/kind/Name': text} of every .msg/.srv/.action file under MSGS_DIR."""
    out = {}
    roots = [(os.path.join(msgs_dir, "std"), None), (msgs_dir, CPR_PACKAGE)]
    for root, package in roots:
        pkgs = [package] if package else sorted(os.listdir(root))
        for pkg in pkgs:
            pkg_dir = root if package else os.path.join(root, pkg)
            for kind, ext in (("msg", ".msg"), ("srv", ".srv"), ("action", ".action")):
                kind_dir = os.path.join(pkg_dir, kind)
                if not os.path.isdir(kind_dir):
                    continue
                for name in sorted(os.listdir(kind_dir)):
                    if name.endswith(ext):
                        with open(os.path.join(kind_dir, name), encoding="utf-8") as f:
                            out[f"{pkg}/{kind}/{name[: -len(ext)]}"] = f.read()
    return out


def sections(text):
    """A text split at its `---` lines."""
    parts, cur = [], []
    for line in text.splitlines(keepends=True):
        if line.strip() == "---":
            parts.append("".join(cur))
            cur = []
        else:
            cur.append(line)
    parts.append("".join(cur))
    return parts


def char_as_uint8(desc):
    """A rosbags field description with `char` as `uint8` (see the module docs)."""
    kind, rest = desc
    if kind == Nodetype.BASE:
        return (kind, ("uint8", rest[1])) if rest[0] == "char" else desc
    if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        return (kind, (char_as_uint8(rest[0]), rest[1]))
    return desc


def parse_message(text, type_name, corrected):
    """rosbags' (constants, fields) of a .msg text for `type_name` (any kind). Parsed under the
    name pkg/msg/Name so that bare type names resolve to pkg/msg/..., as rosidl resolves them in
    .srv and .action files too."""
    pkg, _, name = type_name.split("/")
    parsed = get_types_from_msg(text, f"{pkg}/msg/{name}")
    consts, fields = parsed[f"{pkg}/msg/{name}"]
    fixed = [(n, char_as_uint8(d)) for n, d in fields]
    if fixed != fields:
        corrected.append(type_name)
    return consts, fixed


def nested(name):
    return (Nodetype.NAME, name)


def at_most_one(name):
    return (Nodetype.SEQUENCE, ((Nodetype.NAME, name), 1))


def base(typ):
    return (Nodetype.BASE, (typ, 0))


def service(name, request, response, types):
    """Registers the service `name` with its request, response and event messages."""
    types[f"{name}_Request"] = request
    types[f"{name}_Response"] = response
    types[f"{name}_Event"] = (
        [],
        [
            ("info", nested("service_msgs/msg/ServiceEventInfo")),
            ("request", at_most_one(f"{name}_Request")),
            ("response", at_most_one(f"{name}_Response")),
        ],
    )
    types[name] = (
        [],
        [
            ("request_message", nested(f"{name}_Request")),
            ("response_message", nested(f"{name}_Response")),
            ("event_message", nested(f"{name}_Event")),
        ],
    )


def build_types(interfaces, corrected):
    """rosbags type definitions of every type the interface texts define."""
    types = {}
    for interface, text in interfaces.items():
        kind = interface.split("/")[1]
        parts = sections(text)
        want = {"msg": 1, "srv": 2, "action": 3}[kind]
        if len(parts) != want:
            usage(f"{interface}: {len(parts) - 1} `---` lines, want {want - 1}")
        if kind == "msg":
            types[interface] = parse_message(parts[0], interface, corrected)
        elif kind == "srv":
            req = parse_message(parts[0], f"{interface}_Request", corrected)
            resp = parse_message(parts[1], f"{interface}_Response", corrected)
            service(interface, req, resp, types)
        else:
            for part, text_part in zip(("_Goal", "_Result", "_Feedback"), parts):
                types[interface + part] = parse_message(text_part, interface + part, corrected)
            uuid = ("goal_id", nested("unique_identifier_msgs/msg/UUID"))
            service(
                f"{interface}_SendGoal",
                ([], [uuid, ("goal", nested(f"{interface}_Goal"))]),
                ([], [("accepted", base("bool")), ("stamp", nested("builtin_interfaces/msg/Time"))]),
                types,
            )
            service(
                f"{interface}_GetResult",
                ([], [uuid]),
                ([], [("status", base("int8")), ("result", nested(f"{interface}_Result"))]),
                types,
            )
            types[f"{interface}_FeedbackMessage"] = (
                [],
                [uuid, ("feedback", nested(f"{interface}_Feedback"))],
            )
            types[interface] = (
                [],
                [
                    ("goal", nested(f"{interface}_Goal")),
                    ("result", nested(f"{interface}_Result")),
                    ("feedback", nested(f"{interface}_Feedback")),
                    ("send_goal_service", nested(f"{interface}_SendGoal")),
                    ("get_result_service", nested(f"{interface}_GetResult")),
                    ("feedback_message", nested(f"{interface}_FeedbackMessage")),
                ],
            )
    return types


def read_rust_hashes(path):
    text = sys.stdin.read() if path == "-" else open(path, encoding="utf-8").read()
    out = {}
    for line in text.splitlines():
        if not line.strip():
            continue
        parts = line.split()
        if len(parts) != 2 or not parts[1].startswith("RIHS01_"):
            usage(f"HASHES: not a `type_name RIHS01_...` line: {line!r}")
        out[parts[0]] = parts[1]
    return out


def check_definitions(def_dir, rust):
    """Hashes of the ros2msg definitions in def_dir, parsed by rosbags, against `rust`."""
    problems, count = [], 0
    for dirpath, _, files in sorted(os.walk(def_dir)):
        for fname in sorted(files):
            if not fname.endswith(".msg"):
                continue
            rel = os.path.relpath(os.path.join(dirpath, fname), def_dir)
            name = rel[: -len(".msg")].replace(os.sep, "/")
            with open(os.path.join(dirpath, fname), encoding="utf-8") as f:
                text = f.read()
            store = get_typestore(Stores.EMPTY)
            # rosbags files a top-level pkg/srv/Name under pkg/srv/msg/Name: parse it as
            # pkg/msg/Name and give it its name back.
            pkg, kind, short = name.split("/")
            parse_as = f"{pkg}/msg/{short}" if kind == "srv" else name
            try:
                parsed = get_types_from_msg(text, parse_as)
                parsed[name] = parsed.pop(parse_as)
                # The same `char` correction as for the texts.
                parsed = {
                    k: (c, [(n, char_as_uint8(d)) for n, d in fl]) for k, (c, fl) in parsed.items()
                }
                store.register(parsed)
                got = store.hash_rihs01(name)
            except Exception as exc:  # rosbags raises its own error types
                problems.append(f"definition of {name}: rosbags cannot read it: {exc}")
                continue
            count += 1
            if rust.get(name) != got:
                problems.append(f"definition of {name}: rosbags {got}, Rust {rust.get(name)}")
    return count, problems


def main(argv):
    args = list(argv)
    def_dir = None
    if "--definitions" in args:
        i = args.index("--definitions")
        if i + 1 >= len(args):
            usage("--definitions needs a directory")
        def_dir = args[i + 1]
        del args[i : i + 2]
    if len(args) != 2:
        usage("want MSGS_DIR and HASHES")
    msgs_dir, hashes = args
    if not os.path.isdir(os.path.join(msgs_dir, "std")):
        usage(f"{msgs_dir}: no std/ folder, not the msgs/ folder of cpr-msgs")
    corrected = []
    types = build_types(read_interfaces(msgs_dir), corrected)
    store = get_typestore(Stores.EMPTY)
    store.register(types)
    ours = {name: store.hash_rihs01(name) for name in sorted(types)}
    rust = read_rust_hashes(hashes)

    problems = []
    for name in sorted(set(ours) | set(rust)):
        if name not in rust:
            problems.append(f"{name}: rosbags {ours[name]}, not printed by the Rust side")
        elif name not in ours:
            problems.append(f"{name}: Rust {rust[name]}, not defined by the texts")
        elif ours[name] != rust[name]:
            problems.append(f"{name}: rosbags {ours[name]}, Rust {rust[name]}")
    n_defs = 0
    if def_dir is not None:
        n_defs, def_problems = check_definitions(def_dir, rust)
        problems += def_problems
        if n_defs == 0:
            problems.append(f"{def_dir}: no definitions")

    print(
        f"type_hash_check.py: rosbags {version('rosbags')}: {len(ours)} types from the texts"
        + (f", {n_defs} ros2msg definitions" if def_dir is not None else "")
    )
    if corrected:
        print(f"type_hash_check.py: `char` read as uint8 (as rosidl does) in {', '.join(corrected)}")
    if problems:
        for p in problems:
            print(f"type_hash_check.py: {p}", file=sys.stderr)
        return 1
    print("type_hash_check.py: rosbags and cpr-msgs agree on every hash")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
