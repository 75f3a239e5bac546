//! The URDF writer: links with visual, collision and inertial elements, and the joints of
//! [`crate::tree::Tree`].
//!
//! The paper gives the kinematic dimensions and the masses (Tables I, II) but no shapes, so the
//! shapes are simple boxes and cylinders sized from the half stroke S (see [`Shapes`]); they are
//! for display and coarse collision checks only. Inertias are those of these shapes carrying the
//! masses of Table II.

use crate::tree::{
    JointSpec, Tree, BASE_LINK, CROSS_LINKS, LEG_LINKS, NUT_LINKS, PLATFORM_LINK,
    PLATFORM_SLIDE_LINKS, RAIL_LINKS,
};
use cpr_model::RobotModel;
use nalgebra::Vector3;
use std::f64::consts::FRAC_PI_2;
use std::fmt::Write;

/// Display sizes (m), all proportional to the half stroke S except where the kinematics fix
/// them (a, b, l, α).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shapes {
    /// Square cross-section of a rail.
    pub rail_width: f64,
    /// Rail extent along its axis, from d = `rail_low` to d = `rail_high`.
    pub rail_low: f64,
    pub rail_high: f64,
    /// Nut box (the carriage): length along the rail, and its square cross-section.
    pub nut_length: f64,
    pub nut_width: f64,
    /// The rail and the carriage run this far from the U-joint centre C_i along s_2i (z of the
    /// rail frame), so the leg, nearly parallel to the rail at home, passes beside them.
    pub carriage_offset: f64,
    /// U-joint pins (cylinders along the two axes).
    pub pin_radius: f64,
    pub pin_length: f64,
    /// Leg cylinder radius.
    pub leg_radius: f64,
    /// Base plate (a disc above the rails).
    pub base_radius: f64,
    pub base_thickness: f64,
    pub base_centre_z: f64,
    /// Platform disc, centred on P.
    pub platform_radius: f64,
    pub platform_thickness: f64,
    /// Platform U-joint balls at B_i.
    pub ball_radius: f64,
    /// Compression pad: a cylinder under the platform disc.
    pub pad_radius: f64,
    pub pad_height: f64,
}

impl Shapes {
    pub fn of(model: &RobotModel) -> Shapes {
        let g = model.geometry();
        let s = g.half_stroke;
        let (sa, ca) = g.rail_angle.sin_cos();
        let rail_width = 0.24 * s;
        let nut_length = 0.6 * s;
        let nut_width = 0.5 * s;
        let pin_length = 0.8 * s;
        let carriage_offset = 0.6 * nut_width;
        // Highest point of a nut (carriage or pin) at the top of its stroke, plus a clearance.
        let rail_top = g.half_stroke + 0.5 * nut_length;
        let nut_top =
            rail_top * sa + (carriage_offset + 0.5 * nut_width).max(0.5 * pin_length) * ca;
        let base_thickness = 0.2 * s;
        let plate_bottom = nut_top + 0.1 * s;
        // The rails reach up to the plate unless they are nearly horizontal.
        let rail_high = if sa > 0.25 {
            (plate_bottom - (carriage_offset + 0.5 * rail_width) * ca) / sa
        } else {
            rail_top
        };
        let platform_thickness = 0.2 * s;
        let r = micrometres;
        Shapes {
            rail_width: r(rail_width),
            rail_low: r(-rail_top),
            rail_high: r(rail_high),
            nut_length: r(nut_length),
            nut_width: r(nut_width),
            carriage_offset: r(carriage_offset),
            pin_radius: r(0.05 * s),
            pin_length: r(pin_length),
            leg_radius: r(0.08 * s),
            base_radius: r(g.base_radius + rail_high * ca + 0.3 * s),
            base_thickness: r(base_thickness),
            base_centre_z: r(plate_bottom + 0.5 * base_thickness),
            platform_radius: r(g.platform_radius + 0.15 * s),
            platform_thickness: r(platform_thickness),
            ball_radius: r(0.1 * s),
            pad_radius: r(0.5 * s),
            pad_height: r(0.3 * s),
        }
    }
}

/// Display sizes need no more than micrometres (and read better so).
fn micrometres(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
}

