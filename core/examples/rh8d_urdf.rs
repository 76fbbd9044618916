//! Writes `assets/rh8d/rh8d_right.urdf` and `rh8d_left.urdf`: the RH8D's kinematics (joint
//! origins, axes, limits, mimic couplings, fingertip frames) read from the maker's URDF, with our
//! own geometry, and the left hand as the mirror image (x → −x in every frame).
//!
//! Two sets of geometry: the collisions are simple primitives (the fingertip spheres are the pads
//! the contact search uses); the visuals are shaped after the hand, from the maker's link lengths
//! and joint origins: capsule phalanges with rounded knuckles, a palm slab in the hand's outline
//! with rounded sides and knuckle line, the thumb's base, a wrist and a forearm that tapers
//! towards it.
//!
//! `cargo run -p tactile-core --example rh8d_urdf -- ../shared/data/rh8d-official/rh8d_right.urdf assets/rh8d`
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::fmt::Write as _;
use std::path::Path;

use tactile_core::hand::Pose;

/// Our collision geometry per link suffix, in the link frame: (shape, xyz, rpy); the fingertip
/// pads are the spheres the contact search uses.
fn geometry(link: &str) -> Vec<(String, [f64; 3], [f64; 3])> {
    let h = std::f64::consts::FRAC_PI_2;
    let cyl = |r: f64, l: f64| format!("<cylinder radius=\"{r}\" length=\"{l}\"/>");
    let sph = |r: f64| format!("<sphere radius=\"{r}\"/>");
    let bx = |x: f64, y: f64, z: f64| format!("<box size=\"{x} {y} {z}\"/>");
    let suffix = link.split_once('_').map_or(link, |(_, s)| s);
    match suffix {
        "forearm" => vec![(cyl(0.028, 0.17), [0.0, 0.0, 0.095], [0.0; 3])],
        "palm_axis" => vec![(sph(0.014), [0.0; 3], [0.0; 3])],
        "palm" => vec![(bx(0.03, 0.084, 0.09), [-0.004, 0.042, 0.0], [0.0; 3])],
        "thumb_base" => vec![(sph(0.011), [0.0, -0.004, 0.004], [0.0; 3])],
        "thumb_proximal" | "thumb_medial" => vec![
            (cyl(0.0074, 0.016), [0.0, -0.0105, 0.0], [h, 0.0, 0.0]),
            (sph(0.0074), [0.0, -0.002, 0.0], [0.0; 3]),
        ],
        s if s.ends_with("_proximal") || s.ends_with("_medial") => vec![
            (cyl(0.008, 0.0162), [0.0, -0.0115, 0.0], [h, 0.0, 0.0]),
            (sph(0.008), [0.0, -0.0036, 0.0], [0.0; 3]),
        ],
        s if s.ends_with("_distal") => vec![
            (cyl(0.0075, 0.012), [0.002, -0.007, 0.0], [h, 0.0, 0.0]),
            (sph(0.0075), [0.0, -0.001, 0.0], [0.0; 3]),
        ],
        s if s.ends_with("_fingertip") => vec![(sph(0.0075), [0.0; 3], [0.0; 3])],
        _ => Vec::new(),
    }
}

