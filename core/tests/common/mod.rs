//! Robots the integration tests share, written here following the URDF format.
#![allow(dead_code)]

/// A parallel gripper whose right finger mimics the left: pads 5 mm in radius on links named
/// `*_pad`, starting 50 mm either side of the Z axis at z = 50 mm, closing along X by
/// `left_joint` (0..40 mm).
pub fn parallel_gripper_urdf() -> String {
    let finger = |side: &str, x: f64, axis: f64, mimic: &str| {
        format!(
            r#"<link name="{side}_finger"/><link name="{side}_pad"><collision>
                 <geometry><sphere radius="0.005"/></geometry></collision></link>
               <joint name="{side}_joint" type="prismatic"><parent link="base"/>
                 <child link="{side}_finger"/><origin xyz="{x} 0 0.05"/><axis xyz="{axis} 0 0"/>
                 <limit lower="0" upper="0.04" effort="1" velocity="1"/>{mimic}</joint>
               <joint name="{side}_pad_joint" type="fixed"><parent link="{side}_finger"/>
                 <child link="{side}_pad"/></joint>"#
        )
    };
    format!(
        r#"<robot name="gripper"><link name="base"/>{}{}</robot>"#,
        finger("left", 0.05, -1.0, ""),
        finger("right", -0.05, 1.0, r#"<mimic joint="left_joint"/>"#)
    )
}