/// Colours (rgba) of the materials, by name.
const MATERIALS: [(&str, [f64; 4]); 6] = [
    ("aluminium", [0.78, 0.80, 0.83, 1.0]),
    ("steel", [0.35, 0.37, 0.40, 1.0]),
    ("brass", [0.85, 0.62, 0.22, 1.0]),
    ("anodised_blue", [0.18, 0.38, 0.78, 1.0]),
    ("black", [0.12, 0.12, 0.12, 1.0]),
    ("pad_red", [0.80, 0.16, 0.14, 1.0]),
];

/// A number as URDF text: the shortest decimal that reads back as the same f64, "0" for ±0.
pub fn number(x: f64) -> String {
    if x == 0.0 {
        "0".to_owned()
    } else {
        format!("{x}")
    }
}

fn triple(v: [f64; 3]) -> String {
    format!("{} {} {}", number(v[0]), number(v[1]), number(v[2]))
}

fn vec3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

#[derive(Clone, Copy)]
enum Shape {
    Box([f64; 3]),
    /// Radius, length (along z of the shape's frame).
    Cylinder(f64, f64),
    Sphere(f64),
}

impl Shape {
    fn xml(self) -> String {
        match self {
            Shape::Box(size) => format!("<box size=\"{}\"/>", triple(size)),
            Shape::Cylinder(r, l) => format!(
                "<cylinder radius=\"{}\" length=\"{}\"/>",
                number(r),
                number(l)
            ),
            Shape::Sphere(r) => format!("<sphere radius=\"{}\"/>", number(r)),
        }
    }
}

/// One piece of a link's geometry: shape, where it sits in the link frame, its colour and
/// whether it is also a collision body.
#[derive(Clone, Copy)]
struct Part {
    shape: Shape,
    xyz: [f64; 3],
    rpy: [f64; 3],
    material: &'static str,
    collides: bool,
}

/// Inertial element: mass (kg), centre of mass in the link frame, principal moments about
/// the link axes (kg·m²).
#[derive(Clone, Copy)]
struct Inertial {
    mass: f64,
    centre: [f64; 3],
    moments: [f64; 3],
}

struct Writer {
    out: String,
}

impl Writer {
    fn line(&mut self, indent: usize, text: &str) {
        // Writing into a String cannot fail.
        let _ = writeln!(self.out, "{:indent$}{text}", "", indent = indent);
    }

    fn origin(xyz: [f64; 3], rpy: [f64; 3]) -> String {
        format!("<origin xyz=\"{}\" rpy=\"{}\"/>", triple(xyz), triple(rpy))
    }

    fn link(&mut self, name: &str, inertial: Option<Inertial>, parts: &[Part]) {
        if inertial.is_none() && parts.is_empty() {
            self.line(2, &format!("<link name=\"{name}\"/>"));
            return;
        }
        self.line(2, &format!("<link name=\"{name}\">"));
        if let Some(i) = inertial {
            self.line(4, "<inertial>");
            self.line(6, &Self::origin(i.centre, [0.0; 3]));
            self.line(6, &format!("<mass value=\"{}\"/>", number(i.mass)));
            self.line(
                6,
                &format!(
                    "<inertia ixx=\"{}\" ixy=\"0\" ixz=\"0\" iyy=\"{}\" iyz=\"0\" izz=\"{}\"/>",
                    number(i.moments[0]),
                    number(i.moments[1]),
                    number(i.moments[2])
                ),
            );
            self.line(4, "</inertial>");
        }
        for part in parts {
            self.line(4, "<visual>");
            self.line(6, &Self::origin(part.xyz, part.rpy));
            self.line(6, &format!("<geometry>{}</geometry>", part.shape.xml()));
            self.line(6, &format!("<material name=\"{}\"/>", part.material));
            self.line(4, "</visual>");
        }
        for part in parts.iter().filter(|p| p.collides) {
            self.line(4, "<collision>");
            self.line(6, &Self::origin(part.xyz, part.rpy));
            self.line(6, &format!("<geometry>{}</geometry>", part.shape.xml()));
            self.line(4, "</collision>");
        }
        self.line(2, "</link>");
    }

    fn joint(&mut self, joint: &JointSpec) {
        self.line(
            2,
            &format!(
                "<joint name=\"{}\" type=\"{}\">",
                joint.name,
                joint.kind.urdf_type()
            ),
        );
        self.line(4, &format!("<parent link=\"{}\"/>", joint.parent));
        self.line(4, &format!("<child link=\"{}\"/>", joint.child));
        self.line(4, &Self::origin(vec3(&joint.xyz), joint.rpy));
        if let Some((lower, upper)) = joint.limits {
            self.line(4, &format!("<axis xyz=\"{}\"/>", triple(vec3(&joint.axis))));
            self.line(
                4,
                &format!(
                    "<limit lower=\"{}\" upper=\"{}\" effort=\"0\" velocity=\"0\"/>",
                    number(lower),
                    number(upper)
                ),
            );
        }
        self.line(2, "</joint>");
    }
}

