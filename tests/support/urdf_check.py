#!/usr/bin/env python3
"""Checks a URDF of cpr-description with software this project did not write (yourdfpy).

    urdf_check.py ROBOT.urdf CASES.json

ROBOT.urdf: `cpr-description urdf [--params FILE]`. CASES.json: `cargo run -p cpr-description
--example urdf_cases -- [--params FILE]` (the same FILE): the parameters, and per configuration
the joint values and link poses cpr-description computes and the model's points (platform
centre p, nut U joints C_i, platform U joints B_i), all in cpr_base.

Checks: yourdfpy parses and validates the file; the links, joints, types, parents, children,
axes and limits are those of the 3-PUU description (nodes/cpr-description/README.md); masses
are Table II's; and yourdfpy's own forward kinematics, given our joint values, puts every link
where our transforms do, the platform at p, each leg's origin at C_i and its far end at B_i
(1e-9 m, 1e-9 rad). Prints a JSON summary.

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
        f"urdf_check.py: missing Python package ({exc}); run: pip install yourdfpy==0.0.60",
        file=sys.stderr,
    )
    sys.exit(3)

TOLERANCE = 1e-9

# The tree of nodes/cpr-description/README.md: joint -> (type, parent, child).
EXPECTED_JOINTS = {"platform_x": ("prismatic", "cpr_base", "platform_slide_x"),
                   "platform_y": ("prismatic", "platform_slide_x", "platform_slide_y"),
                   "platform_z": ("prismatic", "platform_slide_y", "platform")}
for _i in (1, 2, 3):
    EXPECTED_JOINTS.update({
        f"rail_{_i}_mount": ("fixed", "cpr_base", f"rail_{_i}"),
        f"nut_{_i}_displacement": ("prismatic", f"rail_{_i}", f"nut_{_i}"),
        f"leg_{_i}_u1": ("revolute", f"nut_{_i}", f"leg_{_i}_cross"),
        f"leg_{_i}_u2": ("revolute", f"leg_{_i}_cross", f"leg_{_i}"),
    })
EXPECTED_LINKS = {"cpr_base"} | {child for (_, _, child) in EXPECTED_JOINTS.values()}
# Links without mass: the base (fixed to the world), the rails (no mass in Table II) and the
# intermediate links of the U joints and the platform slides.
MASSLESS = {"cpr_base", "platform_slide_x", "platform_slide_y"} | {
    name for i in (1, 2, 3) for name in (f"rail_{i}", f"leg_{i}_cross")}


def fail(msg):
    print(f"urdf_check.py: {msg}", file=sys.stderr)
    sys.exit(1)


def check(condition, msg):
    if not condition:
        fail(msg)


def close(a, b, tol, what):
    err = float(np.max(np.abs(np.asarray(a, float) - np.asarray(b, float))))
    check(err <= tol, f"{what}: {np.asarray(a).tolist()} vs {np.asarray(b).tolist()} "
                      f"(error {err:.3e} > {tol:.0e})")
    return err


def rotation_from_quaternion(q):
    x, y, z, w = q
    check(abs(x * x + y * y + z * z + w * w - 1.0) < 1e-12, f"quaternion {q} is not unit")
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def check_structure(robot, params):
    check(robot.validate(), f"yourdfpy validation failed: {robot.errors}")
    check(robot.base_link == "cpr_base", f"root link is {robot.base_link}, not cpr_base")
    links = set(robot.link_map)
    check(links == EXPECTED_LINKS, f"links {sorted(links ^ EXPECTED_LINKS)} differ")
    joints = set(robot.joint_map)
    check(joints == set(EXPECTED_JOINTS), f"joints {sorted(joints ^ set(EXPECTED_JOINTS))} differ")
    for name, (kind, parent, child) in EXPECTED_JOINTS.items():
        j = robot.joint_map[name]
        check((j.type, j.parent, j.child) == (kind, parent, child),
              f"joint {name} is {j.type} {j.parent} -> {j.child}, "
              f"expected {kind} {parent} -> {child}")
        if kind != "fixed":
            check(abs(np.linalg.norm(j.axis) - 1.0) < 1e-12, f"joint {name}: axis {j.axis} not unit")
    moving = [n for n, (k, _, _) in EXPECTED_JOINTS.items() if k != "fixed"]
    check(sorted(robot.actuated_joint_names) == sorted(moving),
          f"yourdfpy's movable joints {robot.actuated_joint_names}")

    s, phi = params["half_stroke"], params["ujoint_limit"]
    for i in (1, 2, 3):
        lim = robot.joint_map[f"nut_{i}_displacement"].limit
        close([lim.lower, lim.upper], [-s, s], 0.0, f"nut_{i}_displacement limits (+-S)")
        for u in ("u1", "u2"):
            lim = robot.joint_map[f"leg_{i}_{u}"].limit
            close([lim.lower, lim.upper], [-phi, phi], 0.0, f"leg_{i}_{u} limits (+-phi)")
    for axis in "xyz":
        lim = robot.joint_map[f"platform_{axis}"].limit
        check(lim.lower < 0.0 < lim.upper, f"platform_{axis}: home outside [{lim.lower}, {lim.upper}]")

    total = 0.0
    for name, link in robot.link_map.items():
        if name in MASSLESS:
            check(link.inertial is None, f"link {name} should be massless")
            continue
        check(link.inertial is not None, f"link {name} has no inertial")
        m, inertia = link.inertial.mass, np.asarray(link.inertial.inertia, float)
        moments = np.linalg.eigvalsh(inertia)
        check(np.all(moments > 0), f"link {name}: inertia {inertia.tolist()} not positive definite")
        a, b, c = moments
        check(a + b >= c * (1 - 1e-12), f"link {name}: moments {moments} break the triangle law")
        total += m
        expected = (params["platform_mass"] if name == "platform" else
                    params["nut_mass"] if name.startswith("nut_") else params["leg_mass"])
        close(m, expected, 0.0, f"mass of {name}")
    close(total, params["platform_mass"] + 3 * params["nut_mass"] + 3 * params["leg_mass"],
          1e-12, "total mass (Table II)")
    colours = {m.name for m in robot.robot.materials if m.color is not None}
    for name, link in robot.link_map.items():
        for v in link.visuals:
            check(v.material is not None and (v.material.color is not None or v.material.name in colours),
                  f"a visual of {name} has no colour")
    return total


def check_case(robot, params, case, index):
    values = case["joint_values"]
    for name, q in values.items():
        lim = robot.joint_map[name].limit
        check(lim.lower <= q <= lim.upper,
              f"case {index}: {name} = {q} outside the URDF limits [{lim.lower}, {lim.upper}]")
    robot.update_cfg({name: float(q) for name, q in values.items()})
    worst_position = worst_rotation = 0.0
    for link, ours in case["links"].items():
        t = robot.get_transform(frame_to=link, frame_from="cpr_base")
        worst_position = max(worst_position, close(t[:3, 3], ours["position"], TOLERANCE,
                                                   f"case {index}: origin of {link}"))
        worst_rotation = max(worst_rotation, close(t[:3, :3], rotation_from_quaternion(
            ours["quaternion_xyzw"]), TOLERANCE, f"case {index}: orientation of {link}"))
    check(set(case["links"]) == EXPECTED_LINKS, f"case {index}: our poses miss links")
    platform = robot.get_transform("platform", "cpr_base")
    worst_position = max(worst_position, close(platform[:3, 3], case["platform"], TOLERANCE,
                                               f"case {index}: platform vs the model's p (FK)"))
    close(platform[:3, :3], np.eye(3), TOLERANCE, f"case {index}: the platform turned")
    for i in (1, 2, 3):
        leg = robot.get_transform(f"leg_{i}", "cpr_base")
        worst_position = max(worst_position, close(leg[:3, 3], case["nut_joints"][i - 1], TOLERANCE,
                                                   f"case {index}: leg_{i} origin vs C_{i}"))
        end = leg @ np.array([params["leg_length"], 0.0, 0.0, 1.0])
        worst_position = max(worst_position, close(end[:3], case["platform_joints"][i - 1], TOLERANCE,
                                                   f"case {index}: leg_{i} far end vs B_{i}"))
    return worst_position, worst_rotation


def main(argv):
    if len(argv) != 3:
        print("usage: urdf_check.py ROBOT.urdf CASES.json", file=sys.stderr)
        return 2
    try:
        with open(argv[2], encoding="utf-8") as f:
            cases = json.load(f)
        params = cases["parameters"]
    except (OSError, ValueError, KeyError) as exc:
        print(f"urdf_check.py: {argv[2]}: {exc}", file=sys.stderr)
        return 2
    try:
        robot = yourdfpy.URDF.load(argv[1], build_scene_graph=True, load_meshes=False)
    except Exception as exc:  # yourdfpy raises several types for a bad file
        fail(f"yourdfpy cannot load {argv[1]}: {exc}")
    total = check_structure(robot, params)
    home = cases["cases"][0]
    check(max(abs(q) for q in home["joint_values"].values()) < 1e-12,
          f"the first case (home) has non-zero joint values: {home['joint_values']}")
    robot.update_cfg({name: 0.0 for name in home["joint_values"]})
    close(robot.get_transform("platform", "cpr_base")[:3, 3], params["home"], TOLERANCE,
          "platform at zero joints vs the model's home")
    worst_position = worst_rotation = 0.0
    for index, case in enumerate(cases["cases"]):
        p, r = check_case(robot, params, case, index)
        worst_position, worst_rotation = max(worst_position, p), max(worst_rotation, r)
    print(json.dumps({
        "yourdfpy": getattr(yourdfpy, "__version__", "unknown"),
        "links": len(robot.link_map),
        "joints": len(robot.joint_map),
        "movable_joints": len(robot.actuated_joint_names),
        "total_mass": total,
        "cases": len(cases["cases"]),
        "max_position_error": worst_position,
        "max_rotation_error": worst_rotation,
    }))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
