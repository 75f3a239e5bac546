#!/usr/bin/env python3
"""Independent check of the simulator's plant (nodes/dct0040-sim/src/plant.rs, which integrates
cpr-model's M, c, G of eq 20-26) against MuJoCo, a simulator nobody here wrote.

The MJCF model of the 3-PUU robot is generated here from the parameter file (Tables I/II), from
the paper's definitions, with none of cpr-model's code:

- base frame z up; rail i at azimuth 2*pi*i/3 through A_i = a*u_i, direction
  d_i0 = (cos(alpha)*u_i, sin(alpha)); the nut slides along it (actuated slide joint, |d_i| <= S);
- a leg of length l from the nut C_i = A_i + d_i*d_i0 to the platform joint B_i = P + b_i, with a
  universal joint (two hinges) at each end: at the nut s_f = (-sin(alpha)*u_i, cos(alpha)) (fixed
  on the nut) then s_m (perpendicular to s_f and the leg at home, carried by the leg); at the
  platform s_m then s_f, the platform-side U-joint body welded to the platform (a free body),
  which closes the three chains (weld equality constraints: 18 equations on 21 dofs, 3 dofs left);
- the screws as the slide joints' actuators through eq 20 as cpr-model implements it: a motor
  torque tau gives the nut force f = tau / r, r = mu_c*d_s/2 (MJCF motor with gear 1/r, ctrl = tau).

Two mass models:

- "lumped", the paper's (Section V-A1; cpr-model's m_s + m_l/2 on each nut, m_p + 3*m_l/2 on the
  platform): each leg is a pair of point masses m_l/2 at its two joint centres C_i and B_i. Such a
  pair moves exactly with the nut and the (translating) platform, so this *is* the lumping: its
  kinetic and potential energy equal those of masses m_l/2 added to nut and platform, whatever the
  leg does. (MuJoCo needs a positive axial inertia; the pair's is set to 1e-6 of its transverse
  one.) A share of the platform's mass sits on the three platform-side U-joint bodies, which the
  welds move with the platform.
- "rigid": each leg a uniform solid cylinder (mass m_l, radius 5 mm), nuts m_s, platform m_p. Its
  centre of mass is the leg's midpoint, so its potential energy, and with it G, equals the lumped
  model's; its transverse inertia m_l*(l^2/12 + r^2/4) is less than the point pair's m_l*l^2/4:
  the kinetic energy the lumping adds is m_l/12 * |v_B - v_C|^2 per leg.

Commands (exit 2 on bad input, 3 when numpy, PyYAML or mujoco is missing):

  plant_check.py mjcf --params FILE --variant lumped|rigid      print the MJCF
  plant_check.py write-mjcf --params FILE --dir DIR             write both variants
  plant_check.py check-mjcf --params FILE --dir DIR             exit 1 if DIR's files are stale
  plant_check.py compare --params FILE --plant-trace BIN [--timestep 1e-5] [--horizon 0.5]
      run the holding-torque check and the trajectories in MuJoCo and in the project's plant
      (the plant_trace example), print the comparison as JSON on stdout, a summary on stderr.
"""

import argparse
import json
import math
import re
import subprocess
import sys
import time

PIP = "pip install mujoco==4.1.0 numpy pyyaml"

try:
    import mujoco
    import numpy as np
    import yaml
except ImportError as exc:  # pragma: no cover - reported to the Rust test as exit 3
    print(f"plant_check.py: missing Python package {exc.name!r}: {PIP}", file=sys.stderr)
    sys.exit(3)


class BadInput(Exception):
    """Bad parameters or arguments: one line, exit code 2."""


PARAMETER_NAMES = [
    "geometry.base_radius",
    "geometry.platform_radius",
    "geometry.leg_length",
    "geometry.rail_angle",
    "geometry.twist_angle",
    "geometry.half_stroke",
    "dynamics.platform_mass",
    "dynamics.nut_mass",
    "dynamics.leg_mass",
    "dynamics.screw_lead",
    "dynamics.screw_pitch_diameter",
    "dynamics.screw_friction_coefficient",
    "dynamics.gravity",
]

# Node whose parameters apply (the simulator's); `/**` blocks apply to every node.
NODE_KEYS = ["/**", "dct0040_sim", "/dct0040_sim"]

# Radius of the rigid legs (variant "rigid"): a uniform solid cylinder.
LEG_RADIUS = 0.005
# Time over which the holding torques are checked to hold the platform still, s.
HOLD_CHECK_TIME = 0.01
# Share of the platform's mass carried by each platform-side U-joint body (welded to it).
END_BODY_SHARE = 0.025


def flatten(prefix, node, out):
    if isinstance(node, dict):
        for key, value in node.items():
            flatten(f"{prefix}.{key}" if prefix else str(key), value, out)
    else:
        out[prefix] = node


