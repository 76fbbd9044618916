<?xml version="1.0"?>
<robot name="r">
<link name="a"/><link name="b"/><joint name="j1" type="revolute"><parent link="nowhere"/><child link="b"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>
