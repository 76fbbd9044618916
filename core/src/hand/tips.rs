//! Where a robot touches: its tip links, found from the kinematic tree or chosen by name.
//!
//! An RH8D's tips are its five fingertips (see [`ActuatorMap`]). Any other robot's are, in
//! this order of preference: the links named like a tip (`…tip…`, `…pad…`, `…bumper…`) that
//! something moves and that have no such link beyond them; else the last link of every serial
//! chain that moves. Where that guess is wrong the user names the tip links (`--tip LINK`).

use super::actuators::{ActuatorMap, Finger};
use super::error::HandError;
use super::model::{JointKind, RobotModel};

/// A tip: the link that touches, and the finger it is for an RH8D.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tip {
    /// The link.
    pub link: usize,
    /// The RH8D finger, when the model is an RH8D and the tip is one of its fingertips.
    pub finger: Option<Finger>,
}

impl Tip {
    /// What the tip is called in outputs: the finger's name for an RH8D, else the link's.
    pub fn label(&self, model: &RobotModel) -> String {
        match self.finger {
            Some(f) => f.name().to_owned(),
            None => model.links[self.link].name.clone(),
        }
    }
}

/// True when a link's name says it is a tip: it contains `tip`, `pad` or `bumper`.
pub fn is_tip_name(name: &str) -> bool {
    let n = name.to_ascii_lowercase();
    ["tip", "pad", "bumper"].iter().any(|w| n.contains(w))
}

/// The tips of `model`, found automatically (see the module documentation), in the order the
/// description lists their links (thumb first for an RH8D).
pub fn find_tips(model: &RobotModel) -> Vec<Tip> {
    if let Ok(map) = ActuatorMap::for_model(model)
        && !map.fingertips.is_empty()
    {
        return map
            .fingertips
            .iter()
            .map(|&(finger, link)| Tip {
                link,
                finger: Some(finger),
            })
            .collect();
    }
    let n = model.links.len();
    // Per link: moved by some joint between it and the root; and its child joints.
    let mut moved = vec![false; n];
    let mut children = vec![Vec::new(); n];
    // Joints are ordered root outwards, so a parent's flag is set before its children's.
    for (k, j) in model.joints.iter().enumerate() {
        moved[j.child] = moved[j.parent] || j.kind != JointKind::Fixed;
        children[j.parent].push(k);
    }
    // Links in the description's order.
    let order: Vec<usize> = (0..n).collect();
    let named: Vec<usize> = order
        .iter()
        .copied()
        .filter(|&l| moved[l] && is_tip_name(&model.links[l].name))
        .collect();
    let has_named_below = |link: usize| -> bool {
        let mut stack = children[link].clone();
        while let Some(j) = stack.pop() {
            let c = model.joints[j].child;
            if named.contains(&c) {
                return true;
            }
            stack.extend(children[c].iter().copied());
        }
        false
    };
    let named_tips: Vec<usize> = named
        .iter()
        .copied()
        .filter(|&l| !has_named_below(l))
        .collect();
    let links = if named_tips.is_empty() {
        order
            .iter()
            .copied()
            .filter(|&l| children[l].is_empty() && branch_moves(model, &children, l))
            .collect()
    } else {
        named_tips
    };
    links
        .into_iter()
        .map(|link| Tip { link, finger: None })
        .collect()
}

/// True when some joint moves on the way from `leaf` back to the last link where the tree
/// branches: a leaf fixed straight onto a branching link (a sensor frame, a mount) is no tip.
fn branch_moves(model: &RobotModel, children: &[Vec<usize>], leaf: usize) -> bool {
    let parent_joint = |link: usize| model.joints.iter().position(|j| j.child == link);
    let mut link = leaf;
    while let Some(k) = parent_joint(link) {
        let j = &model.joints[k];
        if j.kind != JointKind::Fixed {
            return true;
        }
        if children[j.parent].len() > 1 {
            return false;
        }
        link = j.parent;
    }
    false
}

/// The tips named by the user, by link name, in the order given; an RH8D fingertip keeps its
/// finger. An unknown link is an error naming it.
pub fn tips_named(model: &RobotModel, names: &[String]) -> Result<Vec<Tip>, HandError> {
    let fingertips = ActuatorMap::for_model(model)
        .map(|m| m.fingertips)
        .unwrap_or_default();
    names
        .iter()
        .map(|name| {
            let link = model
                .link_index(name)
                .ok_or_else(|| HandError::UnknownLink { link: name.clone() })?;
            let finger = fingertips
                .iter()
                .find(|&&(_, l)| l == link)
                .map(|&(f, _)| f);
            Ok(Tip { link, finger })
        })
        .collect()
}

/// The user's tips when any are named, else the automatic ones.
pub fn tips(model: &RobotModel, names: &[String]) -> Result<Vec<Tip>, HandError> {
    if names.is_empty() {
        Ok(find_tips(model))
    } else {
        tips_named(model, names)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hand::SearchPath;

    fn model(urdf: &str) -> RobotModel {
        RobotModel::parse(urdf, "test.urdf", None, &SearchPath::default()).unwrap()
    }

    fn link(name: &str) -> String {
        format!(r#"<link name="{name}"/>"#)
    }

    fn joint(name: &str, kind: &str, parent: &str, child: &str, extra: &str) -> String {
        format!(
            r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>
               <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>{extra}</joint>"#
        )
    }

    /// A two-finger gripper whose right finger mimics the left, plus a camera frame on the base.
    fn gripper(pads: bool) -> String {
        let mut s = String::from(r#"<robot name="gripper">"#);
        for l in ["base", "camera", "left_finger", "right_finger"] {
            s += &link(l);
        }
        s += &joint("camera_joint", "fixed", "base", "camera", "");
        s += &joint("left_joint", "prismatic", "base", "left_finger", "");
        s += &joint(
            "right_joint",
            "prismatic",
            "base",
            "right_finger",
            r#"<mimic joint="left_joint" multiplier="-1"/>"#,
        );
        if pads {
            s += &link("left_pad");
            s += &link("right_pad");
            s += &joint("left_pad_joint", "fixed", "left_finger", "left_pad", "");
            s += &joint("right_pad_joint", "fixed", "right_finger", "right_pad", "");
        }
        s + "</robot>"
    }

    fn names(m: &RobotModel, tips: &[Tip]) -> Vec<String> {
        tips.iter().map(|t| t.label(m)).collect()
    }

    #[test]
    fn a_gripper_without_tip_names_touches_with_its_chain_ends() {
        let m = model(&gripper(false));
        assert_eq!(names(&m, &find_tips(&m)), ["left_finger", "right_finger"]);
    }

    #[test]
    fn links_named_like_tips_win_over_chain_ends() {
        let m = model(&gripper(true));
        assert_eq!(names(&m, &find_tips(&m)), ["left_pad", "right_pad"]);
    }

    #[test]
    fn user_tips_replace_the_guess_and_unknown_links_are_named() {
        let m = model(&gripper(true));
        let t = tips(&m, &["left_finger".to_owned()]).unwrap();
        assert_eq!(names(&m, &t), ["left_finger"]);
        let e = tips(&m, &["nowhere".to_owned()]).unwrap_err();
        assert!(e.to_string().contains("'nowhere'"), "{e}");
    }

    #[test]
    fn a_robot_that_does_not_move_has_no_tips() {
        let m = model(&format!(
            r#"<robot name="still">{}{}{}</robot>"#,
            link("a"),
            link("b"),
            joint("j", "fixed", "a", "b", "")
        ));
        assert!(find_tips(&m).is_empty());
    }
}
