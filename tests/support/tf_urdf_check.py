#!/usr/bin/env python3
"""Checks /robot_description against /tf_static and /tf with software this project did not
write (yourdfpy), as RViz2's RobotModel display would combine them.

    tf_urdf_check.py ROBOT.urdf TRANSFORMS.json

ROBOT.urdf: the text received on /robot_description. TRANSFORMS.json: a list of
geometry_msgs/TransformStamped as JSON (`cpr-probe echo` of one /tf_static and one /tf
message, transforms concatenated).

Checks: yourdfpy loads and validates the URDF, its root is cpr_base; every transform is one
URDF joint's parent -> child and every link but the root has exactly one; the fixed joints'
transforms are the URDF's origins; and the joint values recovered from the moving transforms
(prismatic: the offset along the axis, revolute: the angle about it) given to yourdfpy's
forward kinematics put every link where the transforms, composed from cpr_base, do (1e-9 m,
1e-9 rad), so the transforms contain no motion the URDF's joints cannot make. Prints a JSON
summary.

Needs `pip install yourdfpy==0.0.60`. Exit codes: 0 ok, 1 check failed, 2 bad usage,
3 packages missing.
"""

import json
import math
import sys

try:
    import numpy as np
    import yourdfpy
except ImportError as exc:  # pragma: no cover - reported to the Rust test
    print(
        f"tf_urdf_check.py: missing Python package ({exc}); run: pip install yourdfpy==0.0.60",
        file=sys.stderr,
    )
    sys.exit(3)

TOLERANCE = 1e-9


def fail(msg):
    print(f"tf_urdf_check.py: {msg}", file=sys.stderr)
    sys.exit(1)


def check(condition, msg):
    if not condition:
        fail(msg)


def matrix(t):
    """A TransformStamped as a 4x4 homogeneous matrix."""
    v, q = t["transform"]["translation"], t["transform"]["rotation"]
    x, y, z, w = q["x"], q["y"], q["z"], q["w"]
    check(abs(x * x + y * y + z * z + w * w - 1.0) < 1e-12, f"{t['child_frame_id']}: quaternion not unit")
    m = np.eye(4)
    m[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    m[:3, 3] = [v["x"], v["y"], v["z"]]
    return m


def joint_value(joint, relative):
    """q with origin . motion(q) = relative, for the joint's type and axis."""
    motion = np.linalg.inv(joint.origin) @ relative
    axis = np.asarray(joint.axis, float)
    if joint.type == "prismatic":
        return float(axis @ motion[:3, 3])
    r = motion[:3, :3]
    sine = float(axis @ np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])) / 2.0
    cosine = (float(np.trace(r)) - 1.0) / 2.0
    return math.atan2(sine, cosine)


def main(argv):
    if len(argv) != 3:
        print("usage: tf_urdf_check.py ROBOT.urdf TRANSFORMS.json", file=sys.stderr)
        return 2
    try:
        with open(argv[2], encoding="utf-8") as f:
            transforms = json.load(f)
    except (OSError, ValueError) as exc:
        print(f"tf_urdf_check.py: {argv[2]}: {exc}", file=sys.stderr)
        return 2
    try:
        robot = yourdfpy.URDF.load(argv[1], build_scene_graph=True, load_meshes=False)
    except Exception as exc:  # yourdfpy raises several types for a bad file
        fail(f"yourdfpy cannot load {argv[1]}: {exc}")
    check(robot.validate(), f"yourdfpy validation failed: {robot.errors}")
    check(robot.base_link == "cpr_base", f"root link is {robot.base_link}, not cpr_base")

    by_child = {}
    for t in transforms:
        child = t["child_frame_id"]
        check(child not in by_child, f"two transforms for {child}")
        by_child[child] = t
    links = set(robot.link_map) - {"cpr_base"}
    check(set(by_child) == links, f"frames {sorted(set(by_child) ^ links)}: no transform or no link")
    joint_of = {j.child: j for j in robot.joint_map.values()}
    values = {}
    for child, t in by_child.items():
        joint = joint_of[child]
        parent = t["header"]["frame_id"]
        check(parent == joint.parent, f"{child}: transform from {parent}, URDF parent {joint.parent}")
        relative = matrix(t)
        if joint.type == "fixed":
            err = float(np.max(np.abs(relative - joint.origin)))
            check(err <= TOLERANCE, f"{child}: /tf_static differs from the URDF origin by {err:.3e}")
        else:
            values[joint.name] = joint_value(joint, relative)
    robot.update_cfg(values)

    worst = 0.0
    for child in by_child:
        composed, frame = np.eye(4), child
        while frame != "cpr_base":
            composed = matrix(by_child[frame]) @ composed
            frame = by_child[frame]["header"]["frame_id"]
        fk = robot.get_transform(frame_to=child, frame_from="cpr_base")
        err = float(np.max(np.abs(fk - composed)))
        check(err <= TOLERANCE, f"{child}: yourdfpy's FK differs from the composed transforms by {err:.3e}")
        worst = max(worst, err)
    print(json.dumps({
        "yourdfpy": getattr(yourdfpy, "__version__", "unknown"),
        "links": len(robot.link_map),
        "joints": len(robot.joint_map),
        "transforms": len(by_child),
        "joint_values": values,
        "max_error": worst,
    }))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