/// Our visual geometry per link suffix, in the link frame: (shape, xyz, rpy). Phalanges run
/// along −y in their link frames (the next joint is 25.9 mm down −y for the fingers, 21.6 mm for
/// the thumb); the palm's frame has the fingers along +y and its thickness along x.
fn visual(link: &str) -> Vec<(String, [f64; 3], [f64; 3])> {
    let h = std::f64::consts::FRAC_PI_2;
    let cap = |r: f64, l: f64| format!("<capsule radius=\"{r}\" length=\"{l}\"/>");
    let cyl = |r: f64, l: f64| format!("<cylinder radius=\"{r}\" length=\"{l}\"/>");
    let sph = |r: f64| format!("<sphere radius=\"{r}\"/>");
    let bx = |x: f64, y: f64, z: f64| format!("<box size=\"{x} {y} {z}\"/>");
    // Along y: a capsule's axis is its z, turned onto y.
    let along_y = [h, 0.0, 0.0];
    let suffix = link.split_once('_').map_or(link, |(_, s)| s);
    match suffix {
        // Wider at the elbow end, narrowing towards the wrist.
        "forearm" => (0..6)
            .map(|k| {
                let f = f64::from(k) / 5.0;
                let length = 0.155 / 6.0;
                let z = 0.01 + length * (f64::from(k) + 0.5);
                (cyl(0.033 - 0.007 * f, length), [0.0, 0.0, z], [0.0; 3])
            })
            .collect(),
        "palm_axis" => vec![(sph(0.019), [0.0; 3], [0.0; 3])],
        // A slab 26 mm thick with rounded sides, a rounded knuckle line and a rounded heel, in
        // the hand's outline: straight on the thumb's side, where the thumb's base sits, and
        // narrowing from the little finger's knuckle (z = −36 mm) to the heel (z = −26 mm).
        "palm" => {
            let taper = (0.010f64 / 0.070).atan();
            let side = 0.070f64.hypot(0.010);
            vec![
                (bx(0.026, 0.07, 0.058), [-0.004, 0.043, 0.003], [0.0; 3]),
                (
                    bx(0.026, side, 0.011),
                    [-0.004, 0.043, -0.0255],
                    [-taper, 0.0, 0.0],
                ),
                (cap(0.013, 0.07), [-0.004, 0.043, 0.032], along_y),
                (
                    cap(0.013, side),
                    [-0.004, 0.043, -0.031],
                    [h - taper, 0.0, 0.0],
                ),
                (cap(0.013, 0.068), [-0.004, 0.078, -0.002], [0.0; 3]),
                (cap(0.013, 0.058), [-0.004, 0.008, 0.003], [0.0; 3]),
            ]
        }
        "thumb_base" => vec![
            (sph(0.0125), [0.0, -0.004, 0.004], [0.0; 3]),
            (cap(0.0095, 0.008), [0.0, -0.006, 0.012], [0.0; 3]),
        ],
        "thumb_proximal" | "thumb_medial" => vec![
            (sph(0.0086), [0.0; 3], [0.0; 3]),
            (cap(0.0078, 0.0075), [0.0, -0.0108, 0.0], along_y),
        ],
        s if s.ends_with("_proximal") || s.ends_with("_medial") => vec![
            (sph(0.0092), [0.0; 3], [0.0; 3]),
            (cap(0.0084, 0.0095), [0.0, -0.0129, 0.0], along_y),
        ],
        s if s.ends_with("_distal") => vec![
            (sph(0.0086), [0.0; 3], [0.0; 3]),
            (cap(0.0079, 0.006), [0.002, -0.0085, 0.0], along_y),
        ],
        s if s.ends_with("_fingertip") => vec![(sph(0.0075), [0.0; 3], [0.0; 3])],
        _ => Vec::new(),
    }
}

/// The mirror image of an origin (x → −x): S·R·S and S·t.
fn mirror(xyz: [f64; 3], rpy: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let p = Pose::from_xyz_rpy(xyz, rpy);
    let s = [-1.0, 1.0, 1.0];
    let rotation = std::array::from_fn(|i| std::array::from_fn(|j| s[i] * p.rotation[i][j] * s[j]));
    let m = Pose {
        rotation,
        translation: [-xyz[0], xyz[1], xyz[2]],
    };
    (m.translation, m.rpy())
}

fn v3(v: [f64; 3]) -> String {
    // `+ 0.0` turns −0 into 0.
    format!("{} {} {}", v[0] + 0.0, v[1] + 0.0, v[2] + 0.0)
}