def load_params(path):
    """Reads geometry.* and dynamics.* from a ROS 2 parameter YAML (all are required)."""
    try:
        with open(path, encoding="utf-8") as f:
            doc = yaml.safe_load(f)
    except OSError as exc:
        raise BadInput(f"--params {path}: {exc.strerror}") from exc
    except yaml.YAMLError as exc:
        raise BadInput(f"--params {path}: not YAML ({exc})".replace("\n", " ")) from exc
    if not isinstance(doc, dict):
        raise BadInput(f"--params {path}: not a ROS 2 parameter file")
    values = {}
    for key in NODE_KEYS:  # later (more specific) blocks win
        block = doc.get(key)
        if isinstance(block, dict) and isinstance(block.get("ros__parameters"), dict):
            flatten("", block["ros__parameters"], values)
    params = {}
    for name in PARAMETER_NAMES:
        if name not in values:
            raise BadInput(f"--params {path}: {name} is missing (the check needs every one)")
        v = values[name]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise BadInput(f"--params {path}: {name} = {v!r} is not a number")
        params[name.split(".", 1)[1]] = float(v)
    for name in ["base_radius", "platform_radius", "leg_length", "half_stroke", "platform_mass",
                 "nut_mass", "screw_lead", "screw_pitch_diameter", "screw_friction_coefficient"]:
        if params[name] <= 0.0:
            raise BadInput(f"--params {path}: {name} = {params[name]} must be > 0")
    if params["leg_mass"] < 0.0 or params["gravity"] < 0.0:
        raise BadInput(f"--params {path}: leg_mass and gravity must be >= 0")
    return params


class Geometry:
    """The robot's constant vectors, from the paper's definitions (Fig. 3, Table I)."""

    def __init__(self, params):
        self.params = params
        a, b, l = params["base_radius"], params["platform_radius"], params["leg_length"]
        alpha, twist = params["rail_angle"], params["twist_angle"]
        sa, ca = math.sin(alpha), math.cos(alpha)
        self.leg_length = l
        self.rail_origin, self.platform_offset, self.rail_direction = [], [], []
        self.first_axis, self.second_axis, self.home_leg = [], [], []
        for i in range(3):
            az = 2.0 * math.pi * i / 3.0
            u = np.array([math.cos(az), math.sin(az), 0.0])
            self.rail_origin.append(a * u)
            self.platform_offset.append(
                b * np.array([math.cos(az + twist), math.sin(az + twist), 0.0]))
            self.rail_direction.append(np.array([ca * u[0], ca * u[1], sa]))
            self.first_axis.append(np.array([-sa * u[0], -sa * u[1], ca]))
        span = np.linalg.norm(self.rail_origin[0] - self.platform_offset[0])
        if span >= l:
            raise BadInput("leg_length must exceed the horizontal leg span at home")
        self.home = np.array([0.0, 0.0, -math.sqrt(l * l - span * span)])
        for i in range(3):
            leg = (self.home + self.platform_offset[i] - self.rail_origin[i]) / l
            self.home_leg.append(leg)
            s_m = np.cross(self.first_axis[i], leg)
            self.second_axis.append(s_m / np.linalg.norm(s_m))
        # Screw law (eq 2 and eq 20): d = k*theta, tau = r*f.
        self.k = params["screw_lead"] / (2.0 * math.pi)
        self.r = params["screw_friction_coefficient"] * params["screw_pitch_diameter"] / 2.0

    def inverse_kinematics(self, p):
        """Nut displacements d_i (eq 1, the root with the platform below the nut) and legs."""
        d, legs = np.zeros(3), []
        for i in range(3):
            e = p + self.platform_offset[i] - self.rail_origin[i]
            along = e @ self.rail_direction[i]
            disc = along * along - e @ e + self.leg_length ** 2
            if disc < 0.0:
                raise BadInput(f"platform position {p.tolist()} is out of reach of leg {i}")
            d[i] = along + math.sqrt(disc)
            legs.append((e - d[i] * self.rail_direction[i]) / self.leg_length)
        return d, legs

    def forward_kinematics(self, d):
        """Platform position for nut displacements d: Newton's method on the inverse
        kinematics (numerical Jacobian), from home."""
        p = self.home.copy()
        for _ in range(50):
            residual = self.inverse_kinematics(p)[0] - d
            if abs(residual).max() < 1e-15:
                break
            h = 1e-7
            jac = np.column_stack([
                (self.inverse_kinematics(p + h * e)[0] - self.inverse_kinematics(p - h * e)[0])
                / (2 * h) for e in np.eye(3)])
            p = p - np.linalg.solve(jac, residual)
        return p

    def hinge_angles(self, i, leg):
        """(psi_a, psi_b) with R(s_f, psi_a) R(s_m, psi_b) l_home = leg (MuJoCo's order)."""
        e1, e3 = self.first_axis[i], self.second_axis[i]
        e2 = np.cross(e3, e1)
        h = self.home_leg[i]
        phi0 = math.atan2(h @ e2, h @ e1)
        t1, t2, t3 = leg @ e1, leg @ e2, leg @ e3
        phi = math.acos(max(-1.0, min(1.0, t1)))
        if math.sin(phi0) < 0.0:
            phi = -phi
        y = math.sin(phi)
        psi_a = math.atan2(t3 / y, t2 / y)
        return psi_a, phi - phi0


