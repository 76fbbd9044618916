//! The hand model: URDF loading (both shared RH8D URDFs and our bundled ones), forward
//! kinematics against the maker's URDF and hand-computed poses, actuators, malformed models.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use tactile_core::hand::actuators::ACTUATOR_NAMES;
use tactile_core::hand::{
    ActuatorMap, ActuatorUnits, FINGERS, HandError, JointValues, Pose, RobotModel, SearchPath,
    forward,
};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

fn shared(rel: &str) -> Option<PathBuf> {
    let p = repo().join("../shared/data").join(rel);
    if p.is_file() {
        Some(p)
    } else {
        eprintln!("skipped: {} is absent", p.display());
        None
    }
}

fn load(path: &Path) -> RobotModel {
    RobotModel::load(path, &SearchPath::default()).unwrap()
}

/// A small deterministic generator (xorshift64*), so failures reproduce.
struct Rng(u64);

impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let u = (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }
}

/// Random values of the independent joints within their limits, by joint name.
fn random_config(model: &RobotModel, rng: &mut Rng) -> Vec<(String, f64)> {
    model
        .independent_joints()
        .into_iter()
        .map(|k| {
            let j = &model.joints[k];
            let (lo, hi) = j.limits.unwrap_or((-3.0, 3.0));
            (j.name.clone(), rng.uniform(lo, hi))
        })
        .collect()
}

fn values(
    model: &RobotModel,
    pairs: &[(String, f64)],
    rename: impl Fn(&str) -> String,
) -> JointValues {
    let mut v = JointValues::zero();
    for (name, q) in pairs {
        v.set(model, &rename(name), *q).unwrap();
    }
    v
}

fn tips(model: &RobotModel, v: &JointValues) -> Vec<[f64; 3]> {
    let poses = forward(model, v);
    FINGERS
        .iter()
        .map(|f| poses[f.fingertip_link(model).unwrap()].translation)
        .collect()
}

