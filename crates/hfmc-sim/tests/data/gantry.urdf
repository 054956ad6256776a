<robot name="gantry">
<link name="base"><inertial><origin xyz="0 0 0"/><mass value="20"/>
<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
<link name="x_carriage"><inertial><origin xyz="0 0 0"/><mass value="8"/>
<inertia ixx="0.2" ixy="0" ixz="0" iyy="0.3" iyz="0" izz="0.4"/></inertial></link>
<link name="y_carriage"><inertial><origin xyz="0 0 0"/><mass value="5"/>
<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.15"/></inertial></link>
<link name="z_carriage"><inertial><origin xyz="0 0 -0.05"/><mass value="2"/>
<inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.01"/></inertial></link>
<link name="tip"><inertial><origin xyz="0 0 0.02"/><mass value="0.1"/>
<inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-5"/></inertial></link>
<joint name="x" type="prismatic"><parent link="base"/><child link="x_carriage"/>
<origin xyz="0 0 0.5" rpy="0 0 0"/><axis xyz="1 0 0"/>
<limit lower="0" upper="0.6" effort="500" velocity="1"/></joint>
<joint name="y" type="prismatic"><parent link="x_carriage"/><child link="y_carriage"/>
<origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
<limit lower="-0.3" upper="0.3" effort="500" velocity="1"/></joint>
<joint name="z" type="prismatic"><parent link="y_carriage"/><child link="z_carriage"/>
<origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
<limit lower="-0.4" upper="0.2" effort="500" velocity="1"/></joint>
<joint name="tip_joint" type="fixed"><parent link="z_carriage"/><child link="tip"/>
<origin xyz="0 0 -0.15" rpy="0 0 0"/></joint>
</robot>
