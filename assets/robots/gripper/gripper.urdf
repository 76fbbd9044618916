<robot name="two_finger_gripper">
  <link name="gripper_base"><visual><geometry><mesh filename="base.glb"/></geometry></visual></link>
  <link name="camera_frame"/>
  <link name="left_knuckle"><visual><origin xyz="0 0 0.02"/><geometry><box size="0.012 0.02 0.04"/></geometry></visual></link>
  <link name="left_inner_finger"><visual><origin xyz="0 0 0.02"/><geometry><box size="0.01 0.02 0.04"/></geometry></visual></link>
  <link name="left_inner_finger_pad"><collision><geometry><sphere radius="0.006"/></geometry></collision><visual><geometry><box size="0.004 0.02 0.02"/></geometry></visual></link>
  <link name="right_knuckle"><visual><origin xyz="0 0 0.02"/><geometry><box size="0.012 0.02 0.04"/></geometry></visual></link>
  <link name="right_inner_finger"><visual><origin xyz="0 0 0.02"/><geometry><box size="0.01 0.02 0.04"/></geometry></visual></link>
  <link name="right_inner_finger_pad"><collision><geometry><sphere radius="0.006"/></geometry></collision><visual><geometry><box size="0.004 0.02 0.02"/></geometry></visual></link>
  <joint name="camera_joint" type="fixed"><parent link="gripper_base"/><child link="camera_frame"/><origin xyz="0 0.03 0.02"/></joint>
  <joint name="finger_joint" type="revolute"><parent link="gripper_base"/><child link="left_knuckle"/>
    <origin xyz="0.03 0 0.05"/><axis xyz="0 1 0"/><limit lower="-0.2" upper="0.8" effort="1" velocity="1"/></joint>
  <joint name="left_finger_joint" type="revolute"><parent link="left_knuckle"/><child link="left_inner_finger"/>
    <origin xyz="0 0 0.04"/><axis xyz="0 1 0"/><limit lower="-0.8" upper="0.2" effort="1" velocity="1"/>
    <mimic joint="finger_joint" multiplier="-1"/></joint>
  <joint name="left_pad_joint" type="fixed"><parent link="left_inner_finger"/><child link="left_inner_finger_pad"/><origin xyz="-0.007 0 0.03"/></joint>
  <joint name="right_knuckle_joint" type="revolute"><parent link="gripper_base"/><child link="right_knuckle"/>
    <origin xyz="-0.03 0 0.05"/><axis xyz="0 1 0"/><limit lower="-0.8" upper="0.2" effort="1" velocity="1"/>
    <mimic joint="finger_joint" multiplier="-1"/></joint>
  <joint name="right_finger_joint" type="revolute"><parent link="right_knuckle"/><child link="right_inner_finger"/>
    <origin xyz="0 0 0.04"/><axis xyz="0 1 0"/><limit lower="-0.2" upper="0.8" effort="1" velocity="1"/>
    <mimic joint="finger_joint" multiplier="1"/></joint>
  <joint name="right_pad_joint" type="fixed"><parent link="right_inner_finger"/><child link="right_inner_finger_pad"/><origin xyz="0.007 0 0.03"/></joint>
</robot>