def fmt(x):
    return repr(float(x))


def vec(v):
    return " ".join(fmt(x) for x in v)


def full_inertia(transverse, axial, axis):
    """fullinertia (ixx iyy izz ixy ixz iyz) of a body symmetric about `axis`."""
    i = transverse * (np.eye(3) - np.outer(axis, axis)) + axial * np.outer(axis, axis)
    return vec([i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]])


def mjcf(params, variant, timestep=1e-5):
    """MJCF text of the robot; variant "lumped" (the paper's masses) or "rigid" (rigid legs)."""
    if variant not in ("lumped", "rigid"):
        raise BadInput(f"variant {variant!r} is not lumped or rigid")
    g = Geometry(params)
    m_p, m_s, m_l = params["platform_mass"], params["nut_mass"], params["leg_mass"]
    l, S = params["leg_length"], params["half_stroke"]
    end_mass = END_BODY_SHARE * m_p
    platform_mass = m_p - 3.0 * end_mass
    if variant == "lumped":
        # A point pair m_l/2 at C_i and at B_i: transverse inertia 2*(m_l/2)*(l/2)^2.
        leg_transverse = m_l * l * l / 4.0
        leg_axial = 1e-6 * leg_transverse
    else:
        leg_transverse = m_l * (l * l / 12.0 + LEG_RADIUS ** 2 / 4.0)
        leg_axial = m_l * LEG_RADIUS ** 2 / 2.0
    # Constraint time constant: MuJoCo's stiffest safe value, two steps; critically damped.
    solref = f"{fmt(2.0 * timestep)} 1"
    solimp = "0.9999 0.9999 0.001 0.5 2"
    out = []
    w = out.append
    w(f'<mujoco model="cpr_3puu_{variant}">')
    w(f"  <!-- Generated by nodes/dct0040-sim/mujoco/plant_check.py from the parameter file;"
      f" variant {variant}. -->")
    w('  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>')
    w(f'  <option timestep="{fmt(timestep)}" integrator="RK4" solver="Newton" '
      f'tolerance="1e-12" iterations="50" jacobian="dense" '
      f'gravity="0 0 {fmt(-params["gravity"])}">')
    w('    <flag contact="disable"/>')
    w("  </option>")
    w('  <default><geom contype="0" conaffinity="0" rgba="0.6 0.6 0.7 1"/></default>')
    w("  <worldbody>")
    for i in range(3):
        lo = g.rail_origin[i] - S * g.rail_direction[i]
        hi = g.rail_origin[i] + S * g.rail_direction[i]
        w(f'    <geom name="rail{i}" type="capsule" size="0.004" fromto="{vec(lo)} {vec(hi)}"'
          f' rgba="0.3 0.3 0.3 1"/>')
    for i in range(3):
        leg_end = l * g.home_leg[i]
        w(f'    <body name="nut{i}" pos="{vec(g.rail_origin[i])}">')
        w(f'      <joint name="rail{i}" type="slide" axis="{vec(g.rail_direction[i])}"'
          f' range="{fmt(-S)} {fmt(S)}"/>')
        w(f'      <inertial pos="0 0 0" mass="{fmt(m_s)}" diaginertia="1e-5 1e-5 1e-5"/>')
        w('      <geom type="sphere" size="0.012" rgba="0.2 0.5 0.8 1"/>')
        w(f'      <body name="leg{i}">')
        w(f'        <joint name="leg{i}_a" type="hinge" axis="{vec(g.first_axis[i])}"/>')
        w(f'        <joint name="leg{i}_b" type="hinge" axis="{vec(g.second_axis[i])}"/>')
        if m_l > 0.0:
            w(f'        <inertial pos="{vec(leg_end / 2.0)}" mass="{fmt(m_l)}" fullinertia='
              f'"{full_inertia(leg_transverse, leg_axial, g.home_leg[i])}"/>')
        else:
            # Massless legs: MuJoCo needs a positive mass on a body with joints.
            w('        <inertial pos="0 0 0" mass="1e-6" diaginertia="1e-9 1e-9 1e-9"/>')
        w(f'        <geom type="capsule" size="{LEG_RADIUS}" fromto="0 0 0 {vec(leg_end)}"/>')
        w(f'        <body name="end{i}" pos="{vec(leg_end)}">')
        w(f'          <joint name="end{i}_b" type="hinge" axis="{vec(g.second_axis[i])}"/>')
        w(f'          <joint name="end{i}_a" type="hinge" axis="{vec(g.first_axis[i])}"/>')
        w(f'          <inertial pos="0 0 0" mass="{fmt(end_mass)}"'
          f' diaginertia="1e-6 1e-6 1e-6"/>')
        w('          <geom type="sphere" size="0.006" rgba="0.8 0.5 0.2 1"/>')
        w("        </body>")
        w("      </body>")
        w("    </body>")
    b = params["platform_radius"]
    w(f'    <body name="platform" pos="{vec(g.home)}">')
    w('      <freejoint name="platform"/>')
    w(f'      <inertial pos="0 0 0" mass="{fmt(platform_mass)}" diaginertia='
      f'"{vec([platform_mass * b * b / 4, platform_mass * b * b / 4, platform_mass * b * b / 2])}"/>')
    w(f'      <geom type="cylinder" size="{fmt(b)} 0.003" rgba="0.8 0.2 0.2 1"/>')
    w("    </body>")
    w("  </worldbody>")
    w("  <equality>")
    for i in range(3):
        w(f'    <weld name="platform_ujoint{i}" body1="end{i}" body2="platform"'
          f' solref="{solref}" solimp="{solimp}"/>')
    w("  </equality>")
    w("  <actuator>")
    for i in range(3):
        w(f'    <!-- screw {i}: tau = r f (eq 20), r = mu_c d_s / 2 -->')
        w(f'    <motor name="screw_{i + 1}" joint="rail{i}" gear="{fmt(1.0 / g.r)}"/>')
    w("  </actuator>")
    w("</mujoco>")
    return "\n".join(out) + "\n"