fn write(robot: &urdf_rs::Robot, left: bool) -> String {
    let rename = |n: &str| {
        if left {
            n.strip_prefix("r_")
                .map_or(n.to_owned(), |s| format!("l_{s}"))
        } else {
            n.to_owned()
        }
    };
    let place = |xyz: [f64; 3], rpy: [f64; 3]| if left { mirror(xyz, rpy) } else { (xyz, rpy) };
    let side = if left { "left" } else { "right" };
    let mut out = String::new();
    writeln!(out, "<?xml version=\"1.0\"?>").unwrap();
    writeln!(
        out,
        "<!-- Seed Robotics RH8D, {side} hand, for the Pseudo-Tactile Workbench."
    )
    .unwrap();
    writeln!(out, "     Kinematics (joint origins, axes, limits, mimic couplings, fingertip frames) from the maker's").unwrap();
    writeln!(
        out,
        "     rh8d_right.urdf (MIT){}; geometry: our own, shaped after the hand.",
        if left { ", mirrored x -> -x" } else { "" }
    )
    .unwrap();
    writeln!(
        out,
        "     Generated by core/examples/rh8d_urdf.rs. Base frame = the wrist. -->"
    )
    .unwrap();
    writeln!(out, "<robot name=\"rh8d_{side}\">").unwrap();
    for link in &robot.links {
        let name = rename(&link.name);
        let (visuals, collisions) = (visual(&link.name), geometry(&link.name));
        if visuals.is_empty() && collisions.is_empty() {
            writeln!(out, "  <link name=\"{name}\"/>").unwrap();
            continue;
        }
        writeln!(out, "  <link name=\"{name}\">").unwrap();
        for (tag, shapes) in [("visual", &visuals), ("collision", &collisions)] {
            for (shape, xyz, rpy) in shapes {
                let (xyz, rpy) = place(*xyz, *rpy);
                writeln!(out, "    <{tag}><origin xyz=\"{}\" rpy=\"{}\"/><geometry>{shape}</geometry></{tag}>", v3(xyz), v3(rpy)).unwrap();
            }
        }
        writeln!(out, "  </link>").unwrap();
    }
    for j in &robot.joints {
        let kind = match j.joint_type {
            urdf_rs::JointType::Revolute => "revolute",
            urdf_rs::JointType::Continuous => "continuous",
            urdf_rs::JointType::Prismatic => "prismatic",
            urdf_rs::JointType::Fixed => "fixed",
            _ => panic!("unexpected joint type in the RH8D"),
        };
        let (xyz, rpy) = place(j.origin.xyz.0, j.origin.rpy.0);
        writeln!(
            out,
            "  <joint name=\"{}\" type=\"{kind}\">",
            rename(&j.name)
        )
        .unwrap();
        writeln!(out, "    <origin xyz=\"{}\" rpy=\"{}\"/>", v3(xyz), v3(rpy)).unwrap();
        writeln!(out, "    <parent link=\"{}\"/>", rename(&j.parent.link)).unwrap();
        writeln!(out, "    <child link=\"{}\"/>", rename(&j.child.link)).unwrap();
        if kind != "fixed" {
            let a = j.axis.xyz.0;
            // A mirrored rotation turns about −S·a.
            let a = if left { [a[0], -a[1], -a[2]] } else { a };
            writeln!(out, "    <axis xyz=\"{}\"/>", v3(a)).unwrap();
            writeln!(
                out,
                "    <limit lower=\"{}\" upper=\"{}\" effort=\"{}\" velocity=\"{}\"/>",
                j.limit.lower, j.limit.upper, j.limit.effort, j.limit.velocity
            )
            .unwrap();
        }
        if let Some(m) = &j.mimic {
            writeln!(
                out,
                "    <mimic joint=\"{}\" multiplier=\"{}\" offset=\"{}\"/>",
                rename(&m.joint),
                m.multiplier.unwrap_or(1.0),
                m.offset.unwrap_or(0.0)
            )
            .unwrap();
        }
        writeln!(out, "  </joint>").unwrap();
    }
    writeln!(out, "</robot>").unwrap();
    out
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (source, dir) = match args.as_slice() {
        [_, s, d] => (Path::new(s), Path::new(d)),
        _ => {
            eprintln!("usage: rh8d_urdf OFFICIAL_URDF OUT_DIR");
            std::process::exit(2);
        }
    };
    let robot = urdf_rs::read_file(source).expect("the official URDF");
    for (left, name) in [(false, "rh8d_right.urdf"), (true, "rh8d_left.urdf")] {
        let path = dir.join(name);
        tactile_core::io::atomic::write(&path, write(&robot, left).as_bytes()).expect("write");
        println!("wrote {}", path.display());
    }
}
