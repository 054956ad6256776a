<?xml version="1.0"?>
<!-- A 3-DOF Cartesian robot (prismatic x, y, z): carriages of 3 kg and 2 kg and a 1.5 kg
     tool point, the closed-form case of the plant tests (Rust crates/hfmc-sim/tests/common/
     cartesian.rs and python/tests/test_plant.py). -->
<robot name="cartesian">
  <link name="base"/>
  <link name="carriage_x"><inertial><mass value="3"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="carriage_y"><inertial><mass value="2"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="tool"><inertial><mass value="1.5"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="x" type="prismatic"><parent link="base"/><child link="carriage_x"/>
    <axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1000" velocity="1"/></joint>
  <joint name="y" type="prismatic"><parent link="carriage_x"/><child link="carriage_y"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1000" velocity="1"/></joint>
  <joint name="z" type="prismatic"><parent link="carriage_y"/><child link="tool"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1000" velocity="1"/></joint>
</robot>