class Sim:
    """One compiled variant with the helpers to put it in a state of the mechanism."""

    def __init__(self, params, variant, timestep):
        self.geometry = Geometry(params)
        self.model = mujoco.MjModel.from_xml_string(mjcf(params, variant, timestep))
        self.data = mujoco.MjData(self.model)
        m = self.model

        def qadr(name):
            return m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)]

        self.nut = [qadr(f"rail{i}") for i in range(3)]
        self.leg = [(qadr(f"leg{i}_a"), qadr(f"leg{i}_b")) for i in range(3)]
        self.end = [(qadr(f"end{i}_b"), qadr(f"end{i}_a")) for i in range(3)]
        self.free = qadr("platform")
        self.nut_dof = [m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"rail{i}")]
                        for i in range(3)]
        self.platform_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "platform")

    def qpos_at(self, p):
        """Joint positions of the mechanism with the platform at p (IK, then the U-joints)."""
        g = self.geometry
        d, legs = g.inverse_kinematics(p)
        q = np.zeros(self.model.nq)
        for i in range(3):
            q[self.nut[i]] = d[i]
            psi_a, psi_b = g.hinge_angles(i, legs[i])
            q[self.leg[i][0]], q[self.leg[i][1]] = psi_a, psi_b
            # The platform-side U-joint undoes the leg's rotation: the platform does not turn.
            q[self.end[i][0]], q[self.end[i][1]] = -psi_b, -psi_a
        q[self.free:self.free + 3] = p
        q[self.free + 3:self.free + 7] = [1.0, 0.0, 0.0, 0.0]
        return q

    def set_state(self, p, v):
        """Platform at p moving at v: qvel by a central difference of qpos along v."""
        m, dat = self.model, self.data
        mujoco.mj_resetData(m, dat)
        dat.qpos[:] = self.qpos_at(p)
        eps = 1e-7
        qvel = np.zeros(m.nv)
        mujoco.mj_differentiatePos(m, qvel, 2.0 * eps, self.qpos_at(p - eps * v),
                                   self.qpos_at(p + eps * v))
        dat.qvel[:] = qvel
        mujoco.mj_forward(m, dat)

    def screw_angles(self):
        return self.data.qpos[self.nut] / self.geometry.k

    def screw_rates(self):
        return self.data.qvel[self.nut_dof] / self.geometry.k

    def platform_position(self):
        return self.data.xpos[self.platform_body].copy()

    def constraint_violation(self):
        """Largest |residual| of the welds: (position m, rotation rad)."""
        pos = self.data.efc_pos[: 18].reshape(3, 6)
        return float(abs(pos[:, :3]).max()), float(abs(pos[:, 3:]).max())

    def holding_torques(self, p):
        """Motor torques that hold the platform at rest at p, from MuJoCo's inverse dynamics.

        mj_inverse with qacc = 0 gives the generalised forces the 21 dofs need; MuJoCo's soft
        constraints give no force at zero acceleration and residual, so they are the gravity
        forces. Split them into actuator torques and weld forces: qfrc = B tau + J_eq^T lambda
        (21 equations, 3 + 18 unknowns).
        """
        m, dat = self.model, self.data
        self.set_state(p, np.zeros(3))
        dat.qacc[:] = 0.0
        mujoco.mj_inverse(m, dat)
        qfrc = dat.qfrc_inverse.copy()
        jac = dat.efc_J[: dat.nefc * m.nv].reshape(dat.nefc, m.nv)[:18]
        moment = np.zeros((m.nu, m.nv))
        for i in range(m.nu):
            moment[i, self.nut_dof[i]] = m.actuator_gear[i, 0]
        system = np.hstack([moment.T, jac.T])
        solution, *_ = np.linalg.lstsq(system, qfrc, rcond=None)
        tau = solution[:3]
        residual = float(np.linalg.norm(system @ solution - qfrc))
        # Forward check: these torques hold the platform (MuJoCo's soft welds settle within
        # a few steps); with none it falls. Largest screw-angle drift over HOLD_CHECK_TIME.
        drift = {}
        for label, torques in (("held", tau), ("free", np.zeros(3))):
            self.set_state(p, np.zeros(3))
            theta0 = self.screw_angles()
            dat.ctrl[:] = torques
            mujoco.mj_step(m, dat, round(HOLD_CHECK_TIME / m.opt.timestep))
            drift[label] = float(abs(self.screw_angles() - theta0).max())
        dat.ctrl[:] = 0.0
        return tau, {"decomposition_residual": residual,
                     "drift_held_rad": drift["held"], "drift_free_rad": drift["free"]}

    # --- the mechanism along a path in screw angles -------------------------------------------

    def qpos_at_screw_angles(self, theta):
        return self.qpos_at(self.geometry.forward_kinematics(theta * self.geometry.k))

    def motion(self, theta, rate, accel, h):
        """qpos, qvel, qacc of the mechanism moving with screw angles theta + rate*s +
        accel*s^2/2 at s = 0 (central differences over s = -h, 0, h)."""
        m = self.model
        q = [self.qpos_at_screw_angles(theta + rate * s + 0.5 * accel * s * s) for s in (-h, 0.0, h)]
        v_minus, v_plus = np.zeros(m.nv), np.zeros(m.nv)
        mujoco.mj_differentiatePos(m, v_minus, h, q[0], q[1])
        mujoco.mj_differentiatePos(m, v_plus, h, q[1], q[2])
        return q[1], 0.5 * (v_minus + v_plus), (v_plus - v_minus) / h

    def inverse_torques(self, theta, rate, accel, h=1e-4):
        """Motor torques for screw motion (theta, rate, accel), from MuJoCo's recursive
        Newton-Euler (M qacc + bias over the 21 dofs) split into actuator torques and weld
        forces: qfrc = B^T tau + J_eq^T lambda (21 equations, 3 + 18 unknowns). (Not
        mj_inverse: its soft-constraint force uses J qacc without the J-dot qvel term, so it
        is not zero along a consistent motion with velocity.) qvel, qacc by central
        differences of the joint positions over +-h s along the motion."""
        m, dat = self.model, self.data
        mujoco.mj_resetData(m, dat)
        dat.qpos[:], dat.qvel[:], qacc = self.motion(theta, rate, accel, h)
        mujoco.mj_forward(m, dat)
        qfrc = np.zeros(m.nv)
        dat.qacc[:] = qacc
        mujoco.mj_rne(m, dat, 1, qfrc)
        jac = dat.efc_J[: dat.nefc * m.nv].reshape(dat.nefc, m.nv)[:18]
        moment = np.zeros((m.nv, m.nu))
        for i in range(m.nu):
            moment[self.nut_dof[i], i] = m.actuator_gear[i, 0]
        system = np.hstack([moment, jac.T])
        solution = np.linalg.solve(system, qfrc)
        return solution[:3]

    def run(self, p, v, torques, dt):
        """Simulates from platform state (p, v) with torques held over each dt; returns the
        samples at k*dt (screw angles, platform position) and the largest weld residuals and
        platform rotation seen at those instants."""
        m, dat = self.model, self.data
        self.set_state(p, v)
        steps = round(dt / m.opt.timestep)
        if abs(steps * m.opt.timestep - dt) > 1e-9 * dt:
            raise BadInput(f"torque period {dt} s is not a whole number of MuJoCo steps")
        theta, position = [self.screw_angles()], [self.platform_position()]
        violation, rotation, stroke = [0.0, 0.0], 0.0, 0.0
        for tau in torques:
            dat.ctrl[:] = tau
            mujoco.mj_step(m, dat, steps)
            pos, rot = self.constraint_violation()
            violation = [max(violation[0], pos), max(violation[1], rot)]
            quat = dat.xquat[self.platform_body]
            rotation = max(rotation, 2.0 * math.asin(min(1.0, np.linalg.norm(quat[1:]))))
            stroke = max(stroke, float(abs(dat.qpos[self.nut]).max()))
            theta.append(self.screw_angles())
            position.append(self.platform_position())
        return {"theta": np.array(theta), "position": np.array(position),
                "weld_residual_m": violation[0], "weld_residual_rad": violation[1],
                "platform_rotation_rad": rotation, "largest_nut_displacement_m": stroke}


