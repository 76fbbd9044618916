<?xml version="1.0"?>
<robot name="r">
<link name="a"/><link name="a"/>
</robot>
