//! A robot model from URDF (via urdf-rs): links, joints, mimic couplings, limits, geometry.
//!
//! Works for any robot, not just the RH8D. The model is checked on load: one root, every joint's
//! parent and child exist, no link has two parents, no cycles, unique names, mimic sources exist
//! and mimic chains end, axes are non-zero and every number is finite.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::error::{HandError, UrdfProblem};
use super::pose::Pose;
use crate::error::Error;

/// How a joint moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis, within limits.
    Revolute,
    /// Rotation about the axis, unlimited.
    Continuous,
    /// Translation along the axis, within limits.
    Prismatic,
    /// No motion.
    Fixed,
}

/// Geometry of a visual or collision element, in the link's frame (after `origin`).
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A box with these full side lengths, metres.
    Box {
        /// Side lengths along x, y, z.
        size_m: [f64; 3],
    },
    /// A cylinder along the local Z axis, centred.
    Cylinder {
        /// Radius.
        radius_m: f64,
        /// Full length.
        length_m: f64,
    },
    /// A sphere.
    Sphere {
        /// Radius.
        radius_m: f64,
    },
    /// A capsule along Z (URDF 1.2).
    Capsule {
        /// Radius.
        radius_m: f64,
        /// Length of the cylindrical part.
        length_m: f64,
    },
    /// A mesh file (resolved path, or `None` when it could not be found) with its scale.
    Mesh {
        /// The filename as written in the URDF.
        filename: String,
        /// Where it was found.
        resolved: Option<PathBuf>,
        /// Per-axis scale.
        scale: [f64; 3],
    },
}

/// A visual or collision element.
#[derive(Debug, Clone, PartialEq)]
pub struct Geometry {
    /// `T_link_geometry`.
    pub origin: Pose,
    /// The shape.
    pub shape: Shape,
}

/// A link.
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    /// Name, unique in the model.
    pub name: String,
    /// What is drawn.
    pub visuals: Vec<Geometry>,
    /// What collides.
    pub collisions: Vec<Geometry>,
}

/// `value = multiplier · source + offset`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mimic {
    /// Index of the independent joint it follows (chains are resolved on load).
    pub source: usize,
    /// Multiplier.
    pub multiplier: f64,
    /// Offset, radians or metres.
    pub offset: f64,
}

/// A joint.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// Name, unique in the model.
    pub name: String,
    /// How it moves.
    pub kind: JointKind,
    /// Parent link index.
    pub parent: usize,
    /// Child link index.
    pub child: usize,
    /// `T_parent_joint` at zero.
    pub origin: Pose,
    /// Unit axis in the joint frame.
    pub axis: [f64; 3],
    /// Lower and upper limit (radians or metres), for revolute and prismatic joints.
    pub limits: Option<(f64, f64)>,
    /// Set when this joint follows another.
    pub mimic: Option<Mimic>,
}

impl Joint {
    /// True for joints that move and are not mimics: the model's degrees of freedom.
    pub fn is_independent(&self) -> bool {
        self.kind != JointKind::Fixed && self.mimic.is_none()
    }
}

/// A loaded, checked robot model.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotModel {
    /// The robot's name.
    pub name: String,
    /// Links; index 0 is not necessarily the root, see [`RobotModel::root`].
    pub links: Vec<Link>,
    /// Joints in an order where every joint comes after the one that moves its parent.
    pub joints: Vec<Joint>,
    /// Index of the root link (the base frame).
    pub root: usize,
    /// Mesh files that were referenced but not found.
    pub missing_meshes: Vec<String>,
}

/// Where `package://` URIs are looked up, besides `ROS_PACKAGE_PATH`.
#[derive(Debug, Clone, Default)]
pub struct SearchPath {
    /// Folders that contain packages (`<dir>/<package>/…`).
    pub package_roots: Vec<PathBuf>,
}

/// Finiteness check with a message naming the element.
fn finite(values: &[f64], what: &str) -> Result<(), UrdfProblem> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(UrdfProblem::NonFinite {
            element: what.to_owned(),
        })
    }
}