/// Moments of a solid box of mass m about its centre.
fn box_moments(m: f64, [x, y, z]: [f64; 3]) -> [f64; 3] {
    [
        m * (y * y + z * z) / 12.0,
        m * (x * x + z * z) / 12.0,
        m * (x * x + y * y) / 12.0,
    ]
}

/// Moments of a solid cylinder (radius r, length h along z) of mass m about its centre.
fn cylinder_moments(m: f64, r: f64, h: f64) -> [f64; 3] {
    let across = m * (3.0 * r * r + h * h) / 12.0;
    [across, across, 0.5 * m * r * r]
}

fn header(model: &RobotModel) -> String {
    let g = model.geometry();
    let d = &model.params.dynamics;
    format!(
        r#"<!--
  The 3-PUU chest-compression robot of Li and Xu, generated from the model parameters by the
  cpr-description binary (nodes/cpr-description): do not edit, regenerate.

  Parameters (SI units): a = {a} m, b = {b} m, l = {l} m, alpha = {alpha} rad,
  twist = {twist} rad, S = {s} m, phi = {phi} rad; m_p = {mp} kg, m_s = {ms} kg,
  m_l = {ml} kg, p = {lead} m per revolution.

  A CLOSED CHAIN AS AN OPEN TREE. The robot is a parallel manipulator: base, three
  prismatic-universal-universal limbs and the platform form three kinematic loops, which URDF
  cannot express. This file is a tree that is honest about it:
    cpr_base -> rail_i (fixed) -> nut_i (prismatic, the actuated joint) -> leg_i_cross and
    leg_i (the nut's U joint as two revolute joints) for each limb i, and
    cpr_base -> platform_slide_x -> platform_slide_y -> platform (three prismatic joints
    platform_x, platform_y, platform_z: the platform of this translational manipulator only
    translates).
  The loops are closed by the values, not by the file: the legs end at the platform joints
  B_i = p + b_i only for the joint values the model computes (forward kinematics of the screw
  angles; nodes/cpr-description, LinkPoses). Moving one joint alone (e.g. with a joint state
  publisher GUI) breaks the chain. The platform U joints are not joints of this tree: the
  platform only translates, so their angles equal those of the nut U joints.

  Joints and their values:
    nut_i_displacement  d_i (m) along the rail, |d_i| <= S; the motor's screw angle is
                        screw_i = 2 pi d_i / p (eq 2 of the paper).
    leg_i_u1, leg_i_u2  the U-joint angles psi_1 (about the first axis, fixed to the nut) and
                        psi_2 (about the second axis, across the leg) as defined in
                        nodes/cpr-model/src/limits.rs; |psi| <= phi; zero at home.
    platform_x/y/z      p - p_home (m); the limits bound the reachable workspace.
  All joints are zero at home (nuts at mid stroke, p_home = (0, 0, {zhome}) m).
  effort and velocity are 0: the drive's limits are node parameters, not model parameters.

  Masses (Table II of the paper): each nut carries m_s, each leg m_l (a uniform rod), the
  platform m_p (disc and compression pad). The paper's dynamics lump each leg's mass half on
  its nut and half on the platform: m_s + m_l/2 per nut and m_p + 3 m_l/2 for the platform
  (Section V-A1); it neglects the legs' rotational inertia. The masses here add up to the same
  total. Shapes are display geometry sized from S; the paper gives no shapes.
-->
"#,
        a = number(g.base_radius),
        b = number(g.platform_radius),
        l = number(g.leg_length),
        alpha = number(g.rail_angle),
        twist = number(g.twist_angle),
        s = number(g.half_stroke),
        phi = number(g.ujoint_limit),
        mp = number(d.platform_mass),
        ms = number(d.nut_mass),
        ml = number(d.leg_mass),
        lead = number(d.screw_lead),
        zhome = number(model.home_position().z),
    )
}

/// The URDF text of a model and its tree.
pub fn write_urdf(model: &RobotModel, tree: &Tree) -> String {
    let g = model.geometry();
    let d = &model.params.dynamics;
    let sh = Shapes::of(model);
    let mut w = Writer {
        out: String::from("<?xml version=\"1.0\"?>\n"),
    };
    w.out.push_str(&header(model));
    w.line(0, "<robot name=\"cpr_3puu\">");
    for (name, rgba) in MATERIALS {
        w.line(
            2,
            &format!(
                "<material name=\"{name}\"><color rgba=\"{} {} {} {}\"/></material>",
                number(rgba[0]),
                number(rgba[1]),
                number(rgba[2]),
                number(rgba[3])
            ),
        );
    }

    w.line(
        2,
        "<!-- The base: a plate above the rails (fixed to the world). -->",
    );
    w.link(
        BASE_LINK,
        None,
        &[Part {
            shape: Shape::Cylinder(sh.base_radius, sh.base_thickness),
            xyz: [0.0, 0.0, sh.base_centre_z],
            rpy: [0.0; 3],
            material: "aluminium",
            collides: true,
        }],
    );

    let nut_size = [sh.nut_length, sh.nut_width, sh.nut_width];
    let pin = |material| Part {
        shape: Shape::Cylinder(sh.pin_radius, sh.pin_length),
        xyz: [0.0; 3],
        rpy: [0.0; 3],
        material,
        collides: false,
    };
    for i in 0..3 {
        w.line(
            2,
            &format!(
                "<!-- Limb {} at azimuth {} deg. -->",
                i + 1,
                number((crate::tree::limb_azimuth(i).to_degrees() * 1e6).round() / 1e6)
            ),
        );
        let rail_length = micrometres(sh.rail_high - sh.rail_low);
        w.link(
            RAIL_LINKS[i],
            None,
            &[Part {
                shape: Shape::Box([rail_length, sh.rail_width, sh.rail_width]),
                xyz: [
                    micrometres(0.5 * (sh.rail_high + sh.rail_low)),
                    0.0,
                    sh.carriage_offset,
                ],
                rpy: [0.0; 3],
                material: "steel",
                collides: true,
            }],
        );
        w.joint(&tree.fixed[i]);
        w.link(
            NUT_LINKS[i],
            Some(Inertial {
                mass: d.nut_mass,
                centre: [0.0, 0.0, sh.carriage_offset],
                moments: box_moments(d.nut_mass, nut_size),
            }),
            &[Part {
                shape: Shape::Box(nut_size),
                xyz: [0.0, 0.0, sh.carriage_offset],
                rpy: [0.0; 3],
                material: "brass",
                collides: true,
            }],
        );
        w.joint(&tree.moving[i]);
        w.line(
            2,
            "<!-- The U-joint cross: massless, its pin along the first axis (z). -->",
        );
        w.link(CROSS_LINKS[i], None, &[pin("black")]);
        w.joint(&tree.moving[3 + 2 * i]);
        let l = g.leg_length;
        let rod = cylinder_moments(d.leg_mass, sh.leg_radius, l);
        w.line(
            2,
            "<!-- The leg: x from C_i to B_i (length l), the second U-joint pin along z. -->",
        );
        w.link(
            LEG_LINKS[i],
            Some(Inertial {
                mass: d.leg_mass,
                centre: [0.5 * l, 0.0, 0.0],
                // The rod lies along x: its axial moment is about x.
                moments: [rod[2], rod[0], rod[1]],
            }),
            &[
                Part {
                    shape: Shape::Cylinder(sh.leg_radius, l),
                    xyz: [0.5 * l, 0.0, 0.0],
                    rpy: [0.0, FRAC_PI_2, 0.0],
                    material: "anodised_blue",
                    collides: true,
                },
                pin("black"),
            ],
        );
        w.joint(&tree.moving[4 + 2 * i]);
    }

    w.line(
        2,
        "<!-- The platform: three massless slides, then the platform at P. -->",
    );
    w.link(PLATFORM_SLIDE_LINKS[0], None, &[]);
    w.joint(&tree.moving[9]);
    w.link(PLATFORM_SLIDE_LINKS[1], None, &[]);
    w.joint(&tree.moving[10]);
    // Platform disc and pad of one uniform density carry m_p.
    let disc_volume = sh.platform_radius.powi(2) * sh.platform_thickness;
    let pad_volume = sh.pad_radius.powi(2) * sh.pad_height;
    let pad_z = micrometres(-0.5 * (sh.platform_thickness + sh.pad_height));
    let m_disc = d.platform_mass * disc_volume / (disc_volume + pad_volume);
    let m_pad = d.platform_mass - m_disc;
    let centre_z = m_pad * pad_z / d.platform_mass;
    let disc = cylinder_moments(m_disc, sh.platform_radius, sh.platform_thickness);
    let pad = cylinder_moments(m_pad, sh.pad_radius, sh.pad_height);
    let shift = m_disc * centre_z.powi(2) + m_pad * (pad_z - centre_z).powi(2);
    let mut parts = vec![
        Part {
            shape: Shape::Cylinder(sh.platform_radius, sh.platform_thickness),
            xyz: [0.0; 3],
            rpy: [0.0; 3],
            material: "aluminium",
            collides: true,
        },
        Part {
            shape: Shape::Cylinder(sh.pad_radius, sh.pad_height),
            xyz: [0.0, 0.0, pad_z],
            rpy: [0.0; 3],
            material: "pad_red",
            collides: true,
        },
    ];
    for limb in &model.limbs {
        parts.push(Part {
            shape: Shape::Sphere(sh.ball_radius),
            xyz: vec3(&limb.platform_offset),
            rpy: [0.0; 3],
            material: "black",
            collides: false,
        });
    }
    w.line(
        2,
        "<!-- Origin P; the pad hangs below the disc; the balls are the U joints B_i. -->",
    );
    w.link(
        PLATFORM_LINK,
        Some(Inertial {
            mass: d.platform_mass,
            centre: [0.0, 0.0, centre_z],
            moments: [
                disc[0] + pad[0] + shift,
                disc[1] + pad[1] + shift,
                disc[2] + pad[2],
            ],
        }),
        &parts,
    );
    w.joint(&tree.moving[11]);
    w.line(0, "</robot>");
    w.out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tree::{MOVING_JOINT_NAMES, RAIL_JOINTS};

    fn prototype_urdf() -> String {
        let model = RobotModel::prototype();
        write_urdf(&model, &Tree::new(&model).unwrap())
    }

    #[test]
    fn comments_hold_no_double_hyphen_which_xml_forbids() {
        let text = prototype_urdf();
        let mut rest = text.as_str();
        while let Some(start) = rest.find("<!--") {
            let end = rest[start + 4..].find("-->").expect("comment closed") + start + 4;
            assert!(
                !rest[start + 4..end].contains("--"),
                "{}",
                &rest[start..end]
            );
            rest = &rest[end + 3..];
        }
    }

    #[test]
    fn every_link_and_joint_is_declared_exactly_once() {
        let text = prototype_urdf();
        let links = [BASE_LINK, PLATFORM_LINK]
            .into_iter()
            .chain(RAIL_LINKS)
            .chain(NUT_LINKS)
            .chain(CROSS_LINKS)
            .chain(LEG_LINKS)
            .chain(PLATFORM_SLIDE_LINKS);
        for link in links {
            let declared = text.matches(&format!("<link name=\"{link}\"")).count();
            assert_eq!(declared, 1, "link {link}");
        }
        for joint in MOVING_JOINT_NAMES.into_iter().chain(RAIL_JOINTS) {
            let declared = text.matches(&format!("<joint name=\"{joint}\"")).count();
            assert_eq!(declared, 1, "joint {joint}");
        }
        assert_eq!(text.matches("<link ").count(), 16);
        assert_eq!(text.matches("<joint ").count(), 15);
    }

    #[test]
    fn numbers_read_back_as_the_same_f64() {
        for x in [
            0.1 + 0.2,
            -0.12449899597988731,
            1e-7,
            2.0943951023931953,
            -0.0,
        ] {
            let text = number(x);
            assert_eq!(text.parse::<f64>().unwrap(), x);
            assert!(!text.contains('e') && text != "-0", "{text}");
        }
    }

    #[test]
    fn the_nut_stroke_stays_clear_of_the_base_plate() {
        let model = RobotModel::prototype();
        let sh = Shapes::of(&model);
        let g = model.geometry();
        let (sa, ca) = g.rail_angle.sin_cos();
        // Highest corner of a carriage at d = S (its centre is carriage_offset along s_2i).
        let top = (g.half_stroke + 0.5 * sh.nut_length) * sa
            + (sh.carriage_offset + 0.5 * sh.nut_width) * ca;
        assert!(top < sh.base_centre_z - 0.5 * sh.base_thickness);
    }
}
