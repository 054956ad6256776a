<?xml version="1.0"?>
<!--
  The six-joint arm of von Wattenwyl, Clerici & Brauchli (2000), Figure 1, as pinned down by
  specs/polish-sphere.md §1; the same model as hfmc_core::robots::paper_arm().

  Links 1-3: hollow steel cylinders (inner radius 0.005 m, outer 0.01 m, 7000 kg/m³) of
  lengths 0.2, 0.4726, 0.7638 m, mass 7000·π·(0.01² − 0.005²)·L, centre of mass at
  mid-length, inertia m/2·(ri² + ra²) about the cylinder axis and
  m/12·(3(ri² + ra²) + L²) across it. Links 4 and 5: massless (no <inertial>).
  Link 6: a 2 kg annular disc (radii 0.02 / 0.05 m) spinning about z.
  The wrist rotation W (columns a4 = (−1, 2, 2)/3, a5 = (2, −1, 2)/3, a6 = (2, 2, −1)/3 in
  link-3 coordinates) is written as rpy (R = Rz(yaw) Ry(pitch) Rx(roll)):
  roll = yaw = atan2(2, −1), pitch = −asin(2/3).
  Every number is the shortest decimal that reads back as the exact double.
-->
<robot name="paper_arm">
  <link name="base_link"/>

  <link name="link1">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="0.3298672286269283"/>
      <inertia ixx="0.0011098657796510193" ixy="0" ixz="0"
               iyy="0.0011098657796510193" iyz="0" izz="2.0616701789183017e-05"/>
    </inertial>
  </link>
  <joint name="joint1" type="continuous">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.2363 0 0" rpy="0 0 0"/>
      <mass value="0.7794762612454316"/>
      <inertia ixx="4.8717266327839476e-05" ixy="0" ixz="0"
               iyy="0.014532409912424393" iyz="0" izz="0.014532409912424393"/>
    </inertial>
  </link>
  <joint name="joint2" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>

  <link name="link3">
    <inertial>
      <origin xyz="0.3819 0 0" rpy="0 0 0"/>
      <mass value="1.2597629461262392"/>
      <inertia ixx="7.873518413288995e-05" ixy="0" ixz="0"
               iyy="0.0612838392117567" iyz="0" izz="0.0612838392117567"/>
    </inertial>
  </link>
  <joint name="joint3" type="continuous">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.4726 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>

  <link name="link4"/>
  <joint name="joint4" type="continuous">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.7638 0 0" rpy="2.0344439357957027 -0.7297276562269663 2.0344439357957027"/>
    <axis xyz="1 0 0"/>
  </joint>

  <link name="link5"/>
  <joint name="joint5" type="continuous">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>

  <link name="link6">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.0014500000000000003" ixy="0" ixz="0"
               iyy="0.0014500000000000003" iyz="0" izz="0.0029000000000000007"/>
    </inertial>
  </link>
  <joint name="joint6" type="continuous">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>

  <link name="ee"/>
  <joint name="ee_joint" type="fixed">
    <parent link="link6"/>
    <child link="ee"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
</robot>