fn pose_of(p: &urdf_rs::Pose, what: &str) -> Result<Pose, UrdfProblem> {
    finite(&p.xyz.0, what)?;
    finite(&p.rpy.0, what)?;
    Ok(Pose::from_xyz_rpy(p.xyz.0, p.rpy.0))
}

fn resolve_mesh(filename: &str, urdf_dir: Option<&Path>, search: &SearchPath) -> Option<PathBuf> {
    if let Some(rest) = filename.strip_prefix("package://") {
        let (package, inner) = rest.split_once('/')?;
        let mut roots = search.package_roots.clone();
        if let Some(ros) = std::env::var_os("ROS_PACKAGE_PATH") {
            roots.extend(std::env::split_paths(&ros));
        }
        // A URDF inside its own package (…/<package>/urdf/x.urdf) resolves against that package.
        if let Some(dir) = urdf_dir {
            roots.extend(dir.ancestors().skip(1).map(Path::to_path_buf));
        }
        return roots
            .iter()
            .map(|r| r.join(package).join(inner))
            .find(|p| p.is_file());
    }
    let path = filename.strip_prefix("file://").unwrap_or(filename);
    let p = Path::new(path);
    let candidate = if p.is_absolute() {
        p.to_path_buf()
    } else {
        urdf_dir?.join(p)
    };
    candidate.is_file().then_some(candidate)
}

