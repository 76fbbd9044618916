<?xml version="1.0"?>
<robot name="r">
<link name="a"/><link name="b"/><joint name="j" type="fixed"><parent link="a"/><child link="b"/><origin xyz="nan 0 0"/></joint>
</robot>