# --- the comparison ---------------------------------------------------------------------------

# Poses of the horizon-free checks: platform offsets from home, m.
POSES = [(0.0, 0.0, 0.0), (0.02, 0.0, 0.0), (0.0, 0.02, 0.01), (-0.015, -0.01, -0.015),
         (0.01, 0.01, 0.02)]
# Screw rates and accelerations of the inverse-dynamics checks, rad/s and rad/s^2 (nut speeds
# of some 30 mm/s, accelerations of some 0.5 m/s^2).
CHECK_RATE = np.array([60.0, -40.0, 20.0])
CHECK_ACCEL = 1000.0
# Central-difference steps (s along the motion) for the acceleration and the rate terms: where
# truncation and rounding of the differences balance (measured: M to 6e-9, c to 3e-8).
H_ACCEL, H_RATE = 1e-4, 1e-3
# Initial states of the trajectories: name, platform offset from home (m), velocity (m/s).
STATES = [("home at rest", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
          ("off-centre at rest", (0.015, -0.01, 0.01), (0.0, 0.0, 0.0)),
          ("moving", (0.0, 0.0, 0.0), (0.04, -0.03, 0.08))]
# The trajectories: (initial state, torque history) pairs; every state and history appears.
CASES = [("home at rest", "lift"), ("home at rest", "step"), ("off-centre at rest", "G"),
         ("off-centre at rest", "step"), ("moving", "G")]
TORQUE_PERIOD = 0.001
HORIZONS = [0.05, 0.2, 0.5]


def histories(gravity, duration):
    """Torque histories around the model's holding torques G(theta_0) (N*m, one per ms)."""
    n = round(duration / TORQUE_PERIOD)
    t = np.arange(n) * TORQUE_PERIOD
    mean = float(np.mean(gravity))
    phases = 2.0 * math.pi * np.arange(3) / 3.0
    sine = gravity + 0.1 * mean * np.sin(2.0 * math.pi * 4.0 * t[:, None] + phases[None, :])
    step = np.where((t >= 0.1)[:, None], gravity * np.array([1.08, 0.95, 1.0]), gravity)
    return {
        "lift (1.02 G)": np.tile(1.02 * gravity, (n, 1)),
        "G + 10 % sine at 4 Hz": sine,
        "step at 0.1 s (+8 %, -5 %, 0)": step,
    }


def plant_trace(binary, params_path, cases):
    """Runs the project's plant (the plant_trace example) on the cases."""
    doc = {"dt": TORQUE_PERIOD, "cases": [
        {"name": c["name"], "theta": list(map(float, c["theta"])),
         "rate": list(map(float, c["rate"])),
         "torques": [list(map(float, t)) for t in c.get("torques", [])]} for c in cases]}
    try:
        out = subprocess.run([binary, "--params", params_path], input=json.dumps(doc),
                             capture_output=True, text=True, check=False)
    except OSError as exc:
        raise BadInput(f"--plant-trace {binary}: {exc.strerror}") from exc
    if out.returncode != 0:
        raise BadInput(f"plant_trace failed ({out.returncode}): {out.stderr.strip()}")
    return json.loads(out.stdout)["cases"]


def screw_state(geometry, p, v):
    """Screw angles and rates (own IK, eq 1-2; rates by a central difference)."""
    h = 1e-7
    d = geometry.inverse_kinematics(p)[0]
    rate = (geometry.inverse_kinematics(p + h * v)[0] - geometry.inverse_kinematics(p - h * v)[0])
    return d / geometry.k, rate / (2 * h * geometry.k)


def rel(a, b):
    """max|a - b| / max|b|."""
    return float(abs(np.asarray(a) - np.asarray(b)).max() / abs(np.asarray(b)).max())


def compare(params_path, binary, timestep, duration):
    params = load_params(params_path)
    sims = {v: Sim(params, v, timestep) for v in ("lumped", "rigid")}
    geometry = sims["lumped"].geometry
    report = {"mujoco": mujoco.__version__, "timestep": timestep, "integrator": "RK4",
              "torque_period": TORQUE_PERIOD}

    # 1. Horizon-free: G, M and c at poses, from MuJoCo's inverse dynamics.
    poses = [geometry.home + np.array(o) for o in POSES]
    states = [screw_state(geometry, p, np.zeros(3)) for p in poses]
    model = plant_trace(binary, params_path, [
        {"name": f"pose {n}", "theta": th, "rate": CHECK_RATE} for n, (th, _) in enumerate(states)])
    inverse = {}
    for variant, sim in sims.items():
        rows = []
        for p, (theta, _), mod in zip(poses, states, model):
            g_model = np.array(mod["gravity"][0])
            m_model = np.array(mod["mass"])
            c_model = np.array(mod["coriolis"]) @ CHECK_RATE
            hold, hold_check = sim.holding_torques(p)
            zero = np.zeros(3)
            g_mj = sim.inverse_torques(theta, zero, zero)
            m_mj = np.column_stack([
                (sim.inverse_torques(theta, zero, CHECK_ACCEL * e, H_ACCEL) - g_mj)
                / CHECK_ACCEL for e in np.eye(3)])
            c_mj = sim.inverse_torques(theta, CHECK_RATE, zero, H_RATE) - g_mj
            # How much less inertia MuJoCo's mechanism has than the model, per direction:
            # eigenvalues of M_model^-1 (M_model - M_mujoco).
            deficit = np.sort(np.linalg.eigvals(np.linalg.solve(m_model, m_model - m_mj)).real)
            rows.append({
                "position": p.tolist(), "model_G": g_model.tolist(), "mujoco_G": hold.tolist(),
                "G_rel": rel(hold, g_model), "G_rne_rel": rel(g_mj, g_model),
                "model_M": m_model.tolist(), "mujoco_M": m_mj.tolist(),
                "M_rel": rel(m_mj, m_model), "c_rel": rel(c_mj, c_model),
                "M_deficit": deficit.tolist(),
                "model_c_rate": c_model.tolist(), "mujoco_c_rate": c_mj.tolist(), **hold_check})
        inverse[variant] = {"poses": rows,
                            "G_rel": max(r["G_rel"] for r in rows),
                            "M_rel": max(r["M_rel"] for r in rows),
                            "c_rel": max(r["c_rel"] for r in rows),
                            "M_deficit_min": min(r["M_deficit"][0] for r in rows),
                            "M_deficit_max": max(r["M_deficit"][-1] for r in rows),
                            "hold_drift_rad": max(r["drift_held_rad"] for r in rows),
                            "free_drift_rad": min(r["drift_free_rad"] for r in rows)}
    report["inverse_dynamics"] = inverse

    # Torques that lift the platform from rest at home with 1 g upward acceleration.
    home_theta = states[0][0]
    lift = np.array([0.0, 0.0, params["gravity"]])
    h = 1e-7
    home_accel = (geometry.inverse_kinematics(poses[0] + h * lift)[0]
                  - geometry.inverse_kinematics(poses[0] - h * lift)[0]) / (2 * h * geometry.k)
    report["lift_1g_at_home"] = {
        "screw_acceleration": home_accel.tolist(),
        "model": (np.array(model[0]["mass"]) @ home_accel
                  + np.array(model[0]["gravity"][0])).tolist(),
        **{variant: sim.inverse_torques(home_theta, np.zeros(3), home_accel).tolist()
           for variant, sim in sims.items()}}

    # 2. Trajectories: the same initial states and torque histories in both simulators.
    initial = []
    for name, offset, velocity in STATES:
        p, v = geometry.home + np.array(offset), np.array(velocity)
        theta, rate = screw_state(geometry, p, v)
        initial.append((name, p, v, theta, rate))
    g0 = plant_trace(binary, params_path, [
        {"name": n, "theta": th, "rate": r} for n, _, _, th, r in initial])
    cases = []
    for (name, p, v, theta, rate), g in zip(initial, g0):
        for label, torques in histories(np.array(g["gravity"][0]), duration).items():
            if (name, label.split()[0]) not in CASES:
                continue
            cases.append({"name": f"{name}, {label}", "p": p, "v": v, "theta": theta,
                          "rate": rate, "torques": torques})
    traces = plant_trace(binary, params_path, cases)
    trajectories = {}
    for variant, sim in sims.items():
        rows = []
        for case, trace in zip(cases, traces):
            started = time.monotonic()
            run = sim.run(case["p"], case["v"], case["torques"], TORQUE_PERIOD)
            theta_model = np.array(trace["theta"])
            position_model = np.array(trace["position"])
            if trace["fault"] is not None or len(theta_model) != len(run["theta"]):
                raise BadInput(f"plant_trace: case {case['name']}: fault {trace['fault']}")
            t = np.array(trace["t"])
            row = {"case": case["name"], "end_stop": trace["end_stop"],
                   "seconds": time.monotonic() - started, "horizons": {}}
            for key in ("weld_residual_m", "weld_residual_rad", "platform_rotation_rad",
                        "largest_nut_displacement_m"):
                row[key] = run[key]
            for horizon in HORIZONS:
                k = t <= horizon + 1e-12
                motion = float(abs(theta_model[k] - theta_model[0]).max())
                row["horizons"][str(horizon)] = {
                    "theta_err_rad": float(abs(run["theta"][k] - theta_model[k]).max()),
                    "position_err_m": float(np.linalg.norm(
                        run["position"][k] - position_model[k], axis=1).max()),
                    "theta_motion_rad": motion,
                }
            rows.append(row)
        summary = {}
        for horizon in HORIZONS:
            h = str(horizon)
            summary[h] = {
                "theta_err_rad": max(r["horizons"][h]["theta_err_rad"] for r in rows),
                "position_err_m": max(r["horizons"][h]["position_err_m"] for r in rows),
                "theta_err_rel": max(r["horizons"][h]["theta_err_rad"]
                                     / r["horizons"][h]["theta_motion_rad"] for r in rows
                                     if r["horizons"][h]["theta_motion_rad"] > 0.0),
            }
        trajectories[variant] = {
            "cases": rows, "summary": summary,
            "weld_residual_m": max(r["weld_residual_m"] for r in rows),
            "weld_residual_rad": max(r["weld_residual_rad"] for r in rows),
            "platform_rotation_rad": max(r["platform_rotation_rad"] for r in rows),
            "end_stop": any(r["end_stop"] for r in rows),
            "largest_nut_displacement_m": max(r["largest_nut_displacement_m"] for r in rows)}
    report["trajectories"] = trajectories
    return report


def length(metres):
    return f"{metres * 1e9:.2f} nm" if metres < 1e-6 else f"{metres * 1e6:.1f} um"


def summary_lines(report):
    inv, traj = report["inverse_dynamics"], report["trajectories"]
    lines = [f"MuJoCo {report['mujoco']}, RK4 at {report['timestep']} s; plant RK4 at 20 kHz"]
    for variant in ("lumped", "rigid"):
        i = inv[variant]
        lines.append(f"{variant}: G rel diff {i['G_rel']:.2e}, M rel diff {i['M_rel']:.2e}, "
                     f"c rel diff {i['c_rel']:.2e} (max over {len(POSES)} poses); inertia "
                     f"{i['M_deficit_min'] * 100:.3g} to {i['M_deficit_max'] * 100:.3g} % "
                     f"below the model's")
        for h, s in traj[variant]["summary"].items():
            lines.append(f"{variant}: to {h} s: screw angle err {s['theta_err_rad']:.3e} rad "
                         f"({s['theta_err_rel']:.2e} of the motion), platform "
                         f"{length(s['position_err_m'])}")
        lines.append(f"{variant}: weld residual {traj[variant]['weld_residual_m']:.1e} m, "
                     f"{traj[variant]['weld_residual_rad']:.1e} rad; platform rotation "
                     f"{traj[variant]['platform_rotation_rad']:.1e} rad")
    lift = report["lift_1g_at_home"]
    lines.append("torques to lift at 1 g from home, N*m: " + "; ".join(
        f"{k} {' '.join(f'{x:.6f}' for x in lift[k])}" for k in ("model", "lumped", "rigid")))
    return lines


NUMBER = re.compile(r"-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?")


def same_mjcf(a, b):
    """Same text, numbers equal to 1e-12 (a last-digit difference of another numpy is not
    a stale file)."""
    if NUMBER.sub("#", a) != NUMBER.sub("#", b):
        return False
    x = [float(v) for v in NUMBER.findall(a)]
    y = [float(v) for v in NUMBER.findall(b)]
    return all(abs(u - v) <= 1e-12 * max(1.0, abs(u), abs(v)) for u, v in zip(x, y))


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for name in ("mjcf", "write-mjcf", "check-mjcf", "compare"):
        p = sub.add_parser(name)
        p.add_argument("--params", required=True)
        if name == "mjcf":
            p.add_argument("--variant", required=True)
        if name in ("write-mjcf", "check-mjcf"):
            p.add_argument("--dir", required=True)
        if name == "compare":
            p.add_argument("--plant-trace", required=True)
            p.add_argument("--timestep", type=float, default=1e-5)
            p.add_argument("--horizon", type=float, default=max(HORIZONS))
    args = parser.parse_args(argv)
    try:
        params = load_params(args.params)
        if args.command == "mjcf":
            sys.stdout.write(mjcf(params, args.variant))
        elif args.command in ("write-mjcf", "check-mjcf"):
            stale = []
            for variant in ("lumped", "rigid"):
                path = f"{args.dir}/3puu_{variant}.xml"
                text = mjcf(params, variant)
                mujoco.MjModel.from_xml_string(text)  # must compile
                if args.command == "write-mjcf":
                    with open(path, "w", encoding="utf-8") as f:
                        f.write(text)
                else:
                    try:
                        with open(path, encoding="utf-8") as f:
                            if not same_mjcf(f.read(), text):
                                stale.append(path)
                    except OSError:
                        stale.append(path)
            if stale:
                print(f"plant_check.py: stale MJCF (regenerate with write-mjcf): "
                      f"{', '.join(stale)}", file=sys.stderr)
                return 1
        else:
            if not (args.timestep > 0 and math.isfinite(args.timestep)):
                raise BadInput(f"--timestep {args.timestep} must be > 0")
            if not (0 < args.horizon <= 2.0):
                raise BadInput(f"--horizon {args.horizon} must be in (0, 2] s")
            report = compare(args.params, args.plant_trace, args.timestep, args.horizon)
            print(json.dumps(report))
            print("\n".join(summary_lines(report)), file=sys.stderr)
    except BadInput as exc:
        print(f"plant_check.py: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
