#!/usr/bin/env python3
"""A Foxglove WebSocket protocol v1 client, written from the protocol's specification
(foxglove/ws-protocol, docs/spec.md), not from the server's code.

It connects with the subprotocol `foxglove.websocket.v1`, reads `serverInfo` and the
`advertise` messages until every topic asked for is a channel, subscribes to them, and
decodes the first message of each with the schema its channel advertised (the ros2msg
decoder of mcap-ros2-support, which nobody here wrote). Prints one JSON object.

usage: foxglove_client.py [--layout FILE] WS_URL SECONDS TOPIC...
With --layout, the topics of a Foxglove layout's panels are subscribed to as well, and each
panel's message path (`/topic.field[index]…`) is resolved in the decoded message: "layout" in
the output maps each path to its value, or to an "error: …" string.
exit 3 when a package is missing, 1 when the server does not give what is asked within
SECONDS.
"""
import re
import json
import struct
import sys
import time

try:
    from websockets.sync.client import connect
    from mcap_ros2._dynamic import generate_dynamic
except ImportError as e:  # pragma: no cover
    print(f"missing package: {e}", file=sys.stderr)
    sys.exit(3)

MESSAGE_DATA = 0x01


def plain(value):
    """A decoded message as JSON-able values."""
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, (bytes, bytearray)):
        return list(value)
    if hasattr(value, "__slots__"):
        return {k: plain(getattr(value, k)) for k in value.__slots__}
    if hasattr(value, "__dict__"):
        return {k: plain(v) for k, v in vars(value).items()}
    return value


def layout_paths(path):
    """The message paths of a layout's Plot, RawMessages and 3D (URDF topic) panels."""
    layout = json.load(open(path))
    paths = []
    for panel in layout["configById"].values():
        paths += [p["value"] for p in panel.get("paths", [])]
        if "topicPath" in panel:
            paths.append(panel["topicPath"])
        for layer in panel.get("layers", {}).values():
            if layer.get("sourceType") == "topic":
                paths.append(layer["topic"] + ".data")
    return paths


def split_path(path):
    """'/cpr/controller_state.position_error[0]' -> ('/cpr/controller_state', ['position_error', 0])"""
    topic, _, rest = path.partition(".")
    steps = []
    for part in filter(None, rest.split(".")):
        m = re.fullmatch(r"(\w+)((?:\[\d+\])*)", part)
        if not m:
            raise ValueError(f"not a message path step: {part}")
        steps.append(m.group(1))
        steps += [int(i) for i in re.findall(r"\[(\d+)\]", m.group(2))]
    return topic, steps


def resolve(message, steps):
    value = message
    for step in steps:
        value = value[step]
    return value


def main():
    args = sys.argv[1:]
    layout = []
    if args[:1] == ["--layout"]:
        layout, args = layout_paths(args[1]), args[2:]
    url, seconds, topics = args[0], float(args[1]), args[2:]
    for path in layout:
        topic, _ = split_path(path)
        if topic not in topics:
            topics.append(topic)
    deadline = time.time() + seconds
    ws = None
    while ws is None:
        try:
            ws = connect(url, subprotocols=["foxglove.websocket.v1"], open_timeout=5,
                         proxy=None, compression=None)
        except OSError:
            if time.time() > deadline:
                raise
            time.sleep(0.2)
    out = {"subprotocol": ws.subprotocol, "server_info": None, "channels": {}, "messages": {}}
    channels = {}
    with ws:
        def receive():
            return ws.recv(timeout=max(0.05, deadline - time.time()))

        while not all(t in {c["topic"] for c in channels.values()} for t in topics):
            if time.time() > deadline:
                print(json.dumps(out))
                return 1
            m = receive()
            if isinstance(m, str):
                j = json.loads(m)
                if j.get("op") == "serverInfo":
                    out["server_info"] = j
                elif j.get("op") == "advertise":
                    for c in j["channels"]:
                        channels[c["id"]] = c
        by_topic = {c["topic"]: c for c in channels.values()}
        out["channels"] = {t: {k: v for k, v in c.items() if k != "schema"} for t, c in by_topic.items()}
        subscriptions = {}
        request = []
        for k, topic in enumerate(topics):
            subscription = 100 + k
            subscriptions[subscription] = by_topic[topic]
            request.append({"id": subscription, "channelId": by_topic[topic]["id"]})
        ws.send(json.dumps({"op": "subscribe", "subscriptions": request}))
        decoders = {}
        while len(out["messages"]) < len(topics):
            if time.time() > deadline:
                print(json.dumps(out))
                return 1
            m = receive()
            if not isinstance(m, bytes) or m[0] != MESSAGE_DATA:
                continue
            subscription, timestamp_ns = struct.unpack_from("<IQ", m, 1)
            channel = subscriptions[subscription]
            topic = channel["topic"]
            if topic in out["messages"]:
                continue
            assert channel["encoding"] == "cdr", channel
            name = channel["schemaName"]
            if name not in decoders:
                decoders[name] = generate_dynamic(name, by_topic[topic]["schema"])[name]
            out["messages"][topic] = {
                "subscription": subscription,
                "timestamp_ns": timestamp_ns,
                "received_at_ns": time.time_ns(),
                "message": plain(decoders[name](m[13:])),
            }
    out["layout"] = {}
    for path in layout:
        topic, steps = split_path(path)
        try:
            out["layout"][path] = resolve(out["messages"][topic]["message"], steps)
        except (KeyError, IndexError, TypeError) as e:
            out["layout"][path] = f"error: {e!r}"
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