#[test]
fn both_shared_urdfs_load_and_animate() {
    let Some(official) = shared("rh8d-official/rh8d_right.urdf") else {
        return;
    };
    let model = load(&official);
    assert_eq!(model.links[model.root].name, "base_link");
    assert_eq!(
        model.independent_joints().len(),
        8,
        "the RH8D has 8 degrees of freedom"
    );
    let warning = model
        .mesh_warning()
        .expect("the maker's meshes are not shipped");
    assert!(warning.contains("forearm.stl"), "{warning}");
    ActuatorMap::for_model(&model).unwrap();

    let Some(nicol) = shared("rh8d-nicol/rh8d.urdf") else {
        return;
    };
    let model = load(&nicol);
    assert_eq!(model.links[model.root].name, "world");
    let mut rng = Rng(7);
    let zero = forward(&model, &JointValues::zero());
    let moved = forward(
        &model,
        &values(&model, &random_config(&model, &mut rng), str::to_owned),
    );
    let tip = model.link_index("r_Itip").unwrap();
    let d: f64 = (0..3)
        .map(|k| (zero[tip].translation[k] - moved[tip].translation[k]).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(d > 0.005, "moving the joints moves the index tip ({d} m)");
}

#[test]
fn bundled_hands_match_the_makers_kinematics_over_random_configurations() {
    let Some(official) = shared("rh8d-official/rh8d_right.urdf") else {
        return;
    };
    let official = load(&official);
    let right = load(&repo().join("assets/rh8d/rh8d_right.urdf"));
    let left = load(&repo().join("assets/rh8d/rh8d_left.urdf"));
    assert!(right.missing_meshes.is_empty() && left.missing_meshes.is_empty());
    let mut rng = Rng(0x5eed);
    let mut worst: f64 = 0.0;
    for _ in 0..1000 {
        let config = random_config(&official, &mut rng);
        let expected = tips(&official, &values(&official, &config, str::to_owned));
        let r = tips(&right, &values(&right, &config, str::to_owned));
        let l = tips(
            &left,
            &values(&left, &config, |n| n.replacen("r_", "l_", 1)),
        );
        for f in 0..5 {
            let e = expected[f];
            let mirrored = [-e[0], e[1], e[2]];
            for k in 0..3 {
                worst = worst
                    .max((r[f][k] - e[k]).abs())
                    .max((l[f][k] - mirrored[k]).abs());
            }
        }
    }
    assert!(worst < 1e-4, "worst fingertip difference {worst} m");
    eprintln!("worst fingertip difference over 1000 configurations: {worst:e} m");
}

#[test]
fn forward_kinematics_matches_hand_computed_poses() {
    let right = load(&repo().join("assets/rh8d/rh8d_right.urdf"));
    let zero = forward(&right, &JointValues::zero());
    // The wrist adduction joint sits 0.184 m along the forearm (base Z).
    let palm_axis = right.link_index("r_palm_axis").unwrap();
    assert_eq!(zero[palm_axis].translation, [0.0, 0.0, 0.184]);
    // Rotating the wrist by 90° about base Z turns every fingertip by 90° about Z.
    let mut v = JointValues::zero();
    v.set(
        &right,
        "r_wrist_rotation_joint",
        std::f64::consts::FRAC_PI_2,
    )
    .unwrap();
    let turned = tips(&right, &v);
    for (t0, t1) in tips(&right, &JointValues::zero()).iter().zip(&turned) {
        let expected = Pose::from_xyz_rpy([0.0; 3], [0.0, 0.0, std::f64::consts::FRAC_PI_2])
            .transform_point(*t0);
        for k in 0..3 {
            assert!((t1[k] - expected[k]).abs() < 1e-12);
        }
    }
    // A two-link arm: tip = (l1 cos a + l2 cos(a + b), l1 sin a + l2 sin(a + b), 0), with b a mimic.
    let urdf = r#"<robot name="arm">
      <link name="base"/><link name="a"/><link name="b"/><link name="tip"/>
      <joint name="j1" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>
        <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
      <joint name="j2" type="revolute"><origin xyz="0.3 0 0"/><parent link="a"/><child link="b"/>
        <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/>
        <mimic joint="j1" multiplier="0.5" offset="0.1"/></joint>
      <joint name="tipj" type="fixed"><origin xyz="0.2 0 0"/><parent link="b"/><child link="tip"/></joint>
    </robot>"#;
    let arm = RobotModel::parse(urdf, "arm", None, &SearchPath::default()).unwrap();
    let mut v = JointValues::zero();
    v.set(&arm, "j1", 0.8).unwrap();
    let tip = forward(&arm, &v)[arm.link_index("tip").unwrap()].translation;
    let (a, b) = (0.8f64, 0.5 * 0.8 + 0.1);
    let expected = [
        0.3 * a.cos() + 0.2 * (a + b).cos(),
        0.3 * a.sin() + 0.2 * (a + b).sin(),
        0.0,
    ];
    for k in 0..3 {
        assert!(
            (tip[k] - expected[k]).abs() < 1e-12,
            "{tip:?} vs {expected:?}"
        );
    }
    let e = v.set(&arm, "j2", 0.1).unwrap_err();
    assert_eq!(
        e,
        HandError::MimicJoint {
            joint: "j2".into(),
            leader: "j1".into()
        }
    );
    assert!(e.to_string().contains("mimics 'j1'"), "{e}");
    let e = v.set(&arm, "j1", 3.5).unwrap_err();
    assert!(
        matches!(&e, HandError::JointOutOfLimits { joint, value, .. } if joint == "j1" && *value == 3.5),
        "{e:?}"
    );
    assert!(e.to_string().contains("outside its limits"), "{e}");
}

#[test]
fn actuators_map_radians_degrees_and_ticks_onto_the_joints() {
    let right = load(&repo().join("assets/rh8d/rh8d_right.urdf"));
    let map = ActuatorMap::for_model(&right).unwrap();
    assert_eq!(map.actuators.len(), 8);
    assert_eq!(
        map.actuators.iter().map(|a| a.name).collect::<Vec<_>>(),
        ACTUATOR_NAMES
    );
    assert_eq!(map.find("36"), map.find("index_flexion"));
    let k = map.find("index_flexion").unwrap();
    let (lo, hi) = map.actuators[k].limits;
    assert_eq!(map.to_joint(k, 0.0, ActuatorUnits::Ticks).unwrap(), lo);
    assert_eq!(map.to_joint(k, 4095.0, ActuatorUnits::Ticks).unwrap(), hi);
    assert!(
        (map.to_joint(k, 2047.5, ActuatorUnits::Ticks).unwrap() - (lo + hi) / 2.0).abs() < 1e-12
    );
    assert!(
        (map.to_joint(k, 45.0, ActuatorUnits::Deg).unwrap() - 45f64.to_radians()).abs() < 1e-15
    );
    let e = map.to_joint(k, 4096.0, ActuatorUnits::Ticks).unwrap_err();
    assert!(
        matches!(
            e,
            HandError::TicksOutOfRange {
                bus_id: 36,
                ticks: 4096.0,
                max: 4095.0,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("outside 0..4095"), "{e}");
    let e = map.to_joint(k, 2.0, ActuatorUnits::Rad).unwrap_err();
    assert!(
        matches!(
            e,
            HandError::ActuatorOutOfLimits {
                actuator: "index_flexion",
                angle_rad: 2.0,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("limits"), "{e}");
    assert!(map.to_joint(k, f64::NAN, ActuatorUnits::Rad).is_err());
    let q = map.to_joint(k, 1234.0, ActuatorUnits::Ticks).unwrap();
    assert!((map.from_joint(k, q, ActuatorUnits::Ticks) - 1234.0).abs() < 1e-9);
    // Ring + little share actuator 38.
    let v = map
        .joint_values(
            &right,
            &[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
            ActuatorUnits::Rad,
        )
        .unwrap();
    let poses = forward(&right, &v);
    let zero = forward(&right, &JointValues::zero());
    let moved = |name: &str| {
        let l = right.link_index(name).unwrap();
        (0..3).any(|c| (poses[l].translation[c] - zero[l].translation[c]).abs() > 1e-3)
    };
    assert!(
        moved("r_ring_fingertip") && moved("r_little_fingertip") && !moved("r_index_fingertip")
    );
}

#[test]
fn malformed_urdfs_are_refused_with_a_reason() {
    let link = |n: &str| format!("<link name=\"{n}\"/>");
    let joint = |n: &str, p: &str, c: &str, extra: &str| {
        format!(
            "<joint name=\"{n}\" type=\"revolute\"><parent link=\"{p}\"/><child link=\"{c}\"/><axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/>{extra}</joint>"
        )
    };
    let robot = |body: String| format!("<robot name=\"bad\">{body}</robot>");
    let cases = [
        (
            robot(format!(
                "{}{}{}{}",
                link("a"),
                link("b"),
                joint("j1", "a", "b", ""),
                joint("j2", "b", "a", "")
            )),
            "cycle",
        ),
        (
            robot(format!("{}{}", link("a"), joint("j1", "ghost", "a", ""))),
            "parent link 'ghost' does not exist",
        ),
        (
            robot(format!("{}{}", link("a"), link("a"))),
            "two links are named 'a'",
        ),
        (
            robot(format!(
                "{}{}{}{}{}",
                link("a"),
                link("b"),
                link("c"),
                joint("j", "a", "b", ""),
                joint("j", "a", "c", "")
            )),
            "two joints are named 'j'",
        ),
        (robot(format!("{}{}", link("a"), link("b"))), "2 roots"),
        (
            robot(format!(
                "{}{}{}{}{}",
                link("a"),
                link("b"),
                link("c"),
                joint("j1", "a", "b", "<mimic joint=\"j2\"/>"),
                joint("j2", "a", "c", "<mimic joint=\"j1\"/>")
            )),
            "never reaches an independent joint",
        ),
        (
            robot(format!(
                "{}{}{}",
                link("a"),
                link("b"),
                joint("j1", "a", "b", "<mimic joint=\"nope\"/>")
            )),
            "does not exist",
        ),
        (
            robot(format!(
                "{}{}<joint name=\"j\" type=\"revolute\"><parent link=\"a\"/><child link=\"b\"/><axis xyz=\"0 0 0\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint>",
                link("a"),
                link("b")
            )),
            "axis is zero",
        ),
        (
            robot(format!(
                "{}{}<joint name=\"j\" type=\"floating\"><parent link=\"a\"/><child link=\"b\"/></joint>",
                link("a"),
                link("b")
            )),
            "not supported",
        ),
        (
            robot(format!("{}{}", link("a"), joint("j", "a", "a", ""))),
            "its own parent",
        ),
        (
            "<robot name=\"x\"><link name=\"a\">".to_owned(),
            "not a valid URDF",
        ),
        (robot(String::new()), "no links"),
        (
            "<robot name=\"g\" xmlns:xacro=\"http://www.ros.org/wiki/xacro\"><xacro:include filename=\"g.xacro\"/><xacro:gripper prefix=\"\"/></robot>".to_owned(),
            "this is a xacro file",
        ),
    ];
    for (text, expected) in cases {
        let err = RobotModel::parse(&text, "bad.urdf", None, &SearchPath::default())
            .expect_err(expected)
            .to_string();
        assert!(
            err.starts_with("bad.urdf: ") && err.contains(expected),
            "{err} (expected '{expected}')"
        );
    }
}

#[test]
fn meshes_resolve_through_package_roots_and_relative_paths() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("pkgs/my_robot/meshes")).unwrap();
    std::fs::write(
        dir.path().join("pkgs/my_robot/meshes/a.stl"),
        b"solid a\nendsolid a\n",
    )
    .unwrap();
    std::fs::write(dir.path().join("b.obj"), b"v 0 0 0\n").unwrap();
    let urdf = r#"<robot name="m"><link name="l">
        <visual><geometry><mesh filename="package://my_robot/meshes/a.stl"/></geometry></visual>
        <visual><geometry><mesh filename="b.obj" scale="0.001 0.001 0.001"/></geometry></visual>
        <visual><geometry><mesh filename="package://elsewhere/c.dae"/></geometry></visual>
      </link></robot>"#;
    let search = SearchPath {
        package_roots: vec![dir.path().join("pkgs")],
    };
    let model = RobotModel::parse(urdf, "m.urdf", Some(dir.path()), &search).unwrap();
    assert_eq!(
        model.missing_meshes,
        vec!["package://elsewhere/c.dae".to_owned()]
    );
    let warning = model.mesh_warning().unwrap();
    assert!(
        warning.starts_with("1 mesh file(s) not found") && warning.contains("c.dae"),
        "{warning}"
    );
}

#[test]
fn the_nicol_description_binds_the_actuators_with_the_makers_couplings() {
    let (Some(official), Some(nicol)) = (
        shared("rh8d-official/rh8d_right.urdf"),
        shared("rh8d-nicol/rh8d.urdf"),
    ) else {
        return;
    };
    let (official, nicol) = (load(&official), load(&nicol));
    ActuatorMap::for_model(&official).unwrap();
    let nm = ActuatorMap::for_model(&nicol).unwrap();
    // The NICOL description leaves the wrist rotation to the arm.
    assert!(nm.actuators[0].joint.is_none());
    assert_eq!(
        nm.actuators[7].followers.len(),
        5,
        "ring drives ring and little"
    );
    for f in FINGERS {
        assert!(f.fingertip_link(&nicol).is_some(), "{f:?}");
    }
    // The couplings are spelt out as joints: they follow the maker's <mimic> ratios.
    let mut acts = [0.0, 0.1, -0.2, 0.3, 0.4, 0.5, 0.6, 0.7];
    let v = nm.joint_values(&nicol, &acts, ActuatorUnits::Rad).unwrap();
    let q = |name: &str| v.get(nicol.joint_index(name).unwrap());
    assert_eq!(q("joint7"), 0.1);
    assert_eq!(q("joint8"), -0.2);
    assert_eq!(q("jointT0"), 0.3);
    assert_eq!(q("jointT1"), 0.4);
    assert!((q("jointT2") - 0.4 * 1.9625).abs() < 1e-12);
    assert!((q("jointT3") - 0.2).abs() < 1e-12);
    assert!((q("jointI3") - 0.5 * 0.6369426751592356).abs() < 1e-12);
    assert_eq!(q("jointL1"), 0.7);
    assert_eq!(q("jointL2"), 0.7);
    // A follower past its own limit stops there.
    acts[4] = 1.0;
    let v = nm.joint_values(&nicol, &acts, ActuatorUnits::Rad).unwrap();
    assert_eq!(v.get(nicol.joint_index("jointT2").unwrap()), 1.57);

    // Each finger actuator moves its own fingertips and no others.
    let tips_at = |acts: &[f64]| {
        tips(
            &nicol,
            &nm.joint_values(&nicol, acts, ActuatorUnits::Rad).unwrap(),
        )
    };
    let rest = [0.0; 8];
    let base = tips_at(&rest);
    for (k, moved) in [(4, vec![0]), (5, vec![1]), (6, vec![2]), (7, vec![3, 4])] {
        let mut a = rest;
        a[k] = 1.0;
        let t = tips_at(&a);
        for f in 0..5 {
            let d = (0..3)
                .map(|c| (t[f][c] - base[f][c]).powi(2))
                .sum::<f64>()
                .sqrt();
            if moved.contains(&f) {
                assert!(d > 0.01, "actuator {k} moves finger {f} by {d} m");
            } else {
                assert!(
                    d < 1e-12,
                    "actuator {k} leaves finger {f} alone, moved {d} m"
                );
            }
        }
    }
    // The wrist rotation, absent here, moves nothing.
    let mut a = rest;
    a[0] = 0.5;
    assert_eq!(tips_at(&a), base);
}

/// The maker's URDF with every link and joint renamed (joints after their child links, as
/// another lab names them) and, for `mirror`, reflected through the XZ plane into a left hand:
/// origins (x, −y, z) with roll and yaw negated, joint axes (−x, y, −z).
fn renamed_and_mirrored(text: &str, mirror: bool) -> String {
    let names = |tag: &str| -> Vec<String> {
        text.split(&format!("<{tag} name=\""))
            .skip(1)
            .filter_map(|rest| rest.split('"').next().map(str::to_owned))
            .collect()
    };
    let links = names("link");
    let joints = names("joint");
    let mut out = text.to_owned();
    for (k, link) in links.iter().enumerate() {
        out = out.replace(&format!("\"{link}\""), &format!("\"part{k}\""));
    }
    for joint in &joints {
        // A joint is named after its child link.
        let block = &text[text.find(&format!("<joint name=\"{joint}\"")).unwrap()..];
        let child = block.split("<child link=\"").nth(1).unwrap();
        let child = child.split('"').next().unwrap();
        let k = links.iter().position(|l| l == child).unwrap();
        out = out.replace(&format!("\"{joint}\""), &format!("\"part{k}_motion\""));
    }
    if !mirror {
        return out;
    }
    let triple = |s: &str| -> [f64; 3] {
        let v: Vec<f64> = s.split_whitespace().map(|w| w.parse().unwrap()).collect();
        [v[0], v[1], v[2]]
    };
    let map_attr = |tag: &str, attr: &str, f: &dyn Fn([f64; 3]) -> [f64; 3]| -> String {
        match tag.split_once(&format!("{attr}=\"")) {
            Some((before, rest)) => {
                let (value, after) = rest.split_once('"').unwrap();
                let [a, b, c] = f(triple(value));
                format!("{before}{attr}=\"{a} {b} {c}\"{after}")
            }
            None => tag.to_owned(),
        }
    };
    let tags: Vec<String> = out
        .split('<')
        .map(|tag| {
            if tag.starts_with("origin") {
                let t = map_attr(tag, "xyz", &|[x, y, z]| [x, -y, z]);
                map_attr(&t, "rpy", &|[r, p, y]| [-r, p, -y])
            } else if tag.starts_with("axis") {
                map_attr(tag, "xyz", &|[x, y, z]| [-x, y, -z])
            } else {
                tag.to_owned()
            }
        })
        .collect();
    tags.join("<")
}

#[test]
fn an_rh8d_with_other_names_binds_the_actuators_by_its_structure_either_hand() {
    let Some(path) = shared("rh8d-official/rh8d_right.urdf") else {
        return;
    };
    let text = std::fs::read_to_string(&path).unwrap();
    let official = load(&path);
    let om = ActuatorMap::for_model(&official).unwrap();
    let parse = |t: &str| RobotModel::parse(t, "other.urdf", None, &SearchPath::default()).unwrap();
    let mut rng = Rng(0x5eed_cafe);
    for mirror in [false, true] {
        let other = parse(&renamed_and_mirrored(&text, mirror));
        assert!(other.joints.iter().all(|j| j.name.starts_with("part")));
        assert_eq!(
            other.joints.iter().filter(|j| j.mimic.is_some()).count(),
            11
        );
        let map = ActuatorMap::for_model(&other).unwrap();
        assert_eq!(map.fingertips.len(), 5);
        for (a, b) in map.actuators.iter().zip(&om.actuators) {
            assert_eq!((a.bus_id, a.name, a.limits), (b.bus_id, b.name, b.limits));
        }
        // Every finger's tip goes where the maker's goes (reflected for the left hand), over
        // random actuator values.
        for _ in 0..50 {
            let acts: Vec<f64> = om
                .actuators
                .iter()
                .map(|a| rng.uniform(a.limits.0, a.limits.1))
                .collect();
            let po = forward(
                &official,
                &om.joint_values(&official, &acts, ActuatorUnits::Rad)
                    .unwrap(),
            );
            let pm = forward(
                &other,
                &map.joint_values(&other, &acts, ActuatorUnits::Rad).unwrap(),
            );
            for f in FINGERS {
                let want = po[om.fingertip(f).unwrap()].translation;
                let want = if mirror {
                    [want[0], -want[1], want[2]]
                } else {
                    want
                };
                let got = pm[map.fingertip(f).unwrap()].translation;
                for k in 0..3 {
                    assert!(
                        (got[k] - want[k]).abs() < 1e-9,
                        "mirror {mirror}, {f:?}: {got:?} vs {want:?}"
                    );
                }
            }
        }
    }
}

#[test]
fn a_model_that_is_not_an_rh8d_says_what_each_binding_found() {
    let urdf = r#"<robot name="arm"><link name="a"/><link name="b"/>
        <joint name="j" type="revolute"><parent link="a"/><child link="b"/>
        <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"#;
    let model = RobotModel::parse(urdf, "arm.urdf", None, &SearchPath::default()).unwrap();
    let e = ActuatorMap::for_model(&model).unwrap_err().to_string();
    assert!(
        e.contains("19 revolute joints expected, the model has 1"),
        "{e}"
    );
}