impl RobotModel {
    /// Loads and checks a URDF file; meshes resolve against its folder and `search`.
    pub fn load(path: &Path, search: &SearchPath) -> Result<RobotModel, Error> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        RobotModel::parse(&text, &path.display().to_string(), path.parent(), search)
    }

    /// Parses and checks URDF text; `source_name` names it in errors.
    pub fn parse(
        text: &str,
        source_name: &str,
        urdf_dir: Option<&Path>,
        search: &SearchPath,
    ) -> Result<RobotModel, Error> {
        let err = |problem: UrdfProblem| Error::Hand {
            source_name: source_name.to_owned(),
            problem: HandError::Urdf(problem),
        };
        // xacro files declare the namespace and use its macros; urdf-rs would read them as a
        // robot without links.
        if text.contains("xmlns:xacro") || text.contains("<xacro:") {
            return Err(err(UrdfProblem::Xacro));
        }
        let robot = urdf_rs::read_from_string(text)
            .map_err(|e| err(UrdfProblem::Invalid(e.to_string())))?;
        RobotModel::from_urdf(&robot, urdf_dir, search).map_err(err)
    }

    fn from_urdf(
        robot: &urdf_rs::Robot,
        urdf_dir: Option<&Path>,
        search: &SearchPath,
    ) -> Result<RobotModel, UrdfProblem> {
        if robot.links.is_empty() {
            return Err(UrdfProblem::NoLinks);
        }
        let mut link_index = HashMap::new();
        let mut missing_meshes = Vec::new();
        let mut links = Vec::with_capacity(robot.links.len());
        for (i, l) in robot.links.iter().enumerate() {
            if link_index.insert(l.name.clone(), i).is_some() {
                return Err(UrdfProblem::DuplicateLink {
                    link: l.name.clone(),
                });
            }
            let mut convert = |origin: &urdf_rs::Pose,
                               geometry: &urdf_rs::Geometry,
                               what: &str|
             -> Result<Geometry, UrdfProblem> {
                let what = format!("{what} of link '{}'", l.name);
                let origin = pose_of(origin, &what)?;
                let positive = |v: f64, quantity: &'static str| {
                    if v.is_finite() && v >= 0.0 {
                        Ok(v)
                    } else {
                        Err(UrdfProblem::BadSize {
                            element: what.clone(),
                            quantity,
                            value: v,
                        })
                    }
                };
                let shape = match geometry {
                    urdf_rs::Geometry::Box { size } => {
                        for v in size.0 {
                            positive(v, "box size")?;
                        }
                        Shape::Box { size_m: size.0 }
                    }
                    urdf_rs::Geometry::Cylinder { radius, length } => Shape::Cylinder {
                        radius_m: positive(*radius, "radius")?,
                        length_m: positive(*length, "length")?,
                    },
                    urdf_rs::Geometry::Capsule { radius, length } => Shape::Capsule {
                        radius_m: positive(*radius, "radius")?,
                        length_m: positive(*length, "length")?,
                    },
                    urdf_rs::Geometry::Sphere { radius } => Shape::Sphere {
                        radius_m: positive(*radius, "radius")?,
                    },
                    urdf_rs::Geometry::Mesh { filename, scale } => {
                        let scale = scale.as_ref().map_or([1.0; 3], |s| s.0);
                        finite(&scale, &what)?;
                        let resolved = resolve_mesh(filename, urdf_dir, search);
                        if resolved.is_none() && !missing_meshes.contains(filename) {
                            missing_meshes.push(filename.clone());
                        }
                        Shape::Mesh {
                            filename: filename.clone(),
                            resolved,
                            scale,
                        }
                    }
                };
                Ok(Geometry { origin, shape })
            };
            let visuals = l
                .visual
                .iter()
                .map(|v| convert(&v.origin, &v.geometry, "visual"))
                .collect::<Result<_, _>>()?;
            let collisions = l
                .collision
                .iter()
                .map(|c| convert(&c.origin, &c.geometry, "collision"))
                .collect::<Result<_, _>>()?;
            links.push(Link {
                name: l.name.clone(),
                visuals,
                collisions,
            });
        }

        let mut joint_names = HashMap::new();
        let mut parent_of: Vec<Option<usize>> = vec![None; links.len()];
        let mut raw = Vec::with_capacity(robot.joints.len());
        for (k, j) in robot.joints.iter().enumerate() {
            if joint_names.insert(j.name.clone(), k).is_some() {
                return Err(UrdfProblem::DuplicateJoint {
                    joint: j.name.clone(),
                });
            }
            let what = format!("joint '{}'", j.name);
            let missing = |role: &'static str, link: &str| UrdfProblem::MissingLink {
                joint: j.name.clone(),
                role,
                link: link.to_owned(),
            };
            let parent = *link_index
                .get(&j.parent.link)
                .ok_or_else(|| missing("parent", &j.parent.link))?;
            let child = *link_index
                .get(&j.child.link)
                .ok_or_else(|| missing("child", &j.child.link))?;
            if parent == child {
                return Err(UrdfProblem::OwnParent {
                    joint: j.name.clone(),
                    link: j.child.link.clone(),
                });
            }
            if parent_of[child].replace(k).is_some() {
                return Err(UrdfProblem::TwoParents {
                    joint: j.name.clone(),
                    link: j.child.link.clone(),
                });
            }
            let kind = match &j.joint_type {
                urdf_rs::JointType::Revolute => JointKind::Revolute,
                urdf_rs::JointType::Continuous => JointKind::Continuous,
                urdf_rs::JointType::Prismatic => JointKind::Prismatic,
                urdf_rs::JointType::Fixed => JointKind::Fixed,
                other => {
                    return Err(UrdfProblem::UnsupportedJointType {
                        joint: j.name.clone(),
                        kind: format!("{other:?}"),
                    });
                }
            };
            let origin = pose_of(&j.origin, &what)?;
            let a = j.axis.xyz.0;
            finite(&a, &what)?;
            let norm = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
            if kind != JointKind::Fixed && norm < 1e-12 {
                return Err(UrdfProblem::ZeroAxis {
                    joint: j.name.clone(),
                });
            }
            let axis = if norm > 0.0 {
                a.map(|c| c / norm)
            } else {
                [1.0, 0.0, 0.0]
            };
            let limits = match kind {
                JointKind::Revolute | JointKind::Prismatic => {
                    let (lo, hi) = (j.limit.lower, j.limit.upper);
                    if lo.is_nan() || hi.is_nan() || lo > hi {
                        return Err(UrdfProblem::BadLimits {
                            joint: j.name.clone(),
                            lower: lo,
                            upper: hi,
                        });
                    }
                    Some((lo, hi))
                }
                _ => None,
            };
            raw.push((
                Joint {
                    name: j.name.clone(),
                    kind,
                    parent,
                    child,
                    origin,
                    axis,
                    limits,
                    mimic: None,
                },
                j.mimic.clone(),
            ));
        }

        let roots: Vec<usize> = (0..links.len())
            .filter(|&i| parent_of[i].is_none())
            .collect();
        let root = match roots.as_slice() {
            [r] => *r,
            [] => return Err(UrdfProblem::NoRoot),
            many => {
                return Err(UrdfProblem::SeveralRoots {
                    links: many.iter().map(|&i| links[i].name.clone()).collect(),
                });
            }
        };

        // Mimic sources, resolved through chains to an independent joint.
        let mut mimic_raw: Vec<Option<(usize, f64, f64)>> = vec![None; raw.len()];
        for (k, (joint, mimic)) in raw.iter().enumerate() {
            if let Some(m) = mimic {
                let source =
                    *joint_names
                        .get(&m.joint)
                        .ok_or_else(|| UrdfProblem::MimicOfUnknown {
                            joint: joint.name.clone(),
                            leader: m.joint.clone(),
                        })?;
                let multiplier = m.multiplier.unwrap_or(1.0);
                let offset = m.offset.unwrap_or(0.0);
                finite(
                    &[multiplier, offset],
                    &format!("mimic of joint '{}'", joint.name),
                )?;
                if source == k {
                    return Err(UrdfProblem::MimicOfItself {
                        joint: joint.name.clone(),
                    });
                }
                mimic_raw[k] = Some((source, multiplier, offset));
            }
        }
        let mut resolved = vec![None; raw.len()];
        for k in 0..raw.len() {
            let Some((mut source, mut multiplier, mut offset)) = mimic_raw[k] else {
                continue;
            };
            let mut steps = 0;
            while let Some((next, m2, o2)) = mimic_raw[source] {
                // value_k = m·(m2·s + o2) + o
                offset += multiplier * o2;
                multiplier *= m2;
                source = next;
                steps += 1;
                if steps > raw.len() {
                    return Err(UrdfProblem::MimicLoop {
                        joint: raw[k].0.name.clone(),
                    });
                }
            }
            if raw[source].0.kind == JointKind::Fixed {
                return Err(UrdfProblem::MimicOfFixed {
                    joint: raw[k].0.name.clone(),
                    leader: raw[source].0.name.clone(),
                });
            }
            resolved[k] = Some(Mimic {
                source,
                multiplier,
                offset,
            });
        }

        // Order joints from the root outwards; anything unreachable would be a cycle.
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); links.len()];
        for (k, (joint, _)) in raw.iter().enumerate() {
            children[joint.parent].push(k);
        }
        let mut order = Vec::with_capacity(raw.len());
        let mut stack = vec![root];
        while let Some(link) = stack.pop() {
            for &k in children[link].iter().rev() {
                order.push(k);
                stack.push(raw[k].0.child);
            }
        }
        if order.len() != raw.len() {
            return Err(UrdfProblem::Disconnected);
        }
        let mut new_index = vec![0; raw.len()];
        for (new, &old) in order.iter().enumerate() {
            new_index[old] = new;
        }
        let joints = order
            .iter()
            .map(|&old| {
                let mut j = raw[old].0.clone();
                j.mimic = resolved[old].map(|m| Mimic {
                    source: new_index[m.source],
                    ..m
                });
                j
            })
            .collect();
        Ok(RobotModel {
            name: robot.name.clone(),
            links,
            joints,
            root,
            missing_meshes,
        })
    }

    /// Index of a link by name.
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    /// Index of a joint by name.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Indices of the independent joints, in the order the description lists the links they
    /// move (the order a user reads them in the file).
    pub fn independent_joints(&self) -> Vec<usize> {
        let mut joints: Vec<usize> = (0..self.joints.len())
            .filter(|&k| self.joints[k].is_independent())
            .collect();
        joints.sort_by_key(|&k| self.joints[k].child);
        joints
    }

    /// One warning listing the meshes that were not found, if any.
    pub fn mesh_warning(&self) -> Option<String> {
        (!self.missing_meshes.is_empty()).then(|| {
            format!(
                "{} mesh file(s) not found, drawn with the links' collision primitives or a placeholder: {}",
                self.missing_meshes.len(),
                self.missing_meshes.join(", ")
            )
        })
    }
}
