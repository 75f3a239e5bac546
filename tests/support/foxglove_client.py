#!/usr/bin/env python3
"""A Foxglove WebSocket protocol v1 client, written from the protocol's specification
(foxglove/ws-protocol, docs/spec.md), not from the server's code.

It connects with the subprotocol `foxglove.websocket.v1`, reads `serverInfo` and the
`advertise` messages until every topic asked for is a channel, subscribes to them, and
decodes the first message of each with the schema its channel advertised (the ros2msg
decoder of mcap-ros2-support, which nobody here wrote). Prints one JSON object.

usage: foxglove_client.py WS_URL SECONDS TOPIC...
exit 3 when a package is missing, 1 when the server does not give what is asked within
SECONDS.
"""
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


def main():
    url, seconds, topics = sys.argv[1], float(sys.argv[2]), sys.argv[3:]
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
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
