<?xml version="1.0"?>
<!-- Flat ground for the simulation bridge: a fixed 100 m x 100 m slab whose top face is z = 0. -->
<robot name="ground">
  <link name="ground">
    <contact><lateral_friction value="1.0"/></contact>
    <inertial><origin xyz="0 0 0"/><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual><origin xyz="0 0 -0.05"/><geometry><box size="100 100 0.1"/></geometry></visual>
    <collision><origin xyz="0 0 -0.05"/><geometry><box size="100 100 0.1"/></geometry></collision>
  </link>
</robot>
