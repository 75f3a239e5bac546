#!/usr/bin/env python3
"""Checks the type hashes of a rosbag2 MCAP bag with software this project did not write.

    rosbags_check.py BAG_DIR [TOPIC...]

Opens BAG_DIR with rosbags' rosbag2 reader (metadata.yaml, then the MCAP files) and, for every
topic:
- `digest`: the `type_description_hash` of metadata.yaml, as rosbags reads it;
- `computed`: the RIHS01 hash rosbags computes (`Typestore.hash_rihs01`) from the ros2msg
  definition the bag's MCAP schema holds for the type;
- `channel_hashes`: the `topic_type_hash` metadata of the topic's MCAP channels in every file,
  read with the `mcap` package;
- `decoded`: how many of its messages rosbags deserialized;
- for each TOPIC named: `first` and `last`, its first and last message as plain data.

rosbags also reads the types rosidl derives from an action (`pkg/action/Name_FeedbackMessage`),
whose names mcap-ros2-support's parser refuses.

Prints one JSON line {"ok", "topics": [...], "problems": [...]}. `ok` means: every topic has
a RIHS01 digest, equal to `computed` and to every channel's hash, and every message decoded.
Types with a `char` field are left to `computed: null` (rosbags hashes `char` as its own type,
rosidl as uint8; see tests/support/type_hash_check.py).

Needs `pip install rosbags mcap`. Exit codes: 0 ok, 1 a check failed, 2 bad usage, 3 a package
missing.
"""

import json
import re
import sys
from pathlib import Path

try:
    from mcap.reader import make_reader
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
except ImportError as exc:  # pragma: no cover - reported to the Rust test
    print(f"rosbags_check.py: missing Python package ({exc}); run: pip install rosbags mcap",
          file=sys.stderr)
    sys.exit(3)

RIHS01 = re.compile(r"^RIHS01_[0-9a-f]{64}$")


def channel_hashes(bag):
    """{topic: [topic_type_hash of each of its channels, file by file]}."""
    out = {}
    for path in sorted(Path(bag).glob("*.mcap")):
        with open(path, "rb") as f:
            summary = make_reader(f).get_summary()
            for channel in (summary.channels.values() if summary else []):
                out.setdefault(channel.topic, []).append(channel.metadata.get("topic_type_hash"))
    return out


def computed_hash(msgtype, msgdef):
    """rosbags' RIHS01 of `msgtype` from its ros2msg definition; None when it has `char`."""
    if re.search(r"^\s*char(\[|\s)", msgdef, re.MULTILINE):
        return None
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(msgdef, msgtype))
    return store.hash_rihs01(msgtype)


def plain(value):
    """A deserialized message as JSON-able data."""
    if hasattr(value, "__dataclass_fields__"):
        return {k: plain(getattr(value, k)) for k in value.__dataclass_fields__ if not k.startswith("__")}
    if hasattr(value, "tolist"):  # numpy arrays of numbers
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    return value


def main():
    if len(sys.argv) < 2:
        print("usage: rosbags_check.py BAG_DIR [TOPIC...]", file=sys.stderr)
        return 2
    bag, shown = Path(sys.argv[1]), set(sys.argv[2:])
    values = {}
    problems, topics = [], []
    mcap_hashes = channel_hashes(bag)
    store = get_typestore(Stores.EMPTY)
    with Reader(bag) as reader:
        for conn in reader.connections:
            store.register(get_types_from_msg(conn.msgdef.data, conn.msgtype))
        decoded = {}
        for conn, _, raw in reader.messages():
            message = store.deserialize_cdr(raw, conn.msgtype)
            decoded[conn.topic] = decoded.get(conn.topic, 0) + 1
            if conn.topic in shown:
                seen = values.setdefault(conn.topic, {"first": plain(message)})
                seen["last"] = plain(message)
        for conn in reader.connections:
            computed = computed_hash(conn.msgtype, conn.msgdef.data)
            hashes = mcap_hashes.get(conn.topic, [])
            topics.append({"topic": conn.topic, "type": conn.msgtype, "digest": conn.digest,
                           "computed": computed, "channel_hashes": hashes,
                           "count": conn.msgcount, "decoded": decoded.get(conn.topic, 0),
                           **values.get(conn.topic, {})})
            if not RIHS01.match(conn.digest or ""):
                problems.append(f"{conn.topic}: metadata.yaml type_description_hash {conn.digest!r}")
            if computed is not None and computed != conn.digest:
                problems.append(f"{conn.topic}: rosbags computes {computed}, metadata.yaml has "
                                f"{conn.digest}")
            if not hashes or any(h != conn.digest for h in hashes):
                problems.append(f"{conn.topic}: MCAP topic_type_hash {hashes} != {conn.digest}")
            if decoded.get(conn.topic, 0) != conn.msgcount:
                problems.append(f"{conn.topic}: {decoded.get(conn.topic, 0)} of {conn.msgcount} "
                                "messages decoded")
    for topic in sorted(shown - {t["topic"] for t in topics}):
        problems.append(f"{topic}: not in the bag")
    print(json.dumps({"ok": not problems, "topics": topics, "problems": problems}), flush=True)
    return 0 if not problems else 1


if __name__ == "__main__":
    sys.exit(main())
